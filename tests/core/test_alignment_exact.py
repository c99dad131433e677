"""The alignment's float rewrite (issue 11, speed) gives main's numbers bit for bit.

``tests/data/alignment_ref.npz`` holds every array field of :class:`Alignment`
(aligned rest local rotations, world rest rotations and positions of both
sides, residuals, bone axes), the methods and the references, made by the
numpy implementation before the rewrite (main 6ae1505; rewritten once since,
when the chain fit's result took the exact single-matrix conversion: its
rotations moved by round-off, at most 4e-15, the plain fit's not at all) for
real pairs that go
through every branch: identity map, map files, many-to-one, and corpus pairs
with ``map suggest``'s maps (stored here, so the suggestion's own changes do
not move the test), each with the chain-aware fit on and off.  Equal means
``np.array_equal``: the per-joint loop does numpy's operations in numpy's
order on Python floats, and nothing is allowed to round differently.  The
full check over bench_composite.py's 34 pairs: ``benchmarks/bench_align_ab.py``.

An intended change of the alignment rewrites the file:
``PYTHONPATH=. .venv/bin/python tests/core/test_alignment_exact.py`` (say so).
"""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parents[1]  # tests/
REF = HERE / "data" / "alignment_ref.npz"
DATA = Path(os.environ.get("MORPHPLAYER_TEST_DATA", HERE.parent.parent / "shared" / "data"))

# (label, source file, target file, map: "identity", a map file under tests/data, or suggested pairs)
CASES = [
    ("01_01 -> 12_01", "bvh/01_01.bvh", "bvh/cmu_12_01_walk.bvh", "identity"),
    ("01_01 -> Fox", "bvh/01_01.bvh", "gltf/Fox.glb", "map_cmu_fox.json"),
    ("Fox -> 01_01", "gltf/Fox.glb", "bvh/01_01.bvh", "map_fox_cmu.json"),
    ("dog -> Fox", "asset:dog.bvh", "gltf/Fox.glb", "map_dog_fox.json"),
    ("shark -> 01_01", "corpus/files/quaternius_shark.glb", "bvh/01_01.bvh", "suggest"),
    ("quaternius_horse -> dog", "corpus/files/quaternius_horse.glb", "asset:dog.bvh", "suggest"),
    ("makehuman_default_tpose -> cmu 01_01", "corpus/files/makehuman_default_tpose.bvh", "bvh/01_01.bvh", "suggest"),
    ("cmu 02_01 -> quaternius_mech_stan", "bvh/02_01.bvh", "corpus/files/quaternius_mech_stan.glb", "suggest"),
]
FIELDS = ("local", "src_wr", "src_wp", "wr", "wp", "res", "axis")


def _load(rel: str):
    from morphplayer.io.load import load_motion
    if rel.startswith("asset:"):
        from morphplayer.resources import assets_dir
        return load_motion(assets_dir() / rel[6:])
    p = DATA / rel
    if not p.exists():
        pytest.skip(f"real test data {p} not found (set MORPHPLAYER_TEST_DATA)")
    return load_motion(p)


def _bound(src_rel, tgt_rel, how, pairs=None):
    from morphplayer.core.correspondence import Mapping, bind_mapping, identity_mapping
    from morphplayer.io.mapfile import read_mapfile
    s, t = _load(src_rel), _load(tgt_rel)
    if how == "identity":
        m = identity_mapping(s.skeleton, t.skeleton)
    elif how == "suggest":
        if pairs is None:
            from morphplayer.core.suggest import suggest_mapping
            pairs = [(p.source, p.target) for p in suggest_mapping(s.skeleton, t.skeleton, source_motion=s,
                                                                    target_motion=t)]
        m = Mapping([tuple(p) for p in pairs])
    else:
        m = read_mapfile(HERE / "data" / how)
    return bind_mapping(m, s.skeleton, t.skeleton), m


def _fields(al) -> dict:
    return dict(local=al.target.rest_rot, src_wr=al.src_rest_rot, src_wp=al.src_rest_pos, wr=al.tgt_rest_rot,
                wp=al.tgt_rest_pos, res=al.residual_deg, axis=al.bone_axis)


@pytest.fixture(scope="module")
def ref():
    if not REF.exists():
        pytest.skip(f"{REF} missing")
    with np.load(REF) as z:
        return {k: z[k] for k in z.files}


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
@pytest.mark.parametrize("chain", [True, False], ids=["chain-fit", "plain-fit"])
def test_alignment_bit_identical_to_reference(ref, case, chain):
    from morphplayer.core.alignment import align
    label, s, t, how = case
    key = f"{label}|{'on' if chain else 'off'}"
    pairs = json.loads(str(ref[f"{label}|pairs"])) if how == "suggest" else None
    b, _ = _bound(s, t, how, pairs)
    al = align(b, chain_fit=chain)
    got = _fields(al)
    for f in FIELDS:
        want = ref[f"{key}|{f}"]
        assert got[f].shape == want.shape, f
        assert np.array_equal(got[f], want), (f, float(np.abs(got[f] - want).max()))
    assert list(al.method) == json.loads(str(ref[f"{key}|method"]))
    assert [list(r) for r in al.refs] == json.loads(str(ref[f"{key}|refs"]))


def test_reference_covers_every_method(ref):
    """The cases reach each way of aligning a joint (else the test could not fail there)."""
    seen = set()
    for k in ref:
        if k.endswith("|method"):
            seen |= set(json.loads(str(ref[k])))
    assert {"kabsch", "direction+twist", "direction", "tip", "unmapped"} <= seen, seen


def test_mat3_to_quat_exact1_is_scipys_bit_for_bit():
    """The Kabsch fits' quaternion without scipy: equal to quat.mat3_to_quat on
    random rotations, near-identity ones, half turns (each branch of the
    formula) and, through its fallback, a matrix scipy orthogonalises."""
    from morphplayer.core.quat import mat3_to_quat
    from morphplayer.core.quat_tuple import mat3_to_quat_exact1
    rng = np.random.default_rng(11)
    mats = []
    for k in range(3000):
        A = rng.normal(size=(3, 3)) * (1e-3 if k % 3 == 0 else 1.0) + (np.eye(3) if k % 3 == 0 else 0.0)
        U, _, Vt = np.linalg.svd(A)
        R = U @ Vt
        mats.append(R if np.linalg.det(R) > 0 else -R)
    mats += [np.eye(3), np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0])]
    mats.append(np.eye(3) * (1.0 + 1e-9))  # not orthogonal: scipy's SVD path
    for R in mats:
        assert np.array_equal(mat3_to_quat_exact1(R), mat3_to_quat(R)), R


def _write():
    import morphplayer
    from morphplayer.core.alignment import align
    out = {}
    for label, s, t, how in CASES:
        b, m = _bound(s, t, how)
        if how == "suggest":
            out[f"{label}|pairs"] = np.array(json.dumps([list(p) for p in m.pairs]))
        for chain in (True, False):
            key = f"{label}|{'on' if chain else 'off'}"
            al = align(b, chain_fit=chain)
            for f, a in _fields(al).items():
                out[f"{key}|{f}"] = np.asarray(a)
            out[f"{key}|method"] = np.array(json.dumps(list(al.method)))
            out[f"{key}|refs"] = np.array(json.dumps([list(map(int, r)) for r in al.refs]))
    np.savez_compressed(REF, **out)
    print(f"wrote {REF} from {Path(morphplayer.__file__).parent} ({len(out)} arrays)", file=sys.stderr)


if __name__ == "__main__":
    _write()
