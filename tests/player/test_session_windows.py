"""The Session's automatic window: it ranks only windows that fit both clips
(time warp considered), and wraps on a clip that loops."""
import numpy as np
import pytest

from morphplayer.core.correspondence import identity_mapping
from morphplayer.core.morph.plan import TransitionPlan
from morphplayer.player.session import Character, Session, TransitionSettings
from tests.conftest import data_file


def _bvh(name):
    from morphplayer.io.bvh import read_bvh
    return read_bvh(data_file("bvh/" + name))


def _fits(plan, ma, mb):
    return plan.a_end <= ma.duration + 1e-9 and plan.b_end <= mb.duration + 1e-9


@pytest.mark.parametrize("names", [("02_01.bvh", "09_01.bvh"), ("09_01.bvh", "02_01.bvh")])
def test_time_warped_candidates_fit(names):
    """A walk (1.10 s cycle) into a run (0.73 s): warped, the walk's clock runs
    up to 1.5x, so its window covers more than the window's length.  Before,
    two of the six ranked candidates ran past a clip's end."""
    ma, mb = (_bvh(n) for n in names)
    s = Session(Character(ma, None, False), Character(mb, None, False), identity_mapping(ma.skeleton),
                TransitionSettings("auto", 1.01, "smoothstep", True))
    assert s.plan.periods is not None
    ext = (s.plan.a_end - s.plan.a_start, s.plan.b_end - s.plan.b_start)
    assert max(ext) > 1.01 + 0.1                      # the warp does stretch one side
    assert s.matches.extents == pytest.approx(ext)
    assert len(s.matches.matches) >= 3
    for m in s.matches.matches:
        assert _fits(TransitionPlan(m.a_time, m.b_time, 1.01, "smoothstep", s.plan.periods), ma, mb), m
    assert _fits(s.plan, ma, mb)
    # time warp off: the spans are the length again and the matching follows
    s.set_transition(time_warp=False)
    assert s.matches.extents == (1.01, 1.01) and _fits(s.plan, ma, mb)


def test_a_looping_b_wraps_the_window():
    """Fox's Walk loops (0.71 s): a 1.5 s window onto it wraps past its end."""
    from morphplayer.io.gltf import read_gltf
    from morphplayer.io.mapfile import read_mapfile
    a = _bvh("02_01.bvh")
    fox = read_gltf(data_file("gltf/Fox.glb")).animations["Walk"]
    s = Session(Character(a, None, False), Character(fox, None, True), read_mapfile("tests/data/map_cmu_fox.json"),
                TransitionSettings("auto", 1.5))
    assert s.plan.b_end > fox.duration and s.plan.a_end <= a.duration + 1e-9
    f = s.evaluate(s.plan.end - 0.01)
    assert 0.0 <= f.b_time < fox.duration and np.all(np.isfinite(f.world))
