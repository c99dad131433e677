"""The morph's rig: its evaluation paths (reference, small, crowd) and the
transition invariants on real pairs (DESIGN.md pipeline step 7)."""
import numpy as np
import pytest

from morphplayer.core.correspondence import identity_mapping
from morphplayer.core.fk import fk
from morphplayer.core.meta_skeleton import bind_for_morph, build_meta_skeleton, morph_alignment
from morphplayer.core.morph import MorphRig, TransitionPlan, yaw_matrix
from morphplayer.core.skinning import skinning_matrices
from morphplayer.core.quat import qmul
from tests.conftest import data_file


# ------------------------------------------------------------------ real pairs
def _load(name):
    from morphplayer.io.bvh import read_bvh
    from morphplayer.io.gltf import read_gltf
    if name.endswith(".bvh"):
        return read_bvh(data_file("bvh/" + name))
    path, anim = name.split("#")
    p = data_file("gltf/" + path) if not path.startswith("assets/") else _asset(path)
    return read_gltf(p).animations[anim]


def _asset(path):
    from pathlib import Path
    p = Path(__file__).resolve().parents[3] / path
    if not p.exists():
        pytest.skip(f"built-in asset {p} not generated yet")
    return p


def _map(name):
    from morphplayer.io.mapfile import read_mapfile
    from pathlib import Path
    root = Path(__file__).resolve().parents[3]
    return read_mapfile(root / name if not name.startswith("assets/") else _asset(name))


def _rig(ma, mb, mapping, loops=(False, False)):
    bound, side = bind_for_morph(mapping, ma.skeleton, mb.skeleton)
    meta = build_meta_skeleton(morph_alignment(bound), side)
    return MorphRig(meta, (ma, mb), loops)


def _side_fk(m, t, loop):
    lr, rp, lp = m.sample(t, "loop" if loop else "clamp")
    if loop:
        rp = rp + np.floor(t * m.fps / (m.num_frames - 1))[:, None] * (m.root_pos[-1] - m.root_pos[0]) * (1, 0, 1)
    return fk(m.skeleton, lr, rp, lp)


def _max_speed(P, t):
    return float((np.linalg.norm(np.diff(P, axis=0), axis=-1).max(axis=1) / np.diff(t)).max())


PAIRS = {
    # name: (A, B, map, loops, (a_start, b_start), length, first frame to skip in speeds)
    "cmu walk -> cmu run": ("02_01.bvh", "02_03.bvh", None, (False, False), (1.0, 0.3), 0.5, (1, 1)),
    "cmu walk -> fox walk": ("02_01.bvh", "Fox.glb#Walk", "tests/data/map_cmu_fox.json", (False, True),
                             (1.0, 0.1), 0.5, (1, 0)),
    "fox walk -> cmu walk": ("Fox.glb#Walk", "02_01.bvh", "tests/data/map_cmu_fox.json", (True, False),
                             (0.3, 1.0), 0.5, (0, 1)),
    "dog -> human": ("assets/dog.glb#Walk", "assets/human.glb#Walk", "assets/dog_to_human.map.json",
                     (True, True), (1.0, 1.2), 1.5, (0, 0)),
    "human -> dog": ("assets/human.glb#Walk", "assets/dog.glb#Walk", "assets/dog_to_human.map.json",
                     (True, True), (0.5, 2.0), 1.5, (0, 0)),
}


def _clip(name):
    if name.startswith("assets/"):
        from morphplayer.io.gltf import read_gltf
        path, anim = name.split("#")
        return read_gltf(_asset(path)).animations[anim]
    return _load(name)


