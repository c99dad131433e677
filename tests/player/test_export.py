"""player/export.py: a Session baked into a Motion plus its report."""
import numpy as np
import pytest

from morphplayer.core.motion_match import WindowError
from morphplayer.io.bvh import read_bvh
from morphplayer.io.mapfile import read_mapfile
from morphplayer.player.export import bake, check_frames, check_length, format_report, window_length
from morphplayer.player.session import Character, Session, TransitionSettings
from morphplayer.resources import assets_dir


@pytest.fixture(scope="module")
def clips():
    d = assets_dir()
    return read_bvh(d / "dog.bvh"), read_bvh(d / "human.bvh"), read_mapfile(d / "dog_to_human.map.json")


def _session(clips, **kw):
    ma, mb, mapping = clips
    return Session(Character(ma, None, False, "a"), Character(mb, None, False, "b"), mapping,
                   TransitionSettings(**kw))


@pytest.mark.parametrize("blend", ["crossfade", "inertialize"])
def test_bake_samples_the_session_on_a_frame_grid(clips, blend):
    s = _session(clips, at=(10, 20), length=0.5, blend=blend)
    b = bake(s, "x")
    ma = clips[0]
    r = b.report
    n = b.num_frames
    # the grid: A's frame time from 0 to the session's (clamped) end
    assert b.motion.fps == ma.fps and n == int(np.floor(s.duration * ma.fps + 1e-6)) + 1
    assert r["frame_time"] == round(1.0 / ma.fps, 12)
    assert len(r["a_time"]) == len(r["b_time"]) == len(r["weights"]) == n
    assert b.motion.skeleton is s.meta.skeleton and b.motion.name == "x"
    # the window's frames are those whose time lies in the session's window
    t0, t1 = s.window
    k = np.arange(n) / ma.fps
    inside = np.nonzero((k >= t0 - 1e-9) & (k <= t1 + 1e-9))[0]
    assert (r["window"]["start"], r["window"]["end"]) == (inside[0], inside[-1])
    # each frame's weight and clip times are what the player evaluates there
    for f in (0, inside[0], (inside[0] + inside[-1]) // 2, inside[-1], n - 1):
        fr = s.evaluate(f / ma.fps)
        assert r["weights"][f] == pytest.approx(fr.w, abs=1e-9)
        assert (r["a_time"][f] is None) == (fr.a_time is None)
        assert (r["b_time"][f] is None) == (fr.b_time is None)
        if fr.b_time is not None:
            assert r["b_time"][f] == pytest.approx(fr.b_time, abs=1e-9)
    assert ("blend" in r) == (blend != "crossfade")
    assert format_report(r).endswith("}\n")


def test_bake_refuses_a_window_past_a_clip_end(clips):
    mb = clips[1]
    s = _session(clips, at=(0, mb.num_frames - 2), length=0.5)
    with pytest.raises(WindowError) as e:
        bake(s)
    assert e.value.side == 1 and "runs past its end" in str(e.value)


def test_checks_name_the_side(clips):
    ma, mb, _ = clips
    with pytest.raises(WindowError) as e:
        check_length(ma, mb, mb.duration + 0.1) if mb.duration > ma.duration else \
            check_length(ma, mb, ma.duration + 0.1)
    assert "longer than" in str(e.value)
    check_length(ma, mb, min(ma.duration, mb.duration))
    with pytest.raises(WindowError) as e:
        check_frames(ma, mb, (0, mb.num_frames))
    assert e.value.side == 1
    with pytest.raises(WindowError) as e:
        check_frames(ma, mb, (1.5, 0))
    assert e.value.side == 0
    check_frames(ma, mb, "auto")
    check_frames(ma, mb, (ma.num_frames - 1, 0))
    assert window_length(ma, mb, 0.25) == 0.25
    assert window_length(ma, mb) == min(1.5, 0.75 * min(ma.duration, mb.duration))
