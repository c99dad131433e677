"""The built-in shark (assets/shark.*): anatomy, a looping swim with a
travelling wave down the body, sculling fins, a mesh that swims with it, and
its maps onto and from the man.  (Generic checks -- mesh closed, skin
weights, GLB clip equal to the BVH, rebuilt bytes -- are in test_assets.py.)
"""
from __future__ import annotations

import json

import numpy as np
import pytest

from morphplayer.assetgen.shark import (MIDLINE, SHARK_DEPTH, SHARK_PERIOD, SHARK_SPEED, shark_skeleton,
                                        shark_swim)
from morphplayer.core.fk import end_site_positions, fk, motion_fk, world_matrices
from morphplayer.io.bvh import read_bvh
from morphplayer.resources import assets_dir
from tests.io.test_gltf_write import check_glb, qdiff

A = assets_dir()


@pytest.fixture(scope="module")
def swim():
    return read_bvh(A / "shark.bvh")


def _end(sk, name):
    return int(np.nonzero(sk.end_parents == sk.joint(name))[0][0])


def _fork(sk, ends):
    """The tail fork: midway between the caudal lobes' roots, ``(..., 3)``."""
    return 0.5 * (ends[..., _end(sk, "CaudalUpper"), :] + ends[..., _end(sk, "CaudalLower"), :])


# ------------------------------------------------------------------ anatomy
def test_skeleton_is_a_fish_facing_z(swim):
    sk = swim.skeleton
    assert sk.names == shark_skeleton().names and sk.num_joints == 17
    wr, wp = sk.rest_world()
    ends = sk.rest_end_positions()
    P = {n: wp[i] for i, n in enumerate(sk.names)}
    # a tail chain of four bones from the root, each further back
    chain = ["Hips", "Tail1", "Tail2", "Tail3", "Tail4"]
    for parent, child in zip(chain[:-1], chain[1:]):
        assert sk.parents[sk.joint(child)] == sk.joint(parent)
        assert P[child][2] < P[parent][2] - 0.1
    # the caudal fin's two lobes at the tail's end, the upper one longer
    up, lo = ends[_end(sk, "CaudalUpper")], ends[_end(sk, "CaudalLower")]
    assert up[1] > P["Tail4"][1] + 0.2 > P["Tail4"][1] > lo[1] + 0.1
    assert np.linalg.norm(up - P["CaudalUpper"]) > np.linalg.norm(lo - P["CaudalLower"])
    # snout forward, jaw below it, dorsal fin on top, pectorals a mirrored pair below the sides
    nose = ends[_end(sk, "Nose")]
    assert nose[2] > P["Head"][2] > P["Spine1"][2] > P["Hips"][2]
    assert P["Jaw"][1] < P["Head"][1] and sk.parents[sk.joint("Jaw")] == sk.joint("Head")
    assert ends[_end(sk, "Dorsal")][1] > P["Hips"][1] + 0.3
    for n in ("Pectoral", "PectoralTip"):
        left, right = P[f"Left{n}"], P[f"Right{n}"]
        assert left[0] > 0.05 and np.allclose(left * [-1, 1, 1], right)
    assert ends[_end(sk, "LeftPectoralTip")][1] < P["Spine1"][1] - 0.1
    length = nose[2] - _fork(sk, ends)[2]
    assert 1.8 < length < 2.6
    assert abs(P["Hips"][1] - SHARK_DEPTH) < 1e-9


# --------------------------------------------------------------------- swim
def test_swim_loops_and_moves_at_constant_speed(swim):
    m = swim
    N = int(round(SHARK_PERIOD * m.fps))
    F = m.num_frames
    assert (F - 1) % N == 0 and (F - 1) // N >= 4 and m.duration >= 3.9
    assert np.all(qdiff(m.local_rot[:-N], m.local_rot[N:]) < 1e-5)
    step = m.root_pos[N:] - m.root_pos[:-N]
    assert np.allclose(step, [0.0, 0.0, SHARK_SPEED * SHARK_PERIOD], atol=1e-5)
    assert np.allclose(np.diff(m.root_pos[:, 2]), SHARK_SPEED / m.fps, atol=1e-5)
    assert np.ptp(m.root_pos[:, 1]) < 1e-9                    # level swim
    lr_a, _, _ = m.sample(m.duration - 1e-4, mode="loop")
    lr_b, _, _ = m.sample(1e-4, mode="loop")
    assert np.all(qdiff(lr_a, lr_b) < 2e-3)


