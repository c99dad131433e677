"""IK effectors and poles found from rest geometry (core/ik_rig.py), on the corpus's
real rigs: Quaternius game rigs keep feet (or hoof controls) out of the leg chain."""
import warnings

import numpy as np
import pytest

from morphplayer.core.ik_rig import find_ik_rig
from morphplayer.io.load import load_motion
from tests.conftest import data_file


def skel(rel):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # animated-scale notes of some files
        return load_motion(data_file(rel)).skeleton


def named(S, rig):
    return {S.names[e]: S.names[c] for e, c in rig.effectors.items()}, {S.names[p] for p in rig.poles}


@pytest.mark.parametrize("name, effectors, poles", [
    ("quaternius_knight", {"Foot.L": "LowerLeg.L", "Foot.R": "LowerLeg.R"}, {"PoleTarget.L", "PoleTarget.R"}),
    ("quaternius_horse", {"IKBackLeg.L": "BackLowerLeg.L", "IKBackLeg.R": "BackLowerLeg.R",
                          "IKFrontLeg.L": "FrontLowerLeg.L", "IKFrontLeg.R": "FrontLowerLeg.R"},
     {"PoleTarget.L", "PoleTarget.R", "PoleTargetBack.L", "PoleTargetBack.R"}),
    ("quaternius_stag", {"IKBackLeg.L": "BackLowerLeg.L", "IKBackLeg.R": "BackLowerLeg.R",
                         "IKFrontLeg.L": "FrontLowerLeg.L", "IKFrontLeg.R": "FrontLowerLeg.R"},
     {"PoleTarget.L", "PoleTarget.R", "PoleTargetBack.L", "PoleTargetBack.R"}),
    ("quaternius_apatosaurus", {"BackFoot.L": "BackLowLeg.L", "BackFoot.R": "BackLowLeg.R",
                                "FrontFoot.L": "FrontLowLeg.L", "FrontFoot.R": "FrontLowLeg.R"}, set()),
    ("quaternius_frog", {"BackFoot.L": "BackLowLeg.L", "BackFoot.R": "BackLowLeg.R",
                         "FrontFoot.L": "FrontLowLeg.L", "FrontFoot.R": "FrontLowLeg.R"}, {"PoleTarget.L", "PoleTarget.R"}),
])
def test_ik_effectors_and_poles_of_game_rigs(name, effectors, poles):
    S = skel(f"corpus/files/{name}.glb")
    rig = find_ik_rig(S)
    got_e, got_p = named(S, rig)
    assert got_e == effectors and got_p == poles
    # the end each effector belongs at is its chain's end site, at rest within the tolerance
    for e, c in rig.effectors.items():
        assert rig.gap[e] <= 0.01 * S.size()
        assert any(np.allclose(rig.end[e], o) for o in S.end_offsets[S.end_parents == c])


def test_ik_effectors_of_an_eight_legged_rig():
    S = skel("corpus/files/quaternius_spider.glb")
    got_e, got_p = named(S, find_ik_rig(S))
    assert len(got_e) == 8 and all(n.endswith(("Foot.L", "Foot.R", "Foot2.R")) for n in got_e)
    assert all(c.endswith(("Leg3.L", "Leg3.R")) for c in got_e.values())
    assert got_p == {"PoleTarget.L", "PoleTarget.R"}


@pytest.mark.parametrize("rel", ["bvh/02_01.bvh", "gltf/Fox.glb", "gltf/CesiumMan.glb",
                                 "corpus/files/cmu_dazfriendly_03_03.bvh", "corpus/files/secondlife_bento_tower.bvh",
                                 "corpus/files/makehuman_default_tpose.bvh", "corpus/files/quaternius_snake.glb",
                                 "corpus/files/kaykit_rig_medium.glb", "corpus/files/godot_platformer_robot.glb"])
