"""The interactive player: imgui-bundle panels over the player's Session and
the Renderer, drawn with moderngl into a glfw window (:mod:`.window`) or an
offscreen EGL framebuffer (:mod:`.offscreen`, tests and scripted captures).
The UI computes no animation: it asks its session through the player
protocol (:mod:`morphplayer.player.protocol`), opens scenes with
:mod:`.scene_io` and keeps its state in :mod:`.state`."""
