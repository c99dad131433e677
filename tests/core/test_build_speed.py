"""The build-time speed-ups of issue 11 (the first retarget of two skeletons
with contacts) compute what the code before them computed, exactly:

- ``body_symmetry.mirror_plane`` scores every candidate plane at once; the
  reference here is the loop it replaced (one plane at a time), and both must
  pick the same plane, bit for bit, on every real skeleton we have;
- ``Skeleton.rest_world`` / ``rest_end_positions`` / ``rest_extent`` are
  computed once per skeleton: equal to FK of the rest pose, and a caller
  writing the arrays it got changes nothing for the next one;
- ``find_ik_rig`` is computed once per skeleton and tolerance: the same rig
  as on a fresh copy of the skeleton, read-only end offsets;
- ``quat.qrot`` by component equals the ``np.cross`` formula bit for bit;
- (second round) ``quat.norm1``, which the body reading's per-joint loops
  call instead of ``np.linalg.norm``, equals it bit for bit; the facing
  cue's FK of one joint's path equals :func:`.fk.fk` bit for bit.
"""
import warnings

import numpy as np
import pytest
from scipy.spatial import cKDTree

from morphplayer.core.body_symmetry import geometry, mirror_plane, plane_candidates
from morphplayer.core.fk import end_site_positions, fk
from morphplayer.core.ik_rig import find_ik_rig
import morphplayer.core.body_structure as bs
from morphplayer.core.quat import norm1, qrot
from morphplayer.io.load import load_motion
from morphplayer.resources import asset_path
from tests.conftest import DATA, data_file


def _skeletons():
    files = sorted((DATA / "corpus" / "files").glob("*")) + [
        DATA / "bvh" / "01_01.bvh", DATA / "bvh" / "cmu_12_01_walk.bvh", DATA / "gltf" / "Fox.glb"]
    files = [f for f in files if f.exists()] + [asset_path("dog.bvh"), asset_path("human.bvh")]
    out = []
    for f in files:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the wasp's repaired weights, the robot's scale
            try:
                out.append((f.name, load_motion(f).skeleton))
            except Exception:  # noqa: BLE001 - a file this build cannot read is not this test's subject
                continue
    return out


def _mirror_plane_loop(g):
    """mirror_plane's scoring as it was before issue 11's speed work: one
    candidate plane at a time, the subtree means through COO matrices (the
    candidates themselves are plane_candidates', shared)."""
    from scipy.sparse import csr_matrix
    P, par, tol = g.P, g.parents, g.tol
    J = len(P)
    size, alike, cands = plane_candidates(g)
    sib = [(a, b) for _, _, a, b in alike if size[a] >= 2]
    if sib:
        members = [[j] for j in range(J)]
        for j in range(J - 1, 0, -1):
            members[par[j]].extend(members[j])
        rows = np.concatenate([np.full(size[a], i) for i, (a, _) in enumerate(sib)])
        cols_a = np.concatenate([members[a] for a, _ in sib])
        cols_b = np.concatenate([members[b] for _, b in sib])
        w = np.concatenate([np.full(size[a], 1.0 / size[a]) for a, _ in sib])
        Ma = csr_matrix((w, (rows, cols_a)), shape=(len(sib), J))
        Mb = csr_matrix((w, (rows, cols_b)), shape=(len(sib), J))
        weight = np.array([size[a] for a, _ in sib], float)
    best, best_score = (np.array([1.0, 0.0, 0.0]), float(np.median(P[:, 0]))), -1.0
    tree = cKDTree(P)
    for ci, n in enumerate(cands):
        h = P @ n
        for d0 in (float(np.median(h)), float(h[0]), float(0.5 * (h.min() + h.max()))):
            R = P - 2.0 * (h - d0)[:, None] * n
            off = np.abs(h - d0) > tol
            hit = tree.query(R)[0] < tol
            score = float((hit & off).sum() + 0.25 * (~off).sum())
            if sib:
                ha, hb = Ma @ h - d0, Mb @ h - d0
                split = (ha * hb < 0) & (np.minimum(np.abs(ha), np.abs(hb)) > tol)
                score += float(weight[split].sum())
            score /= (1.0 if ci == 0 else 1.15 if ci < 3 else 1.3)
            if score > best_score + 1e-9:
                best, best_score = (n, d0), score
    return best