def _harmonic(x, N):
    """First Fourier harmonic over one cycle of ``x (F, ...)``: (amplitude, phase in cycles)."""
    k = np.arange(N)
    z = np.tensordot(np.exp(-2j * np.pi * k / N), x[:N], axes=(0, 0)) * 2.0 / N
    return np.abs(z), np.angle(z) / (2.0 * np.pi)


def test_a_wave_travels_down_the_body_and_grows_to_the_tail(swim):
    m = swim
    sk = m.skeleton
    N = int(round(SHARK_PERIOD * m.fps))
    wr, wp = motion_fk(m)
    ends = end_site_positions(sk, wr, wp)
    pts = np.concatenate([ends[:, _end(sk, "Nose")][:, None]] +
                         [wp[:, sk.joint(n)][:, None] for n in MIDLINE] + [_fork(sk, ends)[:, None]], axis=1)
    x = pts[..., 0]                                   # sideways, (F, P): the path runs along +Z at x = 0
    assert np.abs(x[:N].mean(axis=0)).max() < 0.01
    amp, phase = _harmonic(x, N)
    lag = np.unwrap(-phase * 2 * np.pi) / (2 * np.pi)  # cycles behind the snout, down the body
    hips = 1 + MIDLINE.index("Hips")
    # From the hips back, each point swings wider and later than the one before it.
    assert np.all(np.diff(amp[hips:]) > 0.005)
    assert np.all(np.diff(lag[hips:]) > 0.03)
    assert 0.15 < amp[-1] < 0.35 and amp[hips] < 0.08     # a tail beat, not a flail
    assert 0.4 < lag[-1] - lag[0] < 1.2                   # under about one wavelength on the body
    # The head leads: a small recoil swing, earlier than the tail's.
    assert 0.005 < amp[0] < 0.08 and lag[0] < lag[hips]
    # Bones keep their lengths (a rigid skeleton) while the body bends.
    seg = np.linalg.norm(np.diff(pts[:, 1:-1], axis=1), axis=-1)
    assert np.ptp(seg, axis=0).max() < 1e-6


def test_pectoral_fins_scull_in_turn_and_the_jaw_moves(swim):
    m = swim
    sk = m.skeleton
    N = int(round(SHARK_PERIOD * m.fps))
    wr, wp = motion_fk(m)
    ends = end_site_positions(sk, wr, wp)
    chest = wp[:, sk.joint("Spine1")]
    h = {s: ends[:, _end(sk, f"{s}PectoralTip"), 1] - chest[:, 1] for s in ("Left", "Right")}
    for s in h:
        assert np.ptp(h[s]) > 0.04, f"{s} fin does not scull"
        amp, _ = _harmonic(h[s] - h[s][:N].mean(), N)
        assert amp > 0.4 * np.ptp(h[s]) / 2                    # once a beat
    assert np.corrcoef(h["Left"][:N], h["Right"][:N])[0, 1] < -0.9   # alternating
    jaw = m.local_rot[:, sk.joint("Jaw")]
    assert np.ptp(np.degrees(2 * np.arccos(np.clip(np.abs(jaw[:, 0]), 0, 1)))) > 2.0


def test_swim_is_what_the_generator_makes(swim):
    m = shark_swim(shark_skeleton())
    assert m.num_frames == swim.num_frames
    assert np.all(qdiff(m.local_rot, swim.local_rot) < 1e-5)
    assert np.allclose(m.root_pos, swim.root_pos, atol=1e-5)