@pytest.mark.parametrize("case", list(PAIRS))
def test_transition_invariants(case):
    """w = 0 before the window: A's joints where A's FK puts them; w = 1 after:
    B's where B's FK does (up to the one rigid transform about +Y); inside: no
    joint faster than twice the fastest joint of A or B; w monotone, easing."""
    a_name, b_name, map_name, loops, (ta0, tb0), L, skip = PAIRS[case]
    ma, mb = _clip(a_name), _clip(b_name)
    mapping = identity_mapping(ma.skeleton, mb.skeleton) if map_name is None else _map(map_name)
    rig = _rig(ma, mb, mapping, loops)
    meta = rig.meta
    plan = TransitionPlan(ta0, tb0, L, "smoothstep")
    yaw, shift = rig.realign(plan)
    fps = ma.fps
    t = np.arange(int((plan.end + 0.4) * fps) + 1) / fps
    ta, tb, w = plan.times(t)
    out = rig.evaluate(ta[:, None][:, 0][:1], tb[:1], w[:1])  # N = 1 path runs too
    lr, rp, lp = rig.pose(ta, tb, w)
    P = fk(meta.skeleton, lr, rp, lp)[1]
    # the fast path gives the same poses
    fast = rig.evaluate(ta[::7][:5], tb[::7][:5], w[::7][:5]).world[..., :3, 3]
    size = max(ma.skeleton.size(), mb.skeleton.size())
    assert np.abs(fast - P[::7][:5]).max() < 1e-6 * size
    assert np.abs(out.world[0, :, :3, 3] - P[0]).max() < 1e-6 * size
    # w: 0 before, 1 after, monotone, easing at both ends
    assert np.all(w[t < plan.start] == 0) and np.all(w[t > plan.end] == 1) and np.all(np.diff(w) >= 0)
    # before: A reproduced
    before, after = w == 0, w == 1
    assert before.sum() >= 5 and after.sum() >= 5
    PA = _side_fk(ma, ta, loops[0])[1]
    ha = ma.skeleton.height()
    assert np.abs(P[before][:, meta.node_a] - PA[before]).max() < 1e-4 * ha
    # after: B reproduced up to one rotation about +Y and a shift
    PB = _side_fk(mb, tb, loops[1])[1] @ yaw_matrix(yaw).T + shift
    hb = mb.skeleton.height()
    assert np.abs(P[after][:, meta.node_b] - PB[after]).max() < 1e-4 * hb
    # vertically, B's ground (median lowest point of its clip) is put on A's
    assert shift[1] == rig.ground(0) - rig.ground(1)
    assert abs(shift[1]) < 0.02 * max(ha, hb)  # these clips' floors are all near y = 0
    # inside: no joint moves faster than twice the fastest joint of A or B
    def clip_speed(m, loop, k0):
        tt = (np.arange(k0, m.num_frames) / m.fps) if not loop else np.arange(int(m.duration * fps)) / fps
        return _max_speed(_side_fk(m, tt, loop)[1], tt)
    vmax = max(clip_speed(ma, loops[0], skip[0]), clip_speed(mb, loops[1], skip[1]))
    inside = np.nonzero((w > 0) & (w < 1))[0]
    sl = slice(inside[0] - 1, inside[-1] + 2)
    assert _max_speed(P[sl], t[sl]) <= 2.0 * vmax
    # one-side bones shrink away / grow in; paired bones lerp exactly
    ln = rig.evaluate(ta[inside[::5]], tb[inside[::5]], w[inside[::5]]).length
    wl = w[inside[::5]][:, None]
    expect = meta.length[0] + wl * (meta.length[1] - meta.length[0])
    expect[:, 0] = 0.0
    if not rig._animated:
        assert np.allclose(ln, expect, atol=1e-9 * size)


def test_realignment_puts_b_on_a_at_the_window_start():
    ma, mb = _clip("02_01.bvh"), _clip("07_01.bvh")
    rig = _rig(ma, mb, identity_mapping(ma.skeleton))
    plan = TransitionPlan(1.0, 0.8, 0.6)
    yaw, shift = rig.realign(plan)
    top = rig.meta.top
    pa = _side_fk(ma, np.array([1.0]), False)[1][0, rig.meta.joint[0, top]]
    pb = _side_fk(mb, np.array([0.8]), False)[1][0, rig.meta.joint[1, top]] @ yaw_matrix(yaw).T + shift
    assert np.allclose(pa[[0, 2]], pb[[0, 2]], atol=1e-9)
    # heading kept: the hips' headings at the window agree on average
    from morphplayer.core.quat import heading_angle
    from morphplayer.core.quat import qconj
    u = np.linspace(0, 0.6, 16)
    wa = rig.side_world(0, 1.0 + u)[0][:, top]
    wb = rig.side_world(1, 0.8 + u)[0][:, top]
    ang = heading_angle(qmul(wa, qconj(wb)))
    assert abs(np.arctan2(np.sin(ang).mean(), np.cos(ang).mean())) < 1e-9  # rig already re-aligned