def test_mirror_plane_equals_the_loop_on_every_real_skeleton():
    data_file("corpus/files")
    skels = _skeletons()
    assert len(skels) >= 20
    for name, sk in skels:
        g = geometry(sk)
        n, d0 = mirror_plane(g)
        n0, d00 = _mirror_plane_loop(g)
        assert np.array_equal(n, n0) and d0 == d00, name


def test_rest_pose_cached_equals_fk_and_callers_cannot_spoil_it():
    sk = load_motion(data_file("gltf/Fox.glb")).skeleton
    wr0, wp0 = fk(sk, sk.rest_rot, sk.offsets[0])
    e0 = end_site_positions(sk, wr0, wp0)
    wr, wp = sk.rest_world()
    assert np.array_equal(wr, wr0) and np.array_equal(wp, wp0)
    assert np.array_equal(sk.rest_end_positions(), e0)
    pts = np.concatenate([wp0, e0])
    assert np.array_equal(sk.rest_extent(), pts.max(0) - pts.min(0))
    wr[:] = 0.0  # a caller writing what it got (the copies are its own)
    wp[:] = 0.0
    sk.rest_extent()[:] = 0.0
    wr2, wp2 = sk.rest_world()
    assert np.array_equal(wr2, wr0) and np.array_equal(wp2, wp0)
    assert sk.size() == float(max((pts.max(0) - pts.min(0)).max(), 1e-9))