# --------------------------------------------------------------------- mesh
def test_mesh_swims_with_the_skeleton_and_keeps_its_shape(swim):
    from morphplayer.core.skinning import skin_points
    g, acc = check_glb(A / "shark.glb")
    prim = g.meshes[0].primitives[0]
    at = prim.attributes
    pos = acc(at.POSITION).astype(np.float64)
    joints = acc(at.JOINTS_0).astype(np.int64)
    weights = acc(at.WEIGHTS_0).astype(np.float64)
    ib = acc(g.skins[0].inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1)
    sk = swim.skeleton
    assert pos[:, 1].min() > 0.1                              # swims above the floor, not cut by it
    length = np.ptp(pos[:, 2])
    assert 2.0 < length < 2.8
    frames = np.arange(0, swim.num_frames, 5)
    wr, wp = fk(sk, swim.local_rot[frames], swim.root_pos[frames])
    pts = skin_points(pos, joints, weights, world_matrices(wr, wp) @ ib)    # (T, V, 3)
    # Rigid-ish: the body bends but is not stretched or crushed; it travels with the root.
    span = np.ptp(pts[..., 2], axis=1)
    assert np.all(span > 0.9 * length) and np.all(span < 1.02 * length)
    assert np.allclose(pts[..., 2].mean(axis=1) - swim.root_pos[frames, 2], pos[:, 2].mean() - sk.offsets[0, 2],
                       atol=0.06)
    assert np.all(pts[..., 1].min(axis=1) > 0.05)
    # Skin follows bones: every vertex stays within the body's reach of its heaviest joint.
    heavy = joints[np.arange(len(pos)), np.argmax(weights, axis=1)]
    d = np.linalg.norm(pts - wp[:, heavy], axis=-1)
    d0 = np.linalg.norm(pos - sk.rest_world()[1][heavy], axis=-1)
    assert np.abs(d - d0).max() < 0.05


# --------------------------------------------------------------------- maps
def _pairs(name):
    doc = json.loads((A / name).read_text())
    return doc, [tuple(p) for p in doc["pairs"]]


def test_shark_to_human_map_drives_both_legs_from_the_tail(swim):
    doc, pairs = _pairs("shark_to_human.map.json")
    assert doc["source"] == "shark.bvh" and doc["target"] == "human.bvh"
    human = read_bvh(A / "human.bvh").skeleton
    assert all(a in swim.skeleton.index and b in human.index for a, b in pairs)
    assert len(set(pairs)) == len(pairs) and len({b for _, b in pairs}) == len(pairs)   # each target once
    legs = {}
    for a, b in pairs:
        legs.setdefault(a, set()).add(b)
    for t, h in (("Tail1", "UpLeg"), ("Tail2", "Leg"), ("Tail3", "Foot"), ("Tail4", "ToeBase")):
        assert legs[t] == {f"Left{h}", f"Right{h}"}
    assert legs["LeftPectoral"] == {"LeftArm"} and legs["RightPectoral"] == {"RightArm"}
    assert legs["Hips"] == {"Hips"} and legs["Head"] == {"Head"}


def test_human_to_shark_map_is_its_mirror_and_binds_today(swim):
    from morphplayer.core.correspondence import bind_mapping
    from morphplayer.core.retarget import retarget
    from morphplayer.io.mapfile import read_mapfile
    _, there = _pairs("shark_to_human.map.json")
    doc, back = _pairs("human_to_shark.map.json")
    assert doc["source"] == "human.bvh" and doc["target"] == "shark.bvh"
    assert back == [(b, a) for a, b in there]
    walk = read_bvh(A / "human.bvh")
    bound = bind_mapping(read_mapfile(A / "human_to_shark.map.json"), walk.skeleton, swim.skeleton)
    out = retarget(walk, swim.skeleton, bound)
    assert out.num_frames == walk.num_frames and np.all(np.isfinite(out.local_rot))
    # The tail (driven by both legs) moves as the legs do: it swings with the walk.
    wr, wp = motion_fk(out)
    ends = end_site_positions(swim.skeleton, wr, wp)
    tip = _fork(swim.skeleton, ends) - wp[:, 0]
    assert np.ptp(tip, axis=0).max() > 0.05
