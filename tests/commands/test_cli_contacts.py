"""``morphplayer retarget`` with foot contacts: on by default, ``--no-contacts``
the transfer as it was, ``--contact-joints`` checked against the skeleton."""
import numpy as np
import pytest

import morphplayer.core.foot_plant as foot_plant
from morphplayer.cli import main
from morphplayer.core.contacts import effector_points, foot_skate, limb_chains
from morphplayer.core.fk import motion_fk
from morphplayer.io.bvh import read_bvh
from morphplayer.resources import asset_path

DOG, MAN, MAP = asset_path("dog.bvh"), asset_path("human.bvh"), asset_path("dog_to_human.map.json")


def cli(capsys, *argv):
    rc = main([str(a) for a in argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


def retarget(capsys, out, *extra):
    return cli(capsys, "retarget", DOG, "--onto", MAN, "--map", MAP, "-o", out, *extra)


def test_no_contacts_is_the_transfer_byte_for_byte(tmp_path, capsys, monkeypatch):
    """``--no-contacts`` writes what retarget wrote before contacts existed:
    the same bytes as a run whose contacts step hands back its input."""
    off = tmp_path / "off.bvh"
    assert retarget(capsys, off, "--no-contacts")[0] == 0

    def identity(out, source, bound, **kw):
        return foot_plant.PlantResult(out, np.zeros(0, int), np.zeros((out.num_frames, 0), bool),
                                      np.zeros(0, int), np.zeros((out.num_frames, 0), bool),
                                      np.zeros((out.num_frames, 0)), np.zeros(out.num_frames), 1.0, 1.0, 0.0, 0.0)
    monkeypatch.setattr(foot_plant, "plant_contacts", identity)
    same = tmp_path / "same.bvh"
    assert retarget(capsys, same)[0] == 0
    assert off.read_bytes() == same.read_bytes()

    def refuse(*a, **k):
        raise AssertionError("the contacts step ran under --no-contacts")
    monkeypatch.setattr(foot_plant, "plant_contacts", refuse)
    again = tmp_path / "again.bvh"
    assert retarget(capsys, again, "--no-contacts")[0] == 0
    assert again.read_bytes() == off.read_bytes()


def test_contacts_are_on_by_default_and_plant_the_feet(tmp_path, capsys):
    on, off = tmp_path / "on.bvh", tmp_path / "off.bvh"
    rc, _, err = retarget(capsys, on)
    assert rc == 0 and "planted" in err, err
    assert retarget(capsys, off, "--no-contacts")[0] == 0
    m_on, m_off = read_bvh(on), read_bvh(off)
    assert m_on.skeleton.names == m_off.skeleton.names and m_on.num_frames == m_off.num_frames
    assert not np.array_equal(m_on.local_rot, m_off.local_rot)
    # the man's feet (toes) move less on the floor with contacts than without
    chains, _ = limb_chains(m_on.skeleton)
    pts = effector_points([c for c in chains if c.cls == "leg"])
    p_on, p_off = motion_fk(m_on)[1][:, pts], motion_fk(m_off)[1][:, pts]
    floor = np.median(p_off[..., 1].min(axis=1))
    down = p_off[..., 1] < floor + 0.05 * m_on.skeleton.height()
    assert foot_skate(p_on, down, m_on.fps, 1.0) < 0.5 * foot_skate(p_off, down, m_on.fps, 1.0)


@pytest.mark.parametrize("joints, what", [("HindLeftPaw,NoSuchJoint", "no joint named 'NoSuchJoint'"),
                                          ("Hips", "'Hips' is not a foot, toe, paw or hand"),
                                          (",", "no joint named")])
def test_a_bad_contact_joint_is_one_line_and_exit_2(tmp_path, capsys, joints, what):
    out = tmp_path / "o.bvh"
    rc, _, err = retarget(capsys, out, "--contact-joints", joints)
    assert rc == 2 and what in err and err.count("\n") == 1, err
    assert err.startswith(f"morphplayer: {DOG}")
    assert not out.exists()


def test_contact_joints_choose_the_contacts(tmp_path, capsys):
    one, all_ = tmp_path / "one.bvh", tmp_path / "all.bvh"
    rc, _, err = retarget(capsys, one, "--contact-joints", "HindLeftPaw")
    assert rc == 0 and "1 effector planted" in err, err
    assert retarget(capsys, all_)[0] == 0
    assert not np.array_equal(read_bvh(one).local_rot, read_bvh(all_).local_rot)