@pytest.mark.parametrize("name", ["quaternius_horse.glb", "quaternius_knight.glb", "godot_platformer_robot.glb"])
def test_ik_rig_cached_equals_a_fresh_skeletons(name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sk = load_motion(data_file(f"corpus/files/{name}")).skeleton
    rig = find_ik_rig(sk)
    assert find_ik_rig(sk) is rig                        # once per skeleton
    fresh = find_ik_rig(sk.with_rest_rot(sk.rest_rot))  # a new Skeleton object: computed anew
    assert fresh is not rig
    assert rig.effectors == fresh.effectors and rig.poles == fresh.poles and rig.gap == fresh.gap
    assert rig.end.keys() == fresh.end.keys()
    assert all(np.array_equal(rig.end[e], fresh.end[e]) for e in rig.end)
    if rig.end:
        with pytest.raises(ValueError):
            next(iter(rig.end.values()))[0] = 1.0   # read-only: no caller can change the next one's
    assert find_ik_rig(sk, tol=0.5) is not rig            # another tolerance, another rig


def test_qrot_by_component_equals_np_cross_bit_for_bit():
    rng = np.random.default_rng(5)
    for qs, vs in (((4,), (3,)), ((7, 4), (7, 3)), ((5, 6, 4), (6, 3)), ((9, 4), (3,))):
        q = rng.normal(size=qs)
        q /= np.linalg.norm(q, axis=-1, keepdims=True)
        v = rng.normal(size=vs) * 10.0
        t = 2.0 * np.cross(q[..., 1:], v)
        ref = v + q[..., :1] * t + np.cross(q[..., 1:], t)
        assert np.array_equal(qrot(q, v), ref)


# Second round (speed11b): the body reading's per-joint norms and the facing's FK.

def test_norm1_equals_np_linalg_norm_bit_for_bit():
    """``quat.norm1`` (the body reading's loops call it on single vectors) is
    numpy's own formula: equal bit for bit on every shape, scale and layout
    it meets, and numpy itself for other dtypes."""
    rng = np.random.default_rng(11)
    cases = [rng.normal(size=3) * s for s in (1e-300, 1e-160, 1e-8, 1.0, 1e3, 1e150, 1e300) for _ in range(200)]
    cases += [rng.normal(size=(40, 3))[::3, 1], rng.normal(size=(4, 3)), rng.normal(size=(3, 4)).T,
              np.zeros(3), np.array([np.inf, 1.0, 0.0]), np.array([np.nan, 0.0, 0.0]), rng.normal(size=17)]
    for v in cases:
        with np.errstate(over="ignore"):  # 1e300 squared: inf on both sides
            a, b = norm1(v), np.linalg.norm(v)
        assert (a == b) or (np.isnan(a) and np.isnan(b)), v
    assert norm1(np.array([3, 4])) == 5.0                                # ints: numpy's conversion
    f32 = rng.normal(size=3).astype(np.float32)
    assert norm1(f32) == float(np.linalg.norm(f32))                      # float32: numpy's own sum


def _motions():
    files = sorted((DATA / "corpus" / "files").glob("*")) + [
        DATA / "bvh" / "01_01.bvh", DATA / "bvh" / "cmu_12_01_walk.bvh", DATA / "gltf" / "Fox.glb"]
    out = []
    for f in [f for f in files if f.exists()] + [asset_path("dog.bvh"), asset_path("human.bvh")]:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                out.append((f.name, load_motion(f)))
            except Exception:  # noqa: BLE001 - a file this build cannot read is not this test's subject
                continue
    return out


def test_facing_path_fk_equals_fk_on_every_real_motion():
    """The facing cue's travel reads one joint's world position at the clip's
    first and last frames by FK down that joint's path alone: fk's numbers,
    bit for bit, for every joint of every real motion (translated joints
    included), on those two frames and on a run of frames."""
    data_file("corpus/files")
    motions = _motions()
    assert len(motions) >= 20
    for name, m in motions:
        sk, F = m.skeleton, m.num_frames
        for idx in ([0, F - 1], list(range(0, F, max(1, F // 7)))):
            lp = None if m.local_pos is None else m.local_pos[idx]
            _, wp = fk(sk, m.local_rot[idx], m.root_pos[idx], lp)
            for j in range(sk.num_joints):
                got = bs._path_positions(sk, m.local_rot[idx], m.root_pos[idx], lp, j)
                assert np.array_equal(got, wp[:, j].T), (name, j)


def _tokenize_before(name):
    """``naming.tokenize`` as it was before the second round: four group substitutions in turn."""
    import re
    s = re.split(r"[:|]", name)[-1] or name
    for rx in (r"([a-z])([A-Z])", r"([A-Z]+)([A-Z][a-z])", r"([A-Za-z])([0-9])", r"([0-9])([A-Za-z])"):
        s = re.sub(rx, r"\1 \2", s)
    return s


def test_tokenize_one_pass_equals_the_four_substitutions():
    """The one-pass word split gives the string the four substitutions gave,
    on every joint name of every real skeleton and on random names over
    every character class the patterns tell apart."""
    import random
    import re

    from morphplayer.core.naming import _CAMEL, tokenize  # noqa: PLC2701 - the module's own pattern, tested
    data_file("corpus/files")
    names = [n for _, sk in _skeletons() for n in sk.names]
    assert len(names) > 500
    rng = random.Random(11)
    names += ["".join(rng.choice("aAbBzZ09_.:| ") for _ in range(rng.randint(0, 14))) for _ in range(50000)]
    for n in names:
        s = re.split(r"[:|]", n)[-1] or n
        assert _CAMEL.sub(" ", s) == _tokenize_before(n), n
    assert tokenize("mixamorig:LeftUpLeg") == ["left", "up", "leg"]
    assert tokenize("LHipJoint") == ["l", "hip", "joint"]
    assert tokenize("b_Spine01_02") == ["b", "spine", "01", "02"]
    assert tokenize("IKTargetL2") == ["ik", "target", "l", "2"]
