"""The flip diagnosis (:mod:`morphplayer.core.surface_flips`): it counts what
``test_surface_flips`` counts, and it tells a planted flip's kind."""
from __future__ import annotations

import numpy as np
import pytest

from morphplayer.core import surface_morph as sm_mod
from morphplayer.core.surface_flips import classify_flips, morph_flip_records, turn
from tests.core.test_surface_flips import _build, _inverted, morph_flips

SAMPLES = 9


@pytest.fixture(scope="module")
def demo():
    from morphplayer.player.scene import load_session
    from morphplayer.resources import assets_dir
    s = load_session(assets_dir() / "demo.scene.json")
    return s, _build(s).mesh


def _frames(s, samples):
    start, end = s.window
    out = []
    for u in np.linspace(0.0, 1.0, samples + 2)[1:-1]:
        f = s.evaluate(start + u * (end - start))
        out.append((f.w, f.characters[0].skin, f.characters[1].skin))
    return out


def test_records_are_the_flip_tests_count(demo):
    """Per frame, the records' visible share is the test's, to rounding."""
    s, mm = demo
    frames = _frames(s, SAMPLES)
    records = morph_flip_records(mm, frames)
    counts = [int(np.count_nonzero(mm.side[mm.triangles[:, 0]] == k)) for k in (0, 1)]
    share = np.zeros(SAMPLES)
    for r in records:
        share[r.frame] += (1.0 - r.w if r.side == 0 else r.w) / counts[r.side]
        assert r.t == pytest.approx(r.w if r.side == 0 else 1.0 - r.w)
    worst, mean, _ = morph_flips(s, mm, samples=SAMPLES)
    assert len(records) > 0
    assert share.max() == pytest.approx(worst, rel=1e-12) and share.mean() == pytest.approx(mean, rel=1e-12)
    # turn() is _inverted's test
    w, sa, sb = frames[0]
    from morphplayer.core.meta_mesh import skin_meta_mesh
    p, n = skin_meta_mesh(mm, sa, sb, w)
    for side in (0, 1):
        assert np.array_equal(turn(mm, p, n, side) < 0, _inverted(mm, p, n, side)[0])


def test_planted_flip_is_classified(demo):
    """A triangle of A's whose two partner corners are swapped is inverted
    at its partner end and at every untangling pose: ``end`` and a negative
    ``at_poses``; its joints read as a string of the three kinds."""
    s, mm = demo
    frames = _frames(s, 3)
    w, sa, sb = frames[1]
    from morphplayer.core.meta_mesh import skin_meta_mesh
    tri = mm.triangles[mm.side[mm.triangles[:, 0]] == 0]
    bad = turn(mm, *skin_meta_mesh(mm, sa, sb, 0.9), 0) < 0
    own = turn(mm, *skin_meta_mesh(mm, sa, sb, 0.0), 0) < 0
    t = int(np.nonzero(~bad & ~own)[0][0])
    i, j, _ = tri[t]
    pos = mm.positions.copy()
    pos[1, [i, j]] = pos[1, [j, i]]
    mm2 = type(mm)(**{**{k: getattr(mm, k) for k in mm.__dataclass_fields__}, "positions": pos})
    frames = [(0.9, sa, sb)]
    records = [r for r in morph_flip_records(mm2, frames) if r.side == 0 and r.triangle == t]
    assert len(records) == 1 and records[0].end
    paired = np.asarray([k == "pair" for k in s.rig.meta.kind])
    to_meta = sm_mod.mesh_meta_joints(s.rig.meta, [c.skin_binding() for c in s.characters])
    (r,) = classify_flips(mm2, records, sm_mod.untangle_skins(s.rig, sm_mod.UNTANGLE_POSES), to_meta, paired)
    assert r.at_poses < 0 and r.joints in ("same", "other", "one-sided")
    # the unplanted mesh has no flip there
    assert not [x for x in morph_flip_records(mm, frames) if x.side == 0 and x.triangle == t]


def test_untangle_skins_takes_both_phase_forms(demo):
    """``(w, phase)`` is ``(w, phase, phase)``; unlike phases give another pose."""
    s, _ = demo
    a = sm_mod.untangle_skins(s.rig, [(0.3, 0.4)])
    b = sm_mod.untangle_skins(s.rig, [(0.3, 0.4, 0.4)])
    c = sm_mod.untangle_skins(s.rig, [(0.3, 0.4, 0.1)])
    assert np.array_equal(a[0][0], b[0][0]) and np.array_equal(a[0][1], b[0][1])
    assert not np.array_equal(a[0][1], c[0][1])
