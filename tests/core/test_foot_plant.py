"""Foot contacts and planting on real pairs of different proportions: the
target's feet skate no more than the source's, never go below the floor,
blend in and out without a jump, and bones keep their lengths."""
import warnings

import numpy as np
import pytest

from morphplayer.core.contacts import (chain_world, detect_contacts, effector_points, foot_skate, limb_chains,
                                       runs)
from morphplayer.core.correspondence import Mapping, bind_either_way, bind_mapping, identity_mapping
from morphplayer.core.fk import motion_fk
from morphplayer.core.foot_plant import BLEND_SECONDS, plant_contacts, plant_weights
from morphplayer.core.motion import Motion
from morphplayer.core.retarget import build_retargeter
from morphplayer.core.suggest import suggest_mapping
from morphplayer.io.load import load_placed
from morphplayer.io.mapfile import read_mapfile
from morphplayer.resources import asset_path
from tests.conftest import ROOT, data_file


def pair(src_spec, tgt_spec, mapping=None):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        src = load_placed(src_spec)[0]
        tgt = load_placed(tgt_spec)[0]
    if mapping is None:
        mapping = Mapping([[p.source, p.target] for p in suggest_mapping(src.skeleton, tgt.skeleton)])
    elif mapping == "identity":
        mapping = identity_mapping(src.skeleton, tgt.skeleton)
    else:
        mapping = read_mapfile(mapping)
    b, _ = bind_either_way(mapping, src.skeleton, tgt.skeleton)
    r = build_retargeter(b, src)
    out = Motion(tgt.skeleton, src.fps, *r.pose(src.local_rot, src.root_pos, src.local_pos), src.name)
    return src, out, b, r


def cases():
    return {
        "cmu walk onto a taller man": lambda: pair(data_file("bvh/cmu_12_01_walk.bvh"), data_file("bvh/01_01.bvh"),
                                                   "identity"),
        "dog onto man": lambda: pair(asset_path("dog.bvh"), asset_path("human.bvh"), asset_path("dog_to_human.map.json")),
        "cmu man onto Fox": lambda: pair(data_file("bvh/cmu_12_01_walk.bvh"), data_file("gltf/Fox.glb"),
                                         ROOT / "tests" / "data" / "map_cmu_fox.json"),
        "cmu man onto corpus horse": lambda: pair(data_file("bvh/cmu_12_01_walk.bvh"),
                                                  data_file("corpus/files/quaternius_horse.glb")),
        # the horse's hooves hang from the root (IK effectors): its legs are not one chain
        "dog onto corpus horse": lambda: pair(asset_path("dog.bvh"), data_file("corpus/files/quaternius_horse.glb")),
    }


@pytest.fixture(scope="module", params=list(cases()))
def planted(request):
    src, out, b, r = cases()[request.param]()
    res = plant_contacts(out, src, b, hips=(r.h_source, r.h_target), floor=r.ground)
    return request.param, src, out, b, r, res


def test_target_skates_no_more_than_its_source(planted):
    name, src, out, b, r, res = planted
    assert res.target_contacts.any(), name
    ps = motion_fk(src)[1][:, res.source_points]
    src_skate = foot_skate(ps, res.source_contacts, src.fps, res.source_hip)
    before = motion_fk(out)[1][:, res.target_points]
    after = motion_fk(res.motion)[1][:, res.target_points]
    skate_before = foot_skate(before, res.target_contacts, src.fps, res.target_hip)
    skate_after = foot_skate(after, res.target_contacts, src.fps, res.target_hip)
    # Planted frames hold still to rounding: far below the source's own skate.
    assert skate_after <= src_skate + 1e-9, (name, src_skate, skate_before, skate_after)
    assert skate_before > skate_after


def test_no_effector_goes_below_the_floor(planted):
    name, src, out, b, r, res = planted
    chains, _ = limb_chains(out.skeleton)
    pts = effector_points(chains)
    wp = motion_fk(res.motion)[1][:, pts]
    assert wp[..., 1].min() >= res.target_floor - 1e-9 * res.target_hip, name