def test_no_effectors_where_every_foot_is_in_its_chain(rel):
    """Mocap and rigs whose feet hang from their legs; face joints that touch a
    tip (MakeHuman, Bento) and a snake's mouth rig on the root are not effectors."""
    rig = find_ik_rig(skel(rel))
    assert not rig and rig.poles == ()


def test_every_effector_and_pole_agrees_with_the_corpus_labels():
    """Over every corpus file that loads: an effector is labelled as a foot, toe,
    hand or control (extra), the joint it belongs at the end of as a lower limb,
    a pole as extra; and the Quaternius legged rigs all have effectors."""
    import json
    from morphplayer.errors import InputError
    labels_dir = data_file("corpus/labels")
    found = set()
    for lf in sorted(labels_dir.glob("*.json")):
        meta = json.loads(lf.read_text())
        try:
            S = skel(f"corpus/{meta['file']}")
        except InputError:
            continue  # files the loader refuses (another item of issue 10)
        lab = meta["labels"]
        rig = find_ik_rig(S)
        for e, c in rig.effectors.items():
            assert lab[S.names[e]].split("_")[-1] in ("foot", "toe", "hand", "extra"), (lf.stem, S.names[e])
            assert lab[S.names[c]].split("_")[-1] in ("shin", "forearm", "foot"), (lf.stem, S.names[c])
        for p in rig.poles:
            assert lab[S.names[p]] == "extra", (lf.stem, S.names[p])
        if rig:
            found.add(lf.stem)
    assert found >= {"quaternius_knight", "quaternius_horse", "quaternius_stag", "quaternius_apatosaurus",
                     "quaternius_frog", "quaternius_spider"}, found


@pytest.mark.parametrize("name", ["quaternius_astronaut", "quaternius_mech_stan"])
def test_ik_effectors_of_rigs_without_end_sites(name):
    """Quaternius' astronaut and mech write no end sites: a foot hanging from the
    root is the effector of the shin whose bone axis (the file's +Y, read from
    its single-child bones) runs through it; the end is that point, on the axis;
    the knee poles are found as on the knight."""
    from morphplayer.core.ik_rig import bone_axis
    S = skel(f"corpus/files/{name}.glb")
    assert S.end_parents.size == 0 or not np.isin(S.end_parents, [S.joint("LowerLeg.L")]).any()
    assert np.array_equal(bone_axis(S, 0.01 * S.size()), [0.0, 1.0, 0.0])
    rig = find_ik_rig(S)
    got_e, got_p = named(S, rig)
    assert got_e == {"Foot.L": "LowerLeg.L", "Foot.R": "LowerLeg.R"}
    assert got_p == {"PoleTarget.L", "PoleTarget.R"}
    from morphplayer.core.quat import qrot
    wr, wp = S.rest_world()
    for e, c in rig.effectors.items():
        assert rig.end[e][0] == 0.0 and rig.end[e][2] == 0.0 and rig.end[e][1] > 0.0
        end = wp[c] + qrot(wr[c], rig.end[e])
        assert np.linalg.norm(end - wp[e]) == pytest.approx(rig.gap[e], abs=1e-9 * S.size())
        assert rig.gap[e] <= 0.01 * S.size()


@pytest.mark.parametrize("rel", ["corpus/files/godot_platformer_robot.glb", "gltf/Fox.glb",
                                 "corpus/files/threevrm_test_vrma.vrma", "bvh/02_01.bvh"])
def test_bone_axis_only_where_the_file_keeps_one(rel):
    """Mocap BVH (identity joint frames) and the robot (mixed frames) keep no bone
    axis; the Fox and the VRM clip keep one, and find no effectors on it."""
    from morphplayer.core.ik_rig import bone_axis
    S = skel(rel)
    ax = bone_axis(S, 0.01 * S.size())
    if rel.endswith(("robot.glb", ".bvh")):
        assert ax is None
    else:
        assert ax is not None and np.abs(ax).sum() == 1.0
    assert not find_ik_rig(S)
