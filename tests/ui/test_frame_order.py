"""The frame's order (issue 16): the 3D view drawn before the UI is built
(App.kick_early, ViewportPanel.kick), flushed to the rasteriser after the
ground (Renderer.flush_early), and the correspondence lists built only where
in view (CorrespondencePanel.clip_lists) give, frame by frame, the same
bytes as the old order; a layout that changes the view's size redraws it at
the new size in the same frame."""
import numpy as np
import pytest

from morphplayer.player import protocol
from morphplayer.render import Renderer
from morphplayer.render.gl_flush import flush
from morphplayer.ui.testing import center

pytestmark = pytest.mark.usefixtures("demo_scene")


def _pair(make_ui, size=(640, 360)):
    a, da = make_ui(size, frames=0)
    b, db = make_ui(size, frames=0)
    for ui in (a, b):
        ui.app.show_timing = False
    return (a, da), (b, db)


def _same_frames(a, b, n, step=None):
    """Step both ``n`` frames (``step(k)`` first, to drive input into both);
    the frames whose images differ."""
    bad = []
    for k in range(n):
        if step is not None:
            step(k)
        a.step(1)
        b.step(1)
        if not np.array_equal(a.image(), b.image()):
            bad.append(k)
    return bad


def test_flush_finds_gl(ui_ctx):
    assert flush() is True   # EGL through glvnd (or libGL): glFlush found and called


def test_kicked_frames_equal_the_old_order(make_ui):
    (new, _), (old, _) = _pair(make_ui)
    old.app.kick_early = False
    old.app.renderer.flush_early = False
    assert new.app.kick_early and new.app.renderer.flush_early   # the defaults on llvmpipe
    for ui in (new, old):
        ui.app.session.play()
    # the first frames: no layout yet (drawn where the panel is), then the
    # dock's first sizes (drawn again at the settled size): the same bytes
    assert _same_frames(new, old, 3) == []
    calls = []
    draw = Renderer.draw

    def counted(self, *args, **kw):
        calls.append(self)
        return draw(self, *args, **kw)
    Renderer.draw = counted
    try:
        assert _same_frames(new, old, 40) == []
    finally:
        Renderer.draw = draw
    # one draw a frame each: the kicked view is not drawn again
    assert calls.count(new.app.renderer) == 40 and calls.count(old.app.renderer) == 40
    view = new.app.panels["viewport"]
    assert view._kicked is None and not view._resolve_pending


def test_kicked_frames_equal_while_paused_and_orbiting(make_ui):
    (new, dn), (old, do) = _pair(make_ui)
    old.app.kick_early = False
    w, h = new.size
    x, y = 0.5 * w, 0.45 * h          # inside the 3D view

    def step(k):
        for d in (dn, do):
            if k == 2:
                d.move(x, y, frames=0)
                d.press()
            elif 3 <= k < 8:
                d.move(x + 6 * (k - 2), y + 2 * (k - 2), frames=0)
            elif k == 8:
                d.release()
    assert _same_frames(new, old, 12, step) == []


def test_a_changed_view_size_redraws_in_the_same_frame(make_ui):
    (new, _), (old, _) = _pair(make_ui)
    old.app.kick_early = False
    for ui in (new, old):
        ui.app.session.play()
    assert _same_frames(new, old, 3) == []
    view = new.app.panels["viewport"]
    size = view.target.size
    # As if the last two layouts had the view smaller: the kick draws at that
    # size, the panel finds another and draws again, at the layout's size.
    small = (size[0] - 40, size[1] - 20)
    view._px_before = view._px = small
    calls = []
    draw = Renderer.draw

    def counted(self, frame, camera, target, **kw):
        calls.append(target.size)
        return draw(self, frame, camera, target, **kw)
    Renderer.draw = counted
    try:
        new.step(1)
        assert calls == [small, size]
        assert view.target.size == size and view._px == size
        old.step(1)
        assert np.array_equal(new.image(), old.image())
        # The next frame's size has held for one layout only (as while the
        # layout settles or the window is resized): no kick, one draw, in
        # place; the frame after it is kicked again.
        kicks = []
        kick = view.kick
        view.kick = lambda: kicks.append(kick()) or kicks[-1]
        for kicked in (False, True):
            calls.clear()
            new.step(1)
            assert calls == [size] and kicks[-1] is kicked
            old.step(1)
            assert np.array_equal(new.image(), old.image())
        assert view._px_before == view._px == size
    finally:
        Renderer.draw = draw


def test_clipped_lists_equal_full_lists(make_ui):
    (new, dn), (old, do) = _pair(make_ui, (640, 480))
    new.app.panels["correspondence"].clip_lists = True
    old.app.panels["correspondence"].clip_lists = False
    pn, po = new.app.panels["correspondence"], old.app.panels["correspondence"]
    assert _same_frames(new, old, 2) == []
    rows = ("src:", "tgt:", "pair_row:", "remove:")
    visible = {k: v for k, v in po.rects.items() if k.startswith(rows)}
    clipped = {k: v for k, v in pn.rects.items() if k.startswith(rows)}
    # The rows built are where the full lists put them; the full lists also
    # remember a row whose top few pixels reach the list's clip rectangle at
    # its edge (the clipper leaves it out; it draws nothing there: the images
    # are equal), at most one per list.
    assert clipped and all(visible.get(k) == v for k, v in clipped.items())
    for p in rows:
        assert len([k for k in visible if k.startswith(p) and k not in clipped]) <= 1, p
    # fewer rows than the lists hold are in view: the clipped lists built only those
    src = [k for k in clipped if k.startswith("src:")]
    assert 0 < len(src) < protocol.skeletons(new.app.session)[0].num_joints
    # scroll the source list down: the rows that came into view are built
    x, y = center(po.rects[src[0]])

    def step(k):
        if k == 0:
            for d in (dn, do):
                d.wheel(x, y, -3.0)
    assert _same_frames(new, old, 4, step) == []
    shown = sorted(k for k in pn.rects if k.startswith("src:"))
    assert shown != sorted(src), "the list scrolled"
    assert {k: pn.rects[k] for k in shown} == {k: po.rects.get(k) for k in shown}, "no stale rectangle"