def test_bones_keep_their_lengths_and_unplanted_joints_their_rotations(planted):
    name, src, out, b, r, res = planted
    T = out.skeleton
    wp0, wp1 = motion_fk(out)[1], motion_fk(res.motion)[1]
    from morphplayer.core.retarget import body_root
    chains, _ = limb_chains(T)
    # IK effectors hanging from the root (a horse's hooves) follow their leg: their
    # offset from their parent changes, their distance to the leg's joint does not.
    rides = {e: (ch.b if ch.free and e == ch.c else ch.c) for ch in chains
             for e in ((ch.c,) if ch.free else ()) + ch.carried}
    bones = np.array([j for j in range(1, T.num_joints) if j != body_root(T) and j not in rides])
    par = T.parents[bones]
    L0 = np.linalg.norm(wp0[:, bones] - wp0[:, par], axis=-1)
    L1 = np.linalg.norm(wp1[:, bones] - wp1[:, par], axis=-1)
    assert np.max(np.abs(L1 - L0)) <= 1e-9 * T.size()
    for e, k in rides.items():
        d0, d1 = (np.linalg.norm(w[:, e] - w[:, k], axis=-1) for w in (wp0, wp1))
        assert np.max(np.abs(d1 - d0)) <= 1e-9 * T.size(), (name, T.names[e])
    touched = {j for ch in chains for j in (ch.a, ch.b, ch.c) + ch.carried}
    others = [j for j in range(T.num_joints) if j not in touched]
    assert np.array_equal(res.motion.local_rot[:, others], out.local_rot[:, others])


def test_weights_and_feet_move_without_a_jump(planted):
    """No jump in the blend weights larger than a smoothstep's steepest step
    over the shortest ramp the clip allows (its blend time, or the shortest
    gap between two contacts of one effector); and no planted effector moves
    more per frame than the fastest it moved before plus what that ramp adds."""
    name, src, out, b, r, res = planted
    ramp = int(np.ceil(BLEND_SECONDS * out.fps - 1e-9))
    a, s, col = runs(res.target_contacts)
    gaps = [a[i + 1] - (s[i] - 1) for i in range(len(a) - 1) if col[i + 1] == col[i]]
    r_min = min([ramp] + gaps)
    X = 1.5 / r_min                          # smoothstep's slope 3/2 over r_min frames
    dw = np.abs(np.diff(res.weights, axis=0))
    assert dw.max() <= 2 * X + 1e-12, (name, dw.max(), X, r_min, np.unravel_index(dw.argmax(), dw.shape))
    before = motion_fk(out)[1][:, res.target_points]
    after = motion_fk(res.motion)[1][:, res.target_points]
    step0 = np.linalg.norm(np.diff(before, axis=0), axis=-1).max(axis=0)
    step1 = np.linalg.norm(np.diff(after, axis=0), axis=-1).max(axis=0)
    # what the correction can add per frame: its size times the weight's steepest step
    corr = np.linalg.norm(after - before, axis=-1).max(axis=0)
    assert np.all(step1 <= step0 + 2 * X * corr + corr * 0.5 + 1e-9 * res.target_hip), name


def test_contacts_are_detected_on_feet_not_hands():
    src = load_placed(data_file("bvh/cmu_12_01_walk.bvh"))[0]
    chains, _ = limb_chains(src.skeleton, src)
    legs = [ch for ch in chains if ch.cls == "leg"]
    arms = [ch for ch in chains if ch.cls == "arm"]
    assert len(legs) == 2 and len(arms) == 2
    assert all(ch.tip >= 0 for ch in legs)
    from morphplayer.core.contacts import floor_height
    from morphplayer.core.retarget import hip_height
    pts = effector_points(chains)
    con = detect_contacts(motion_fk(src)[1][:, pts], src.fps, floor_height(src), hip_height(src))
    is_leg = np.array([ch.cls == "leg" for ch in chains for _ in ch.points])
    frac = con.mean(axis=0)
    assert np.all(frac[is_leg] > 0.3) and np.all(frac[~is_leg] == 0.0), frac
    # a walk alternates: each foot has several contacts, and both feet are rarely up at once
    starts = runs(con[:, is_leg])[0]
    assert len(starts) >= 8
    assert con[:, is_leg].any(axis=1).mean() > 0.9


def test_hysteresis_and_minimum_durations():
    """A synthetic foot: on the floor and still, lifted, with one-frame noise
    above the enter bound but under the leave bound (kept), and a one-frame dip
    while swinging (dropped)."""
    fps, hip, F = 100.0, 1.0, 400
    pos = np.zeros((F, 1, 3))
    x = np.zeros(F)
    swing = (np.arange(F) >= 200) & (np.arange(F) < 300)
    x[swing] = np.linspace(0.0, 1.0, swing.sum())   # 1 m in 1 s: 1 hip height/s
    x[300:] = 1.0
    pos[:, 0, 0] = x
    pos[swing, 0, 1] = 0.2
    pos[100, 0, 1] = 0.06                            # noise between the enter and leave heights
    pos[250, 0, 1] = 0.0                             # a dip to the floor while moving fast
    con = detect_contacts(pos, fps, 0.0, hip)[:, 0]
    assert con[:200].all() and con[300:].all() and not con[200:300].any()


