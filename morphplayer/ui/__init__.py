"""The interactive player: imgui-bundle panels over the player's Session and
the Renderer, drawn with moderngl into a glfw window (:mod:`.window`) or an
offscreen EGL framebuffer (:mod:`.offscreen`, tests and scripted captures).
The UI computes no animation; :mod:`.scene_io` is where it meets the Session."""