def test_crowd_path_matches_single_path_and_skins():
    """N > SMALL (float32 crowd path) equals N = 1 and the readable pose; skinning
    at w = 0 / 1 is each character's own skinning (B after re-alignment)."""
    from morphplayer.io.gltf import read_gltf
    fox = read_gltf(data_file("gltf/Fox.glb"))
    ma, mb = _clip("02_01.bvh"), fox.animations["Walk"]
    bound, side = bind_for_morph(_map("tests/data/map_cmu_fox.json"), ma.skeleton, mb.skeleton)
    meta = build_meta_skeleton(morph_alignment(bound), side)
    mesh = fox.mesh
    jm = np.array([mb.skeleton.index[n] for n in mesh.skeleton.names])
    rig = MorphRig(meta, (ma, mb), (False, True), (None, (jm, mesh.inverse_bind)))
    rig.set_realign(0.4, (3.0, 0.0, -2.0))
    rng = np.random.default_rng(3)
    N = 24
    ta, tb, w = rng.uniform(0.05, 2.5, N), rng.uniform(0, 2.0, N), rng.uniform(0, 1, N)
    w[:3] = (0.0, 1.0, 1.0)
    big = rig.evaluate(ta, tb, w)
    size = mb.skeleton.size()
    for k in range(N):
        one = rig.evaluate(ta[k], tb[k], w[k])
        assert np.abs(big.world[k] - one.world[0]).max() < 2e-5 * size
        for s in range(2):
            assert np.abs(big.skin[s][k] - one.skin[s][0]).max() < 2e-5 * size
    # w = 0: A's skinning from A's own FK (rest pose as bind pose)
    one = rig.evaluate(ta[0], tb[0], 0.0)
    r, p = _side_fk(ma, ta[:1], False)
    ib = np.linalg.inv(_mats(*ma.skeleton.rest_world()))
    assert np.abs(one.skin[0][0] - skinning_matrices(r[0], p[0], ib)).max() < 1e-6 * ma.skeleton.size()
    # w = 1: B's mesh skinning from B's FK, re-aligned
    one = rig.evaluate(ta[1], tb[1], 1.0)
    r, p = _side_fk(mb, tb[1:2], True)
    yq = np.array([np.cos(0.2), 0.0, np.sin(0.2), 0.0])
    r = qmul(yq, r[0])
    p = p[0] @ yaw_matrix(0.4).T + (3.0, 0.0, -2.0)
    ref = skinning_matrices(r[jm], p[jm], mesh.inverse_bind)
    assert np.abs(one.skin[1][0] - ref).max() < 1e-6 * size
    assert np.allclose(one.sigma[1], 1.0) and np.allclose(rig.evaluate(ta[0], tb[0], 0.0).sigma[0], 1.0)
    # the fox's tail vanishes at w = 0 (its own side's scale 0), A's fingers at w = 1
    tail = [i for i, n in enumerate(mesh.skeleton.names) if "Tail" in n]
    assert np.allclose(rig.evaluate(0.5, 0.5, 0.0).sigma[1][0][tail], 0.0)
    fingers = [ma.skeleton.index[n] for n in ("LeftFingerBase", "LThumb", "RightHandIndex1")]
    assert np.allclose(rig.evaluate(0.5, 0.5, 1.0).sigma[0][0][fingers], 0.0)


def _mats(wr, wp):
    from morphplayer.core.skinning import world_affine
    return world_affine(wr, wp)
