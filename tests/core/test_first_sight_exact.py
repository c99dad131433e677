"""The first sight's float rewrites (issue 11, speed, sixth round) compute
what main computed before them, bit for bit.

- :func:`.fk.fk_single` (a skeleton's rest FK on Python floats) equals
  :func:`.fk.fk` then :func:`.fk.end_site_positions`: values and strides;
- :func:`.body_symmetry.median_exact` equals ``np.median``; parsed names are the
  :class:`.naming.JointName` constructor's objects;
- :func:`.body_symmetry.nearest_distances` equals cKDTree's ``query``, and
  :func:`.body_symmetry.subtree_means` the CSR mean operators it replaced;
- the body reading (:func:`.body_labels.label_body`, every field of its
  structure) and the IK rig of every real skeleton we have, with and without
  its clip, hash to what main gave before the rewrite
  (``tests/data/body_reading_ref.json``, written by main 4eb7a90).

An intended change of the body reading rewrites the reference:
``PYTHONPATH=. .venv/bin/python tests/core/test_first_sight_exact.py`` (say so).
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.spatial import cKDTree

HERE = Path(__file__).resolve().parents[1]  # tests/
REF = HERE / "data" / "body_reading_ref.json"


def _files():
    from tests.conftest import DATA
    from morphplayer.resources import asset_path
    files = sorted((DATA / "corpus" / "files").glob("*")) + [
        DATA / "bvh" / n for n in ("01_01.bvh", "02_01.bvh", "cmu_12_01_walk.bvh")] + [
        DATA / "gltf" / n for n in ("Fox.glb", "CesiumMan.glb", "RiggedFigure.glb")]
    return [f for f in files if f.exists()] + [asset_path("dog.bvh"), asset_path("human.bvh")]


def _motions():
    from morphplayer.io.load import load_motion
    out = []
    for f in _files():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the wasp's repaired weights, the robot's scale
            try:
                out.append((f.name, load_motion(f)))
            except Exception:  # noqa: BLE001 - a file this build cannot read is not this test's subject
                continue
    return out


def _ser(x):
    """A stable, exact description of a result: arrays by dtype, shape and
    bytes, floats by hex, numpy scalars apart from Python ones, dataclasses
    field by field (a skeleton by name only: it is the input)."""
    from morphplayer.core.skeleton import Skeleton
    if isinstance(x, Skeleton):
        return "skeleton"
    if isinstance(x, np.ndarray):
        return ("nd", x.dtype.str, x.shape, x.tobytes().hex())
    if isinstance(x, np.generic):
        return ("np", type(x).__name__, x.tobytes().hex())
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return (type(x).__name__, [(f.name, _ser(getattr(x, f.name))) for f in dataclasses.fields(x)])
    if isinstance(x, dict):
        return ("dict", [(_ser(k), _ser(v)) for k, v in x.items()])
    if isinstance(x, (list, tuple)):
        return (type(x).__name__, [_ser(v) for v in x])
    if isinstance(x, float):
        return ("float", x.hex())
    if isinstance(x, (bool, int, str, type(None))):
        return (type(x).__name__, x)
    return (type(x).__name__, [(k, _ser(v)) for k, v in sorted(vars(x).items())])


def _readings() -> dict:
    """``{file|clip: sha256}`` of each body reading and IK rig, on fresh skeletons."""
    from morphplayer.core.body_labels import label_body
    from morphplayer.core.ik_rig import find_ik_rig
    from morphplayer.core.motion import Motion
    out = {}
    for name, m in _motions():
        for with_clip in (False, True):
            s = m.skeleton.with_rest_rot(m.skeleton.rest_rot)  # every per-skeleton cache misses
            clip = Motion(s, m.fps, m.local_rot, m.root_pos, m.local_pos, m.name) if with_clip else None
            desc = repr((_ser(label_body(s, clip)), _ser(find_ik_rig(s))))
            out[f"{name}|{'clip' if with_clip else 'rest'}"] = hashlib.sha256(desc.encode()).hexdigest()
    return out


def test_body_readings_equal_mains_bit_for_bit():
    from tests.conftest import data_file
    data_file("corpus/files")
    ref = json.loads(REF.read_text())
    got = _readings()
    assert len(got) >= 50
    assert got.keys() == ref.keys()
    differ = [k for k in ref if got[k] != ref[k]]
    assert not differ, differ


def test_fk_single_equals_fk_and_end_sites_on_every_real_skeleton():
    from tests.conftest import data_file
    from morphplayer.core.fk import end_site_positions, fk, fk_single
    data_file("corpus/files")
    motions = _motions()
    assert len(motions) >= 20
    rng = np.random.default_rng(3)
    for name, m in motions:
        s = m.skeleton
        poses = [(s.rest_rot, s.offsets[0]), (m.local_rot[m.num_frames // 2], m.root_pos[m.num_frames // 2])]
        q = rng.normal(size=(s.num_joints, 4))
        poses.append((q / np.linalg.norm(q, axis=1, keepdims=True), rng.normal(size=3) * 100.0))
        for rot, root in poses:
            wr, wp = fk(s, rot, root)
            ends = end_site_positions(s, wr, wp)
            wr1, wp1, ends1 = fk_single(s, rot, root)
            for a, b in ((wr, wr1), (wp, wp1), (ends, ends1)):
                assert a.shape == b.shape and a.tobytes() == b.tobytes(), name  # -0.0 and NaN bits too
                assert a.size == 0 or a.strides == b.strides, name  # the same layout for BLAS products


def test_median_exact_equals_np_median():
    from morphplayer.core.body_symmetry import median_exact
    rng = np.random.default_rng(7)
    for n in list(range(1, 40)) + [101, 256]:
        for _ in range(20):
            x = rng.normal(size=n) * 10.0 ** rng.uniform(-8, 8)
            x[rng.random(n) < 0.2] = 0.0  # ties and zeros
            assert np.float64(median_exact(x)).tobytes() == np.float64(np.median(x)).tobytes()
            H = rng.normal(size=(n, 5))
            assert median_exact(H, axis=0).tobytes() == np.median(H, axis=0).tobytes()
    with_nan = np.array([1.0, np.nan, 2.0])
    assert np.isnan(median_exact(with_nan)) and np.isnan(np.median(with_nan))
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numpy's mean-of-empty warning
        assert np.isnan(median_exact(np.zeros(0)))


def test_nearest_distances_equal_kdtree_query():
    from morphplayer.core.body_symmetry import nearest_distances
    rng = np.random.default_rng(9)
    for J, M in [(3, 10), (24, 360), (31, 5859), (60, 4000)]:  # the last two: over the brute-force bound
        for _ in range(10):
            P = rng.normal(size=(J, 3)) * rng.uniform(0.01, 100.0)
            Q = np.concatenate([P[rng.integers(0, J, M // 2)] + rng.normal(size=(M // 2, 3)) * 1e-3,
                                rng.normal(size=(M - M // 2, 3))])
            assert nearest_distances(P, Q).tobytes() == cKDTree(P).query(Q)[0].tobytes()


@pytest.mark.parametrize("longest", [1, 5, 32, 33, 80])
def test_subtree_means_equal_the_csr_operators(longest):
    from morphplayer.core.body_symmetry import subtree_means
    rng = np.random.default_rng(longest)
    J = 120
    for _ in range(10):
        rows = [sorted(rng.choice(J, size=int(rng.integers(1, longest + 1)), replace=False).tolist())
                for _ in range(int(rng.integers(1, 12)))]
        rows[0] = sorted(rng.choice(J, size=longest, replace=False).tolist())
        w = [1.0 / len(r) for r in rows]
        H = rng.normal(size=(J, 7)) * 10.0 ** rng.uniform(-5, 5)
        ptr = np.concatenate([[0], np.cumsum([len(r) for r in rows])])
        M = csr_matrix((np.concatenate([np.full(len(r), x) for r, x in zip(rows, w)]),
                        np.concatenate(rows), ptr), shape=(len(rows), J))
        assert subtree_means(rows, w, J)(H).tobytes() == np.asarray(M @ H).tobytes()


def test_parsed_names_are_the_constructors_objects():
    """parse_names builds its JointName objects without the frozen dataclass's
    __init__: each must be the constructor's object, field for field (a field
    added to JointName and not set there fails here)."""
    from morphplayer.core.naming import JointName, parse_names
    names = ["mixamorig:LeftUpLeg", "Hips", "b_Spine01_02", "thigh.L", "HeadTop_End", "RightHandIndex4", "j_015"]
    for jn in parse_names(names):
        ref = JointName(**dataclasses.asdict(jn))
        assert jn == ref and vars(jn) == vars(ref) and hash(jn) == hash(ref) and repr(jn) == repr(ref)
        with pytest.raises(dataclasses.FrozenInstanceError):
            jn.side = 2


if __name__ == "__main__":
    sys.path.insert(0, str(HERE.parent))
    REF.write_text(json.dumps(_readings(), indent=0, sort_keys=True) + "\n")
    print(f"wrote {REF}")
