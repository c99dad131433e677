"""Damage tracking of imgui draw lists (render/imgui_damage.py), without GL:
which rectangles a frame must redraw, from synthetic draw lists."""
import numpy as np

from morphplayer.render.imgui_damage import VERTEX, Damage, DrawList, View, merge

VIEW = View((0.0, 0.0), (1.0, 1.0), (200, 100))
U16 = np.uint16


def _quad(x0, y0, x1, y1, col=0xFFFFFFFF, uv=((0.0, 0.0), (1.0, 1.0))):
    """Four ImDrawVerts of an axis-aligned rectangle (imgui's PrimRectUV order)."""
    (u0, v0), (u1, v1) = uv
    v = np.zeros(4, VERTEX)
    v["pos"] = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
    v["uv"] = [(u0, v0), (u1, v0), (u1, v1), (u0, v1)]
    v["col"] = col
    return v


def _list(rects, clip=(0.0, 0.0, 200.0, 100.0), tex=1, user=False, **quad):
    """One draw list: a quad per rectangle, all in one command."""
    verts = np.concatenate([_quad(*r, **quad) for r in rects])
    idx = np.concatenate([np.array([0, 1, 2, 0, 2, 3]) + 4 * k for k in range(len(rects))]).astype(U16)
    cmd = tuple(clip) + (len(idx), 0, tex)
    return DrawList(verts.tobytes(), idx.tobytes(), (cmd,), (user,))


def test_pixels_round_outwards_and_clamp():
    assert VIEW.to_pixels((10.2, 5.5, 20.5, 7.0)) == (10, 5, 21, 7)
    assert VIEW.to_pixels((-5.0, -5.0, 500.0, 500.0)) == (0, 0, 200, 100)
    assert VIEW.to_pixels((50.0, 50.0, 50.0, 60.0)) is None
    hidpi = View((10.0, 0.0), (2.0, 2.0), (200, 100))
    assert hidpi.to_pixels((10.0, 1.0, 20.25, 2.0)) == (0, 2, 21, 4)


def test_list_rect_is_its_vertices_within_its_clip():
    dl = _list([(10, 10, 30, 20), (50, 40, 60.5, 45)])
    assert dl.rect(VIEW) == (10, 10, 61, 45)
    clipped = _list([(10, 10, 30, 20), (50, 40, 60.5, 45)], clip=(0, 0, 40, 100))
    assert clipped.rect(VIEW) == (10, 10, 40, 45)
    assert _list([(10, 10, 30, 20)], clip=(100, 0, 200, 100)).rect(VIEW) is None


def test_first_frame_and_display_changes_redraw_everything():
    d = Damage()
    lists = [_list([(10, 10, 30, 20)])]
    assert d.update(lists, VIEW, U16, "bg") is None
    assert d.update(lists, VIEW, U16, "bg") == []
    assert d.update(lists, VIEW, U16, "other bg") is None
    assert d.update(lists, View((0, 0), (1, 1), (201, 100)), U16, "other bg") is None
    d.reset()
    assert d.update(lists, View((0, 0), (1, 1), (201, 100)), U16, "other bg") is None


def test_a_changed_list_damages_its_old_and_new_rectangles_only():
    d = Damage()
    still = _list([(150, 10, 190, 90)])
    d.update([_list([(10, 10, 30, 20)]), still], VIEW, U16, 0)
    got = d.update([_list([(60, 60, 70, 70)]), still], VIEW, U16, 0)
    assert sorted(got) == [(10, 10, 30, 20), (60, 60, 70, 70)]
    # a list that went away, one that came
    got = d.update([still], VIEW, U16, 0)   # list 0 is now `still`: both places change
    assert sorted(got) == [(60, 60, 70, 70), (150, 10, 190, 90)]


def test_same_bytes_different_command_is_a_change():
    d = Damage()
    a = _list([(10, 10, 30, 20)], tex=1)
    b = _list([(10, 10, 30, 20)], tex=2)   # same vertices, another texture
    d.update([a], VIEW, U16, 0)
    assert d.update([b], VIEW, U16, 0) == [(10, 10, 30, 20)]


def test_a_user_texture_is_redrawn_every_frame_where_it_is_drawn():
    d = Damage()
    view3d = _list([(20, 10, 120, 90)], user=True)
    d.update([view3d], VIEW, U16, 0)
    assert d.update([view3d], VIEW, U16, 0) == [(20, 10, 120, 90)]
    static = _list([(20, 10, 120, 90)], user=False)
    d.update([static], VIEW, U16, 0)
    assert d.update([static], VIEW, U16, 0) == []


def test_most_of_the_window_is_one_full_redraw():
    d = Damage()
    d.update([_list([(0, 0, 10, 10)])], VIEW, U16, 0)
    assert d.update([_list([(0, 0, 190, 95)])], VIEW, U16, 0) is None


def test_merge_joins_touching_rectangles_and_caps_their_number():
    assert merge([(0, 0, 10, 10), (10, 0, 20, 10)]) == [(0, 0, 20, 10)]
    assert sorted(merge([(0, 0, 10, 10), (30, 0, 40, 10)])) == [(0, 0, 10, 10), (30, 0, 40, 10)]
    many = [(3 * k, 50, 3 * k + 1, 51) for k in range(20)]
    assert merge(many, limit=8) == [(0, 50, 58, 51)]


def test_image_quad_is_found_only_for_an_untinted_whole_pixel_rectangle():
    uv = ((0.0, 1.0), (1.0, 0.0))
    q = _list([(20, 10, 120, 90)], uv=uv)
    assert q.image_quad(0, VIEW, U16) == ((20, 10, 120, 90), (0.0, 1.0, 1.0, 0.0))
    assert _list([(20, 10, 120.5, 90)], uv=uv).image_quad(0, VIEW, U16) is None     # not on pixel edges
    assert _list([(20, 10, 120, 90)], uv=uv, col=0x80FFFFFF).image_quad(0, VIEW, U16) is None   # tinted
    assert _list([(20, 10, 40, 20), (50, 10, 60, 20)], uv=uv).image_quad(0, VIEW, U16) is None  # two quads
