"""The playback clock shared by the morph Session and the UI's preview."""
import pytest

from morphplayer.player.clock import Clock


class _C(Clock):
    duration, fps = 2.0, 10.0

    def __init__(self):
        self._init_clock()


def test_advance_loops_or_stops_at_the_end():
    c = _C()
    c.advance(1.0)
    assert c.time == 0.0            # paused: no motion
    c.play()
    c.set_speed(2.0)
    c.advance(0.75)
    assert c.time == pytest.approx(1.5)
    c.advance(0.5)                  # 1.5 + 1.0 = 2.5 -> wraps to 0.5
    assert c.time == pytest.approx(0.5) and c.playing
    c.set_loop(False)
    c.advance(1.0)
    assert c.time == 2.0 and not c.playing
    c.play()                        # play at the end of a non-looping clip restarts it
    assert c.time == 0.0 and c.playing


def test_seek_clamps_and_step_moves_whole_frames():
    c = _C()
    c.seek(-3)
    assert c.time == 0.0
    c.seek(99)
    assert c.time == 2.0
    c.seek(0.52)
    c.play()
    c.step(2)
    assert c.time == pytest.approx(0.7) and not c.playing
    with pytest.raises(ValueError, match="positive"):
        c.set_speed(0)