def test_chain_world_is_fk():
    m = load_placed(data_file("bvh/cmu_12_01_walk.bvh"))[0]
    chains, _ = limb_chains(m.skeleton, m)
    pts = effector_points(chains)
    W, P, order, slot = chain_world(m.skeleton, m.local_rot, m.root_pos, m.local_pos, pts)
    wr, wp = motion_fk(m)
    assert np.max(np.abs(P[:, slot[pts]].transpose(2, 1, 0) - wp[:, pts])) < 1e-12 * m.skeleton.size()
    assert np.max(1.0 - np.abs(np.sum(W[:, slot[pts]].transpose(2, 1, 0) * wr[:, pts], axis=-1))) < 1e-12
    assert list(order[slot[pts]]) == list(pts)


def test_plant_weights_are_one_on_contacts_and_ease_between():
    c = np.zeros((40, 1), bool)
    c[5:10] = c[13:20] = c[32:35] = True
    w_p, w_n, pi, ni = plant_weights(c, 6)
    w = (w_p + w_n)[:, 0]
    assert np.all(w[c[:, 0]] == 1.0)
    assert np.all(w <= 1.0 + 1e-15) and np.all(w >= 0.0)
    assert w[26] == 0.0 and w[0] < w[1] < w[2]   # six frames or more from any contact: 0
    assert 0.0 < w[30] < 1.0 and 0.0 < w[22] < 1.0
    # a short gap (frames 10-12): the two plants share it, the foot goes from one to the next
    assert np.all(w_p[10:13, 0] > 0.0) and np.all(w_n[10:13, 0] > 0.0)
    assert w_p[10, 0] > w_p[11, 0] > w_p[12, 0] and w_n[10, 0] < w_n[11, 0] < w_n[12, 0]


def test_only_restricts_the_contacts_to_the_named_joints():
    src, out, b, r = pair(asset_path("dog.bvh"), asset_path("human.bvh"), asset_path("dog_to_human.map.json"))
    S = src.skeleton
    res = plant_contacts(out, src, b, hips=(r.h_source, r.h_target), floor=r.ground,
                         only=[S.index["HindLeftPaw"]])
    on = res.source_contacts.any(axis=0)
    assert [S.names[j] for j in res.source_points[on]] == ["HindLeftPaw"]
    assert res.target_contacts.any(axis=0).sum() == 1


def test_a_mapping_without_limbs_changes_nothing():
    src = load_placed(asset_path("dog.bvh"))[0]
    tgt = load_placed(asset_path("human.bvh"))[0]
    b = bind_mapping(Mapping([["Hips", "Hips"]]), src.skeleton, tgt.skeleton)
    r = build_retargeter(b, src)
    out = Motion(tgt.skeleton, src.fps, *r.pose(src.local_rot, src.root_pos, src.local_pos))
    res = plant_contacts(out, src, b)
    assert res.motion is out and not res.target_contacts.any()


def test_hooves_hanging_from_the_root_are_planted_on_all_four_legs():
    """The corpus horse's hooves are IK effectors hanging from the root (its
    front legs end at them, outside the leg's chain; its hind hooves ride on
    the cannon bones): the front legs are solved on their last two bones with
    the hoof at their end, the hind ones through the hoof as their tip; every
    planted hoof skates no more than the dog's paws and stays at its leg's end."""
    src, out, b, r = pair(asset_path("dog.bvh"), data_file("corpus/files/quaternius_horse.glb"))
    T = out.skeleton
    chains, _ = limb_chains(T)
    assert sum(ch.free for ch in chains) == 2 and sum(bool(ch.carried) for ch in chains) == 2
    res = plant_contacts(out, src, b, hips=(r.h_source, r.h_target), floor=r.ground)
    hooves = [ch.c if ch.free else ch.tip for ch in chains]
    cols = [list(res.target_points).index(j) for j in hooves]
    assert res.target_contacts[:, cols].any(axis=0).all()          # all four legs planted
    ps = motion_fk(src)[1][:, res.source_points]
    src_skate = foot_skate(ps, res.source_contacts, src.fps, res.source_hip)
    wp0, wp1 = motion_fk(out)[1], motion_fk(res.motion)[1]
    for j, k in zip(hooves, cols):
        c = res.target_contacts[:, [k]]
        before = foot_skate(wp0[:, [j]], c, out.fps, res.target_hip)
        after = foot_skate(wp1[:, [j]], c, out.fps, res.target_hip)
        assert after <= src_skate + 1e-9 and after < before, (T.names[j], src_skate, before, after)
    assert wp1[:, hooves, 1].min() >= res.target_floor - 1e-9 * res.target_hip
