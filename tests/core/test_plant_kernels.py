"""The compiled FK of the contacts step (core/plant_kernels.py) equals the
numpy path it replaces: chain_world, and the whole planting of real pairs,
to 1e-9 of the skeleton's size (rotations to 1e-9)."""
import warnings

import numpy as np
import pytest

import morphplayer.core.plant_kernels as pk
from morphplayer.core.contacts import chain_world, effector_points, limb_chains
from morphplayer.core.foot_plant import plant_contacts
from morphplayer.io.load import load_placed
from tests.conftest import ROOT, data_file
from tests.core.test_foot_plant import pair


@pytest.fixture(scope="module")
def compiled():
    pk.warm_up(block=True)
    if pk.kernel() is None:
        pytest.skip(f"plant kernel not available: {pk.status()}")
    return pk.kernel()


def numpy_path(monkeypatch, fn):
    with monkeypatch.context() as m:
        m.setenv("MORPHPLAYER_KERNELS", "0")
        assert pk.kernel() is None
        return fn()


@pytest.mark.parametrize("translated", [False, True])
def test_chain_world_compiled_equals_numpy(compiled, monkeypatch, translated):
    m = load_placed(data_file("bvh/cmu_12_01_walk.bvh"))[0]
    chains, _ = limb_chains(m.skeleton, m)
    pts = effector_points(chains)
    lp = None
    if translated:  # animated offsets: every joint's own per frame
        rng = np.random.default_rng(3)
        lp = m.skeleton.offsets[None] * (1.0 + 0.1 * rng.standard_normal((m.num_frames, m.skeleton.num_joints, 1)))
    args = (m.skeleton, m.local_rot, m.root_pos, lp, pts)
    W, P, order, slot = chain_world(*args)
    W0, P0, order0, slot0 = numpy_path(monkeypatch, lambda: chain_world(*args))
    assert np.array_equal(order, order0) and np.array_equal(slot, slot0)
    assert np.max(np.abs(P - P0)) < 1e-9 * m.skeleton.size()
    assert np.max(np.abs(W - W0)) < 1e-9


@pytest.mark.parametrize("src,tgt,mapping", [
    ("bvh/01_01.bvh", "bvh/cmu_12_01_walk.bvh", "identity"),
    ("bvh/01_01.bvh", "gltf/Fox.glb", str(ROOT / "tests" / "data" / "map_cmu_fox.json")),
])
def test_planting_compiled_equals_numpy(compiled, monkeypatch, src, tgt, mapping):
    s, out, b, r = pair(data_file(src), data_file(tgt), mapping)
    run = lambda: plant_contacts(out, s, b, hips=(r.h_source, r.h_target), floor=r.ground)  # noqa: E731
    a = run()
    ref = numpy_path(monkeypatch, run)
    assert ref.target_contacts.any()                       # the case plants something
    assert np.array_equal(a.target_contacts, ref.target_contacts)
    assert np.array_equal(a.source_contacts, ref.source_contacts)
    assert np.max(np.abs(a.weights - ref.weights)) < 1e-9
    size = out.skeleton.size()
    assert np.max(np.abs(a.drop - ref.drop)) < 1e-9 * size
    assert np.max(np.abs(a.motion.local_rot - ref.motion.local_rot)) < 1e-9
    assert np.max(np.abs(a.motion.root_pos - ref.motion.root_pos)) < 1e-9 * size
