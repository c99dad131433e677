"""The moderngl renderer of imgui draw data, checked on pixels."""
import numpy as np
import pytest
from imgui_bundle import imgui


@pytest.fixture
def imgui_frame(gl_ctx):
    """Run one imgui frame of ``build()`` into a 200x120 framebuffer; returns the image."""
    from morphplayer.render.imgui_renderer import ImguiRenderer
    ctx = imgui.create_context()
    imgui.get_io().set_ini_filename(None)
    r = ImguiRenderer(gl_ctx)
    tex = gl_ctx.texture((200, 120), 4)
    fbo = gl_ctx.framebuffer([tex])

    def run(build, frames=2):
        io = imgui.get_io()
        io.display_size = imgui.ImVec2(200, 120)
        for _ in range(frames):
            io.delta_time = 1 / 60
            imgui.new_frame()
            build()
            imgui.render()
            fbo.use()
            gl_ctx.clear(0.0, 0.0, 0.0, 1.0)
            r.render(imgui.get_draw_data(), fbo)
        data = fbo.read(components=3, alignment=1)
        return np.frombuffer(data, np.uint8).reshape(120, 200, 3)[::-1]
    yield run, r
    r.release()
    fbo.release()
    tex.release()
    imgui.destroy_context(ctx)


def _window(draw):
    imgui.set_next_window_pos(imgui.ImVec2(0, 0))
    imgui.set_next_window_size(imgui.ImVec2(200, 120))
    imgui.begin("w", None, imgui.WindowFlags_.no_decoration)
    draw()
    imgui.end()


def test_filled_rect_lands_where_imgui_put_it(imgui_frame):
    run, r = imgui_frame

    def build():
        dl = imgui.get_foreground_draw_list()
        dl.add_rect_filled(imgui.ImVec2(20, 10), imgui.ImVec2(60, 30), imgui.get_color_u32(imgui.ImVec4(1, 0, 0, 1)))
    img = run(build)
    assert tuple(img[20, 40]) == (255, 0, 0)            # inside (row = y, top-left origin)
    assert tuple(img[20, 70]) == (0, 0, 0)              # right of it
    assert tuple(img[35, 40]) == (0, 0, 0)              # below it


def test_text_uses_the_font_atlas(imgui_frame):
    run, r = imgui_frame
    img = run(lambda: _window(lambda: imgui.text("Hello morphplayer")))
    band = img[4:24, 4:150].astype(int)
    bg = img[80:100, 150:190].astype(int)
    assert (band.min(axis=2) > 200).sum() > 50, "glyph pixels (white text)"
    assert np.ptp(bg) < 4, "window background is flat away from the text"
    assert r.draw_calls >= 1


def test_alpha_blends_over_what_is_below(imgui_frame):
    run, _ = imgui_frame

    def build():
        dl = imgui.get_foreground_draw_list()
        dl.add_rect_filled(imgui.ImVec2(0, 0), imgui.ImVec2(100, 100), imgui.get_color_u32(imgui.ImVec4(1, 0, 0, 1)))
        dl.add_rect_filled(imgui.ImVec2(0, 0), imgui.ImVec2(100, 100), imgui.get_color_u32(imgui.ImVec4(0, 0, 1, 0.5)))
    r, g, b = (int(v) for v in run(build)[50, 50])
    assert abs(r - 128) <= 2 and g == 0 and abs(b - 128) <= 2


def test_clip_rect_scissors_child_content(imgui_frame):
    run, _ = imgui_frame

    def draw():
        imgui.begin_child("c", imgui.ImVec2(50, 40))
        dl = imgui.get_window_draw_list()
        p = imgui.get_cursor_screen_pos()
        # A rect far larger than the child: only the child's area may show it.
        dl.add_rect_filled(imgui.ImVec2(p.x - 100, p.y - 100), imgui.ImVec2(p.x + 300, p.y + 300),
                           imgui.get_color_u32(imgui.ImVec4(0, 1, 0, 1)))
        imgui.end_child()
    img = run(lambda: _window(draw))
    green = (img[..., 1] > 250) & (img[..., 0] < 5)
    ys, xs = np.nonzero(green)
    assert len(xs) > 0
    assert xs.max() - xs.min() + 1 <= 50 and ys.max() - ys.min() + 1 <= 40


def test_user_texture_is_drawn_by_image(imgui_frame, gl_ctx):
    run, r = imgui_frame
    t = gl_ctx.texture((2, 2), 4, bytes([0, 0, 255, 255] * 4))
    ref = r.register_texture(t)
    img = run(lambda: _window(lambda: imgui.image(ref, imgui.ImVec2(40, 30))))
    ys, xs = np.nonzero((img[..., 2] == 255) & (img[..., 0] == 0))
    assert 35 <= xs.max() - xs.min() + 1 <= 41 and 25 <= ys.max() - ys.min() + 1 <= 31
    r.unregister_texture(t)
    t.release()


