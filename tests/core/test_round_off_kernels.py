"""Compiled paths that agree with their numpy references to round-off, not
bit for bit (issue 11, speed, seventh round): the retarget statistics'
heights through :func:`morphplayer.core.plant_kernels.chain_fk`
(:func:`.body_height.pose_heights`), and the alignment's branching-joint fit
(:mod:`morphplayer.core.chain_loops` against :func:`.chain_fit.chain_rotation`).
Tolerances: 1e-12 (of the figure's size for lengths), far above the ~1e-16
they differ by and far below any real change."""
import numpy as np
import pytest

import morphplayer.core.plant_kernels as pk
from morphplayer.core.body_height import height_tables, pose_heights
from morphplayer.core.chain_fit import ITERS, chain_rotation
from morphplayer.core.retarget import build_retargeter
from morphplayer.io.load import load_placed
from tests.conftest import data_file
from tests.core.test_foot_plant import cases


@pytest.fixture(scope="module")
def compiled():
    pk.warm_up(block=True)
    if pk.kernel("fk") is None or pk.kernel("chain") is None:
        pytest.skip(f"plant kernels not available: {pk.status()}")


def _numpy(monkeypatch, fn):
    with monkeypatch.context() as m:
        m.setenv("MORPHPLAYER_KERNELS", "0")
        assert pk.kernel("fk") is None
        return fn()


@pytest.mark.parametrize("spec", ["bvh/01_01.bvh", "gltf/Fox.glb", "corpus/files/quaternius_horse.glb"])
def test_pose_heights_compiled_within_round_off(compiled, monkeypatch, spec):
    m = load_placed(data_file(spec))[0]
    S = m.skeleton
    tab = height_tables(S)
    idx = np.arange(0, m.num_frames, 7)
    for lp in ((None,) if m.local_pos is None else (None, m.local_pos[idx])):
        run = lambda: pose_heights(S, tab, m.local_rot[idx], m.root_pos[idx, 1], lp)  # noqa: E731
        got, want = run(), _numpy(monkeypatch, run)
        size = S.size()
        for g, w in zip(got, want):
            assert g.shape == w.shape
            assert np.max(np.abs(g - w)) <= 1e-12 * size
        assert np.ptp(want[0]) > 0.1 * size  # real poses, not all at one height


@pytest.mark.parametrize("name", list(cases()))
def test_retarget_statistics_compiled_within_round_off(compiled, monkeypatch, name):
    """Scale, hip heights, floor and lift of real pairs (IK effectors among
    them: the corpus horse's hooves) with the compiled heights and fit."""
    s, _, b, _ = cases()[name]()
    got = build_retargeter(b, s)
    b.cache.clear()  # the alignment and plan again, on the numpy path
    want = _numpy(monkeypatch, lambda: build_retargeter(b, s))
    for f in ("scale", "h_source", "h_target"):
        assert abs(getattr(got, f) - getattr(want, f)) <= 1e-12 * abs(getattr(want, f)), f
    size = max(b.source.size(), b.target.size())
    for f in ("ground", "lift"):
        assert abs(getattr(got, f) - getattr(want, f)) <= 1e-12 * size, f
    assert np.max(np.abs(got.anchor - want.anchor)) <= 1e-12 * size


def _problem(rng, nb, nc):
    unit = lambda a: a / np.linalg.norm(a, axis=1, keepdims=True)  # noqa: E731
    X, Y = unit(rng.normal(size=(nb, 3))), unit(rng.normal(size=(nb, 3)))
    V, C, U = rng.normal(size=(nc, 3)), rng.normal(size=(nc, 3)) * 0.5, unit(rng.normal(size=(nc, 3)))
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    R0 = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                   [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                   [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    return X, Y, rng.uniform(0.1, 2, nb), V, C, U, rng.uniform(0.1, 2, nc), rng.uniform(0.5, 2, nc), R0


def test_chain_loop_within_round_off_of_chain_rotation(compiled, monkeypatch):
    """Random problems (reflections among them: half of random H have det < 0),
    and a rank-one one (collinear rows: the plain fit R0 is kept)."""
    rng = np.random.default_rng(7)
    fn = pk.kernel("chain")
    probs = [_problem(rng, int(rng.integers(1, 4)), int(rng.integers(1, 4))) for _ in range(300)]
    X, Y, wb, V, C, U, wc, L1, R0 = _problem(rng, 1, 1)
    probs.append((X, Y, wb, X.copy(), np.zeros((1, 3)), Y.copy(), wc, L1, R0))  # H = w x y^T: rank one
    flips = 0
    for p in probs:
        want = _numpy(monkeypatch, lambda: chain_rotation(*p, 1e-9))
        out = np.empty((3, 3))
        fn(*p, 1e-9, ITERS, out)
        assert np.max(np.abs(out - want)) <= 1e-12, p
        assert np.allclose(out @ out.T, np.eye(3), atol=1e-12) and np.linalg.det(out) > 0
        Hb = sum(w * np.outer(x, y) for w, x, y in zip(p[2], p[0], p[1]))  # the second start's first round:
        flips += np.linalg.det(Hb + (p[3] * (p[6] / p[7])[:, None]).T @ (p[5] - p[4] / p[7][:, None])) < 0
    assert np.array_equal(out, probs[-1][-1])  # the collinear case keeps R0
    assert flips > 30  # the reflection branch ran


def test_half_angle_equals_the_trigonometric_turn():
    """The IK's half-angle turn (plant_loops.half_angle) against
    ``h = (acos(c1) - atan2(y0, x0)) / 2``: random angles, straight and folded
    limbs (c1 = +-1), a zero vector (atan2(0, 0) = 0), and differences near a
    half turn (its trigonometric fallback)."""
    import math
    from morphplayer.core.plant_loops import half_angle
    rng = np.random.default_rng(3)
    cases = [(float(c), float(y), float(x)) for c, y, x in zip(rng.uniform(-1, 1, 3000), rng.uniform(0, 2, 3000),
                                                                rng.normal(size=3000))]
    cases += [(1.0, 0.3, 0.4), (-1.0, 0.3, 0.4), (0.2, 0.0, 0.0), (1.0 - 1e-15, 1e-9, 1.0), (-1.0, 0.0, 1.0),
              (-1.0, 1e-5, 1.0), (math.cos(3.1), 0.0, -1.0)]
    fallback = 0
    for c1, y0, x0 in cases:
        h = 0.5 * (math.acos(c1) - math.atan2(y0, x0))
        s, c = half_angle(c1, y0, x0)
        assert abs(s - math.sin(h)) <= 1e-12 and abs(c - math.cos(h)) <= 1e-12, (c1, y0, x0)
        fallback += abs(h) > 0.5 * math.pi - 1e-3
    assert fallback >= 2
