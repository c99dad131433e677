"""The retarget statistics' heights (:func:`morphplayer.core.body_height.pose_heights`)
through :func:`morphplayer.core.contacts.chain_world` (issue 11, speed,
seventh round): the compiled pass and the numpy levels give the same bits
(so a retarget never depends on whether the kernels had finished warming
up), and both equal full FK's heights to round-off (1e-12 of the figure's
size: the sums run in another order than the matmul they replace)."""
import numpy as np
import pytest

import morphplayer.core.plant_kernels as pk
from morphplayer.core.body_height import height_tables, lowest_points, pose_heights
from morphplayer.core.fk import fk
from morphplayer.core.retarget import build_retargeter
from morphplayer.io.load import load_placed
from tests.conftest import data_file
from tests.core.test_foot_plant import cases


@pytest.fixture(scope="module")
def compiled():
    pk.warm_up(block=True)
    if pk.kernel("fk") is None:
        pytest.skip(f"plant kernels not available: {pk.status()}")


def _numpy(monkeypatch, fn):
    with monkeypatch.context() as m:
        m.setenv("MORPHPLAYER_KERNELS", "0")
        assert pk.kernel("fk") is None
        return fn()


@pytest.mark.parametrize("spec", ["bvh/01_01.bvh", "gltf/Fox.glb", "corpus/files/quaternius_horse.glb"])
def test_pose_heights_same_bits_both_paths_and_fk_to_round_off(compiled, monkeypatch, spec):
    m = load_placed(data_file(spec))[0]
    S = m.skeleton
    tab = height_tables(S)
    idx = np.arange(0, m.num_frames, 7)
    for lp in ((None,) if m.local_pos is None else (None, m.local_pos[idx])):
        run = lambda: pose_heights(S, tab, m.local_rot[idx], m.root_pos[idx, 1], lp)  # noqa: E731
        got, want = run(), _numpy(monkeypatch, run)
        for g, w in zip(got, want):
            assert g.shape == w.shape and np.array_equal(g, w)
        rp = m.root_pos[idx]
        wr, wp = fk(S, m.local_rot[idx], rp, lp)
        low = lowest_points(S, wr, wp)
        size = S.size()
        assert np.max(np.abs(got[0] - wp[..., 1].T)) <= 1e-12 * size
        assert np.max(np.abs(got[2] - low)) <= 1e-12 * size
        assert np.ptp(want[0]) > 0.1 * size  # real poses, not all at one height


@pytest.mark.parametrize("name", list(cases()))
def test_retarget_statistics_same_bits_both_paths(compiled, monkeypatch, name):
    """Scale, hip heights, floor, lift and anchor of real pairs (IK effectors
    among them: the corpus horse's hooves), kernels warm and off."""
    s, _, b, _ = cases()[name]()
    got = build_retargeter(b, s)
    b.cache.clear()  # the alignment and plan again, on the numpy path
    want = _numpy(monkeypatch, lambda: build_retargeter(b, s))
    for f in ("scale", "h_source", "h_target", "ground", "lift"):
        assert getattr(got, f) == getattr(want, f), f
    assert np.array_equal(got.anchor, want.anchor)