@pytest.fixture
def layered(gl_ctx):
    """Frames of ``build()`` drawn with a background (the kept layer) into
    one framebuffer and, from scratch (cache off), into another."""
    from morphplayer.render.imgui_renderer import ImguiRenderer
    ctx = imgui.create_context()
    imgui.get_io().set_ini_filename(None)
    r = ImguiRenderer(gl_ctx)
    fbs = [gl_ctx.framebuffer([gl_ctx.texture((200, 120), 4)]) for _ in range(2)]

    def run(build, frames=3):
        out = []
        for _ in range(frames):
            io = imgui.get_io()
            io.display_size = imgui.ImVec2(200, 120)
            io.delta_time = 1 / 60
            imgui.new_frame()
            build()
            imgui.render()
            for fb, cache in zip(fbs, (True, False)):
                r.cache = cache
                r.render(imgui.get_draw_data(), fb, background=(0.1, 0.2, 0.3, 1.0))
                if cache:
                    damaged = r.damaged
            r.cache = True
            a, b = (np.frombuffer(fb.read(components=4), np.uint8) for fb in fbs)
            out.append((np.array_equal(a, b), damaged, a.reshape(120, 200, 4)[::-1]))
        return out
    yield run, r
    r.release()
    for fb in fbs:
        fb.color_attachments[0].release()
        fb.release()
    imgui.destroy_context(ctx)


def _image_window(ref, size, pos=(0, 0)):
    imgui.set_next_window_pos(imgui.ImVec2(*pos))
    imgui.set_next_window_size(imgui.ImVec2(200, 120))
    imgui.push_style_var(imgui.StyleVar_.window_padding, imgui.ImVec2(0, 0))
    imgui.push_style_var(imgui.StyleVar_.window_border_size, 0.0)
    imgui.begin("w", None, imgui.WindowFlags_.no_decoration | imgui.WindowFlags_.no_background)
    imgui.pop_style_var(2)
    imgui.image(ref, imgui.ImVec2(*size), imgui.ImVec2(0, 1), imgui.ImVec2(1, 0))
    imgui.text("over")
    imgui.end()


def _noise_texture(gl_ctx, size):
    import moderngl
    rng = np.random.default_rng(3)
    t = gl_ctx.texture(size, 4, rng.integers(0, 256, size[0] * size[1] * 4, dtype=np.uint8).tobytes())
    t.filter = (moderngl.NEAREST, moderngl.NEAREST)
    return t


def test_an_opaque_image_shown_1to1_is_copied_with_the_same_pixels(layered, gl_ctx):
    """The 3D view's path: an opaque texture at texel-for-pixel size is
    copied into the layer (not drawn), and the frame equals the drawn one;
    the text over it is still drawn on top.  Redrawn every frame (it may
    change), only where it is."""
    run, r = layered
    t = _noise_texture(gl_ctx, (120, 80))
    ref = r.register_texture(t, opaque=True)
    frames = run(lambda: _image_window(ref, (120, 80)))
    assert all(same for same, _, _ in frames)
    assert frames[-1][1] == [(0, 0, 120, 80)]
    img = frames[-1][2]
    texels = np.frombuffer(t.read(), np.uint8).reshape(80, 120, 4)[::-1]   # top row first
    # below the text line: the texture's own bytes, alpha included
    assert np.array_equal(img[30:80, :120], texels[30:80])
    r.unregister_texture(t)
    t.release()


def test_a_scaled_image_is_drawn_not_copied(layered, gl_ctx):
    run, r = layered
    t = _noise_texture(gl_ctx, (60, 40))
    ref = r.register_texture(t, opaque=True)
    frames = run(lambda: _image_window(ref, (120, 80)))     # 2x: sampled by the shader
    assert all(same for same, _, _ in frames)
    img = frames[-1][2]
    texels = np.frombuffer(t.read(), np.uint8).reshape(40, 60, 4)[::-1]
    assert np.array_equal(img[40:80:2, 0:120:2], texels[20:40])
    r.unregister_texture(t)
    t.release()


def test_a_static_image_that_moves_is_redrawn_where_it_was_and_is(layered, gl_ctx):
    run, r = layered
    t = _noise_texture(gl_ctx, (40, 30))
    ref = r.register_texture(t, static=True)
    where = {"x": 0}
    out = run(lambda: _image_window(ref, (40, 30), (where["x"], 0)), frames=2)
    assert out[-1][1] == []                   # unchanged: nothing redrawn
    where["x"] = 50
    out = run(lambda: _image_window(ref, (40, 30), (where["x"], 0)), frames=1)
    same, damaged, _ = out[0]
    assert same
    # where it was (x 0..40) and where it is (50..90), the text under it included
    assert sorted(r[:3:2] for r in damaged) == [(0, 40), (50, 90)], damaged
    r.unregister_texture(t)
    t.release()
