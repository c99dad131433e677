"""Alignment poses (core/pose_choice.py): auto on real rest poses, the
retarget invariant with a chosen pose, outputs on the file's real rest."""
import warnings

import numpy as np
import pytest

from morphplayer.core.correspondence import Mapping, bind_mapping, identity_mapping
from morphplayer.core.pose_choice import (choose_align_pose, degenerate_rest, parse_align_pose,
                                          representative_frame, with_align_pose)
from morphplayer.core.retarget import retarget
from morphplayer.core.suggest import suggest_mapping
from morphplayer.io.load import load_motion
from morphplayer.resources import assets_dir
from tests.conftest import data_file
from tests.core.test_retarget import worst_invariant_deg


def load(rel):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_motion(data_file(rel))


@pytest.mark.parametrize("rel", ["corpus/files/pybvh_xsens_style_test2.bvh",   # arms hanging, legs straight
                                 "corpus/files/quaternius_clownfish.glb"])      # a fish's straight rest
def test_auto_picks_a_frame_for_degenerate_rests(rel):
    m = load(rel)
    why = degenerate_rest(m)
    assert why is not None and "one axis" in why
    m2, f, note = choose_align_pose(m, "auto")
    assert f is not None and 0 <= f < m.num_frames and f"frame {f}" in note
    # the re-posed skeleton's rest is that frame; the clip itself is unchanged
    assert np.array_equal(m2.skeleton.rest_rot, m.local_rot[f])
    assert m2.local_rot is m.local_rot and np.array_equal(m2.skeleton.offsets, m.skeleton.offsets)
    assert degenerate_rest(m2) is None or f == representative_frame(m2)


@pytest.mark.parametrize("rel", ["bvh/02_01.bvh", "corpus/files/bvhtoolbox_walk01.bvh", "gltf/Fox.glb",
                                 "corpus/files/quaternius_horse.glb", "corpus/files/makehuman_mhx_walk1.bvh"])
def test_auto_keeps_usable_rest_poses(rel):
    m = load(rel)
    m2, f, note = choose_align_pose(m, "auto")
    assert f is None and m2 is m, note


def test_collapsed_chains_are_found():
    """A rest pose with every chain from the hips pointing one way (the
    built-in dog re-posed so its legs, spine and tail all point forward)."""
    from morphplayer.core.skeleton import Skeleton
    dog = load_motion(assets_dir() / "dog.bvh")
    s = dog.skeleton
    off = s.offsets.copy()
    fwd = np.array([0.0, 0.0, 1.0])
    off[1:] = np.linalg.norm(off[1:], axis=1)[:, None] * fwd
    flat = Skeleton(s.names, s.parents, off, s.rest_rot, s.end_parents, s.end_offsets)
    from morphplayer.core.motion import rest_motion
    assert degenerate_rest(rest_motion(flat)) is not None


def test_representative_frame_is_neutral_and_open():
    m = load("bvh/02_01.bvh")
    f = representative_frame(m)
    assert 0 <= f < m.num_frames
    # deterministic, and the same for the clip re-posed (rest plays no part)
    assert representative_frame(with_align_pose(m, 5)) == f


def test_invariant_holds_with_chosen_poses():
    """Bone directions follow the source whatever poses the two align on."""
    src, tgt = load("bvh/02_01.bvh"), load("bvh/07_01.bvh")
    for sa, ta in (("rest", 40), (12, "rest"), (30, 200)):
        s2 = choose_align_pose(src, sa)[0]
        t2 = choose_align_pose(tgt, ta)[0]
        b = bind_mapping(identity_mapping(s2.skeleton, t2.skeleton), s2.skeleton, t2.skeleton)
        out = retarget(s2, t2.skeleton, b)
        worst, n = worst_invariant_deg(src, out, b)
        assert n >= 20 and worst < 1.0, (sa, ta, worst)


def test_invariant_holds_onto_a_degenerate_rest_rig_aligned_on_auto():
    src, tgt = load("bvh/02_01.bvh"), load("corpus/files/pybvh_xsens_style_test2.bvh")
    pairs = suggest_mapping(src.skeleton, tgt.skeleton)
    mp = Mapping(tuple((p.source, p.target) for p in pairs))
    t2, f, _ = choose_align_pose(tgt, "auto")
    assert f is not None
    b = bind_mapping(mp, src.skeleton, t2.skeleton)
    worst, n = worst_invariant_deg(src, retarget(src, t2.skeleton, b), b)
    assert n >= 10 and worst < 1.0, worst


def test_parse_align_pose():
    assert parse_align_pose("rest") == "rest" and parse_align_pose(" auto ") == "auto"
    assert parse_align_pose("12") == 12 and parse_align_pose(3) == 3 and parse_align_pose(4.0) == 4
    for bad in ("-1", "sideways", True, 2.5, -3):
        with pytest.raises(ValueError):
            parse_align_pose(bad)
    with pytest.raises(ValueError):
        with_align_pose(load("bvh/02_01.bvh"), 10 ** 6)


def test_auto_pose_improves_unmapped_joints_on_a_degenerate_rest():
    """The xsens-style clip (arms hanging, legs straight at rest) onto its own
    skeleton through a map without wrists, ankles, toes and head (as from a
    source that lacks them): unmapped joints keep their alignment pose's
    local rotations, so aligning on auto's frame instead of the rest brings
    them (and their end sites) nearer where the clip has them.  Measured:
    mean error 0.68% -> 0.15% of the height, worst 10.5% -> 6.7%."""
    from morphplayer.core.fk import end_site_positions, motion_fk
    m = load("corpus/files/pybvh_xsens_style_test2.bvh")
    S = m.skeleton
    dropped = ("Wrist", "Ankle", "Toe", "Head")
    mp = Mapping(tuple((n, n) for n in S.names if not any(k in n for k in dropped)))

    def points(motion):
        wr, wp = motion_fk(motion)
        p = np.concatenate([wp, end_site_positions(S, wr, wp)], 1)
        return p - p[:, :1]
    truth = points(m)
    err = {}
    for setting in ("rest", "auto"):
        mm, f, _ = choose_align_pose(m, setting)
        b = bind_mapping(mp, mm.skeleton, mm.skeleton)
        d = np.linalg.norm(points(retarget(mm, mm.skeleton, b)) - truth, axis=-1) / S.height()
        err[setting] = (d.mean(), d.max())
    assert err["auto"][0] < 0.5 * err["rest"][0] and err["auto"][1] < 0.8 * err["rest"][1], err
