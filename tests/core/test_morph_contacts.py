"""Foot contacts of a morph (``transition``): the built-in dog -> man morph's
feet stop sliding through the window, stay above the floor, bones keep the
lengths the morph gives them."""
import numpy as np
import pytest

from morphplayer.core.contacts import effector_points, foot_skate
from morphplayer.core.fk import motion_fk
from morphplayer.core.morph_contacts import plant_morph
from morphplayer.io.load import load_placed
from morphplayer.io.mapfile import read_mapfile
from morphplayer.player.export import bake
from morphplayer.player.session import Character, Session, TransitionSettings
from morphplayer.resources import asset_path


@pytest.fixture(scope="module")
def morph():
    ma, _, pa = load_placed(asset_path("dog.bvh"))
    mb, _, pb = load_placed(asset_path("human.bvh"))
    s = Session(Character(ma, None, False, "a", pa), Character(mb, None, False, "b", pb),
                read_mapfile(asset_path("dog_to_human.map.json")), TransitionSettings(), fit_map=True)
    bk = bake(s)
    nan = lambda xs: np.array([np.nan if x is None else x for x in xs])  # noqa: E731
    res = plant_morph(bk.motion, s.meta, s.a.motion, s.b.motion, nan(bk.report["a_time"]),
                      nan(bk.report["b_time"]), np.array(bk.report["weights"]),
                      window=(bk.report["window"]["start"], bk.report["window"]["end"]))
    return bk, res


def test_the_window_no_longer_slides(morph):
    bk, res = morph
    assert res.target_contacts.any()
    p0 = motion_fk(bk.motion)[1][:, res.target_points]
    p1 = motion_fk(res.motion)[1][:, res.target_points]
    w = bk.report["window"]
    win = slice(w["start"], w["end"] + 1)
    n = w["end"] - w["start"]
    middle = slice(w["start"] + n // 4 + 1, w["end"] - n // 4)   # the plants at full strength
    skate = lambda p, sl: foot_skate(p[sl], res.target_contacts[sl], bk.motion.fps, res.target_hip)  # noqa: E731
    # the built-in clips plant their own feet exactly (skate 0); where the morph's plants are full, the
    # ankles hold still and the toes nearly (the foot's length morphs under a planted ankle and toe)
    assert skate(p0, middle) > 0.05 and skate(p1, middle) < 0.02 * skate(p0, middle), \
        (skate(p0, middle), skate(p1, middle))
    # over the whole window (the plants fading in and out at its ends, where the blend is A or B)
    assert skate(p1, win) < 0.25 * skate(p0, win), (skate(p0, win), skate(p1, win))


def test_floor_and_bone_lengths(morph):
    bk, res = morph
    wp0, wp1 = motion_fk(bk.motion)[1], motion_fk(res.motion)[1]
    assert (wp1[:, res.target_points, 1] - res.target_floor).min() >= -1e-9 * res.target_hip
    M = bk.motion.skeleton
    from morphplayer.core.retarget import body_root
    bones = np.array([j for j in range(1, M.num_joints) if j != body_root(M)])
    L0 = np.linalg.norm(wp0[:, bones] - wp0[:, M.parents[bones]], axis=-1)
    L1 = np.linalg.norm(wp1[:, bones] - wp1[:, M.parents[bones]], axis=-1)
    assert np.max(np.abs(L1 - L0)) <= 1e-9 * M.size()
    assert len(effector_points([])) == 0


def test_frames_outside_the_window_are_the_blend_itself(morph):
    bk, res = morph
    w = bk.report["window"]
    idx = np.r_[0:w["start"] + 1, w["end"]:bk.motion.num_frames]
    assert np.array_equal(res.motion.local_rot[idx], bk.motion.local_rot[idx])
    assert np.array_equal(res.motion.root_pos[idx], bk.motion.root_pos[idx])


def test_the_command_plants_by_default(tmp_path, capsys):
    from morphplayer.cli import main
    from morphplayer.io.bvh import read_bvh
    on, off = tmp_path / "on.bvh", tmp_path / "off.bvh"
    args = ["transition", str(asset_path("dog.bvh")), str(asset_path("human.bvh")), "--map",
            str(asset_path("dog_to_human.map.json"))]
    assert main(args + ["-o", str(on)]) == 0
    assert main(args + ["-o", str(off), "--no-contacts"]) == 0
    m_on, m_off = read_bvh(on), read_bvh(off)
    assert m_on.num_frames == m_off.num_frames and not np.allclose(m_on.local_rot, m_off.local_rot)
    assert (tmp_path / "on.report.json").read_text() == (tmp_path / "off.report.json").read_text()
