"""BVH reading/writing on the six real CMU files and on generated edge cases."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from morphplayer.core import motion_fk
from morphplayer.core.fk import end_site_positions
from morphplayer.errors import InputError
from morphplayer.io.bvh import BVHWarning, MAX_FRAMES, format_bvh, parse_bvh, read_bvh, write_bvh
from tests.conftest import BVH_FILES, data_file

CMU_FRAMES = {"01_01.bvh": 2752, "02_01.bvh": 344, "02_03.bvh": 174, "07_01.bvh": 317,
              "09_01.bvh": 149, "cmu_12_01_walk.bvh": 524}


@pytest.mark.parametrize("name", BVH_FILES)
def test_real_files_load(name):
    m = read_bvh(data_file(f"bvh/{name}"))
    s = m.skeleton
    assert s.num_joints == 31
    assert len(s.end_parents) == 7
    assert s.names[0] == "Hips" and "LeftUpLeg" in s.names and "RThumb" in s.names
    assert m.num_frames == CMU_FRAMES[name]
    assert m.fps == pytest.approx(120.0, rel=1e-4)
    assert s.channels[0] == ("Xposition", "Yposition", "Zposition", "Zrotation", "Yrotation", "Xrotation")
    assert all(c == ("Zrotation", "Yrotation", "Xrotation") for c in s.channels[1:])
    np.testing.assert_allclose(np.linalg.norm(m.local_rot, axis=-1), 1.0, atol=1e-12)


def _raw_frame(path, frame):
    """The numbers of one data row, read independently of the loader."""
    lines = path.read_text().splitlines()
    i = next(k for k, ln in enumerate(lines) if ln.strip() == "MOTION")
    return np.array(lines[i + 3 + frame].split(), float)


def test_fk_matches_independent_scipy_composition():
    """FK of a CMU frame equals a chain of 4x4 matrices built with scipy from
    the raw channel numbers (Rz @ Ry @ Rx per joint, positions replace the root
    OFFSET)."""
    path = data_file("bvh/02_01.bvh")
    m = read_bvh(path)
    s = m.skeleton
    for frame in (0, 1, 200, 343):
        row = _raw_frame(path, frame)
        world = []
        col = 0
        for j in range(s.num_joints):
            n = len(s.channels[j])
            vals = row[col:col + n]
            col += n
            local = np.eye(4)
            if j == 0:
                local[:3, 3] = vals[:3]
                ang = vals[3:]
            else:
                local[:3, 3] = s.offsets[j]
                ang = vals
            local[:3, :3] = Rotation.from_euler("ZYX", ang, degrees=True).as_matrix()
            world.append(local if j == 0 else world[s.parents[j]] @ local)
        expected = np.array([w[:3, 3] for w in world])
        wr, wp = motion_fk(m)
        np.testing.assert_allclose(wp[frame], expected, atol=1e-9)
        # End sites too.
        ends = np.array([(world[p] @ np.r_[o, 1.0])[:3] for p, o in zip(s.end_parents, s.end_offsets)])
        np.testing.assert_allclose(end_site_positions(s, wr[frame], wp[frame]), ends, atol=1e-9)


@pytest.mark.parametrize("name", ["02_01.bvh", "cmu_12_01_walk.bvh"])
def test_round_trip(tmp_path, name):
    m = read_bvh(data_file(f"bvh/{name}"))
    out = tmp_path / "rt.bvh"
    write_bvh(out, m)
    m2 = read_bvh(out)
    assert m2.skeleton.names == m.skeleton.names
    np.testing.assert_array_equal(m2.skeleton.parents, m.skeleton.parents)
    np.testing.assert_allclose(m2.skeleton.offsets, m.skeleton.offsets, atol=1e-6)
    np.testing.assert_allclose(m2.root_pos, m.root_pos, atol=1e-6)
    d = np.abs(np.sum(m2.local_rot * m.local_rot, axis=-1))  # |q1.q2| = 1 for equal rotations
    assert np.all(1.0 - d < 1e-10)
    np.testing.assert_allclose(motion_fk(m2)[1], motion_fk(m)[1], atol=1e-5)
    assert m2.fps == pytest.approx(m.fps, rel=1e-6)


def _bvh(body_channels="CHANNELS 3 Zrotation Xrotation Yrotation", rows=("1 2 3 10 20 30", "4 5 6 -10 5 90"),
         frames=None, root_ch="CHANNELS 3 Xposition Yposition Zposition", sep="\n"):
    rows = list(rows)
    text = sep.join([
        "HIERARCHY", "ROOT root", "{", "\tOFFSET 0 0 0", f"\t{root_ch}",
        "\tJOINT child", "\t{", "\t\tOFFSET 0 1 0", f"\t\t{body_channels}",
        "\t\tEnd Site", "\t\t{", "\t\t\tOFFSET 0 1 0", "\t\t}", "\t}", "}",
        "MOTION", f"Frames: {len(rows) if frames is None else frames}", "Frame Time: 0.04", *rows, ""])
    return text.encode()


def test_any_rotation_order_and_subset():
    m = parse_bvh(_bvh())
    q = m.local_rot[1, 1]
    expected = Rotation.from_euler("ZXY", [-10, 5, 90], degrees=True).as_quat()[[3, 0, 1, 2]]
    assert abs(abs(np.dot(q, expected)) - 1) < 1e-12
    np.testing.assert_allclose(m.root_pos[1], [4, 5, 6])
    # Two rotation channels only.
    m = parse_bvh(_bvh("CHANNELS 2 Xrotation Zrotation", rows=("0 0 0 30 40",)))
    exp = Rotation.from_euler("XZ", [30, 40], degrees=True).as_quat()[[3, 0, 1, 2]]
    assert abs(abs(np.dot(m.local_rot[0, 1], exp)) - 1) < 1e-12


def _interleaved_orders_bvh():
    """Five joints whose rotation orders interleave (XYZ, ZXY, XYZ, none, Y):
    the loader groups joints by order, so the XYZ group is not a contiguous
    run of joints and one joint has no rotation at all."""
    chans = ["CHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation",
             "CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 3 Xrotation Yrotation Zrotation",
             "CHANNELS 1 Yposition", "CHANNELS 1 Yrotation"]
    lines = ["HIERARCHY"]
    for j, c in enumerate(chans):
        lines += [("ROOT" if j == 0 else "JOINT") + f" j{j}", "{", "OFFSET 0 1 0", c]
    lines += ["End Site", "{", "OFFSET 0 1 0", "}"] + ["}"] * len(chans)
    rng = np.random.default_rng(7)
    rows = rng.uniform(-300, 300, size=(6, 14)).round(4)
    lines += ["MOTION", "Frames: 6", "Frame Time: 0.01"] + [" ".join(map(str, r)) for r in rows]
    return ("\n".join(lines) + "\n").encode(), rows


def test_interleaved_rotation_orders_and_a_joint_without_rotation():
    text, rows = _interleaved_orders_bvh()
    m = parse_bvh(text)
    cols = {0: (3, "XYZ"), 1: (6, "ZXY"), 2: (9, "XYZ"), 4: (13, "Y")}
    for j, (c, order) in cols.items():
        ref = Rotation.from_euler(order, rows[:, c:c + len(order)], degrees=True).as_quat()[:, [3, 0, 1, 2]]
        assert np.all(1 - np.abs(np.sum(m.local_rot[:, j] * ref, axis=-1)) < 1e-12), (j, order)
    np.testing.assert_array_equal(m.local_rot[:, 3], np.tile([1.0, 0, 0, 0], (6, 1)))
    np.testing.assert_allclose(m.local_pos[:, 3], np.c_[np.zeros(6), rows[:, 12], np.zeros(6)])


def test_rotations_are_deferred_until_first_read():
    """Parsing stops at the numbers; quaternions are built once, on first use,
    and are then the same array every time (no recomputation, no copy)."""
    from morphplayer.core.motion import DeferredRotations
    text, _ = _interleaved_orders_bvh()
    m = parse_bvh(text)
    assert isinstance(m.__dict__["local_rot"], DeferredRotations)
    assert m.num_frames == 6 and m.duration == pytest.approx(0.05)  # neither computes rotations
    assert isinstance(m.__dict__["local_rot"], DeferredRotations)
    assert repr(m) == "Motion('<bvh>', 6 frames at 100 fps, 5 joints)"
    first = m.local_rot
    assert isinstance(m.__dict__["local_rot"], np.ndarray) and m.local_rot is first
    assert first.shape == (6, 5, 4)
    # A Motion made from the resolved array is the same clip.
    from morphplayer.core import Motion
    eager = Motion(m.skeleton, m.fps, first.copy(), m.root_pos, m.local_pos)
    np.testing.assert_array_equal(motion_fk(eager)[1], motion_fk(m)[1])


def test_deferred_motion_pickles_and_copies():
    import copy
    import pickle
    text, _ = _interleaved_orders_bvh()
    for clone in (lambda m: pickle.loads(pickle.dumps(m)), copy.deepcopy, copy.copy):
        m = parse_bvh(text)
        c = clone(m)
        np.testing.assert_array_equal(c.local_rot, parse_bvh(text).local_rot)
        assert c.num_frames == 6 and c.skeleton.names == m.skeleton.names


def test_position_channels_replace_offset_on_non_root():
    m = parse_bvh(_bvh("CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation",
                       rows=("0 0 0 0.5 2 0 0 0 0",)))
    np.testing.assert_allclose(m.local_pos[0, 1], [0.5, 2, 0])
    _, wp = motion_fk(m)
    np.testing.assert_allclose(wp[0, 1], [0.5, 2, 0])
    # Partial position channels: unlisted components are 0 (Blender's rule).
    m = parse_bvh(_bvh("CHANNELS 2 Yposition Zrotation", rows=("0 0 0 3 0",)))
    np.testing.assert_allclose(m.local_pos[0, 1], [0, 3, 0])
    # Round trip keeps the animated translation.
    m2 = parse_bvh(format_bvh(m).encode())
    np.testing.assert_allclose(motion_fk(m2)[1], motion_fk(m)[1], atol=1e-6)


def test_root_offset_replaced_by_position_channels():
    text = _bvh().replace(b"OFFSET 0 0 0", b"OFFSET -10 7.7 -472")
    m = parse_bvh(text)
    np.testing.assert_allclose(motion_fk(m)[1][0, 0], [1, 2, 3])


@pytest.mark.parametrize("sep", ["\r\n", "\r", "\n"])
def test_line_ends(sep):
    m = parse_bvh(_bvh(sep=sep))
    assert m.num_frames == 2
    np.testing.assert_allclose(m.root_pos[0], [1, 2, 3])


def test_mixed_line_ends_tabs_scientific():
    text = _bvh(rows=("1e0\t2.0E+00 3 1.0e1 20 30", "4 5 6 -1E1 5 9e1")).replace(b"\n", b"\r\n", 3)
    m = parse_bvh(text)
    np.testing.assert_allclose(m.root_pos, [[1, 2, 3], [4, 5, 6]])


def test_crlf_real_file_matches_lf(tmp_path):
    src = data_file("bvh/cmu_12_01_walk.bvh")
    raw = src.read_bytes()
    assert b"\r\n" in raw
    m1 = parse_bvh(raw)
    m2 = parse_bvh(raw.replace(b"\r\n", b"\n"))
    np.testing.assert_array_equal(m1.local_rot, m2.local_rot)


def _err(raw, match):
    with pytest.raises(InputError, match=match) as ei:
        parse_bvh(raw, "bad.bvh")
    assert str(ei.value).startswith("bad.bvh:")
    assert "\n" not in str(ei.value)
    return ei.value


def test_errors_name_file_and_line():
    e = _err(_bvh(rows=("1 2 3 10 20", "4 5 6 -10 5 90")), "5 values, expected 6")
    assert e.line == 19
    e = _err(_bvh(rows=("1 2 3 10 20 30 40", "4 5 6 -10 5 90")), "extra")
    assert e.line == 19
    e = _err(_bvh(rows=("1 2 3 10 20 30", "4 5 six -10 5 90")), "'six' is not a number")
    assert e.line == 20
    e = _err(_bvh(rows=("1 2 3 10 nan 30",)), "NaN")
    assert e.line == 19
    _err(_bvh(rows=("1 2 3 10 inf 30",)), "inf")
    _err(_bvh().replace(b"ROOT root", b"ROOT"), "ROOT has no name")
    _err(_bvh().replace(b"JOINT child", b"JOINT {"), "no name")
    _err(_bvh().split(b"MOTION")[0], "ends before its MOTION")
    _err(b"", "empty")
    _err(b"\x89PNG\r\n\x1a\n", "not a BVH file")
    _err(_bvh().replace(b"Frame Time: 0.04", b"Frame Time: -1"), "positive")
    _err(_bvh().replace(b"Frames: 2", b"Frames: two"), "not an integer")
    _err(_bvh().replace(b"Zrotation Xrotation", b"Zrotation Wrotation"), "unknown channel 'Wrotation'")
    _err(_bvh().replace(b"OFFSET 0 1 0", b"OFFSET 0 a 0", 1), "not a number")
    _err(_bvh().replace(b"\t}\n}\n", b"\t}\n"), "missing '}'|unexpected|ends inside")


def test_huge_frame_count_refused_before_reading():
    e = _err(_bvh(frames=10 ** 7), f"10000000 is more than the {MAX_FRAMES}")
    assert e.line == 17


def test_frame_count_mismatch_is_a_warning():
    with pytest.warns(BVHWarning, match="says 5 frames, the file holds 2"):
        m = parse_bvh(_bvh(frames=5), "x.bvh")
    assert m.num_frames == 2


def test_truncated_real_file(tmp_path):
    raw = data_file("bvh/02_01.bvh").read_bytes()
    cut = raw[: len(raw) // 2]
    cut = cut[: cut.rfind(b" ")]  # mid-row
    with pytest.raises(InputError, match="values, expected 96") as ei:
        parse_bvh(cut, "cut.bvh")
    assert ei.value.line == cut.count(b"\n") + 1
    with pytest.raises(InputError, match="ends before its MOTION section"):
        parse_bvh(raw[:1500], "cut.bvh")


def test_deep_hierarchy_refused():
    depth = 300
    head = "HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n"
    body = "".join(f"JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 1 Zrotation\n" for i in range(1, depth))
    text = head + body + "}\n" * depth + "MOTION\nFrames: 1\nFrame Time: 0.1\n" + "0 " * (depth + 2) + "\n"
    with pytest.raises(InputError, match="deeper than 256"):
        parse_bvh(text.encode(), "deep.bvh")


def test_duplicate_joint_names():
    _err(_bvh().replace(b"JOINT child", b"JOINT root"), "used twice")


def test_write_is_atomic(tmp_path, monkeypatch):
    m = read_bvh(data_file("bvh/02_03.bvh"))
    out = tmp_path / "x.bvh"
    import morphplayer.io.bvh_write as bvh_mod   # the writer's module

    def boom(*a, **k):
        raise RuntimeError("disk full")
    monkeypatch.setattr(bvh_mod, "format_bvh", boom)
    with pytest.raises(RuntimeError):
        write_bvh(out, m)
    assert not out.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("rel", ["gltf/Fox.glb#Walk", "corpus/files/quaternius_knight.glb#HumanArmature|Walking"])
def test_a_gltf_skeleton_written_as_bvh_keeps_its_bind_pose_as_the_rest(tmp_path, rel):
    """glTF joints have rest rotations, BVH has none: the writer bakes them into
    the OFFSETs and channels, so the BVH's zero-channel pose is the bind pose
    (it was the joint frames' zero pose: the knight read back as a 6.5-unit
    tangle that units detection took for 0.65 m) and every frame is where it
    was (6 decimals)."""
    import warnings
    from morphplayer.core.fk import fk
    from morphplayer.io.load import load_motion
    path, _, clip = rel.partition("#")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = load_motion(f"{data_file(path)}#{clip}")
    assert np.abs(m.skeleton.rest_rot[:, 1:]).max() > 0.1      # really has rest rotations
    out = tmp_path / "x.bvh"
    write_bvh(out, m)
    back = read_bvh(out)
    assert np.array_equal(back.skeleton.rest_rot[:, 0], np.ones(m.skeleton.num_joints))
    size = m.skeleton.size()
    assert np.abs(back.skeleton.rest_world()[1] - m.skeleton.rest_world()[1]).max() < 2e-6 * size
    if m.skeleton.end_parents.size:  # the knight's; the Fox has none
        assert np.abs(back.skeleton.rest_end_positions() - m.skeleton.rest_end_positions()).max() < 2e-6 * size
    assert back.skeleton.height() == pytest.approx(m.skeleton.height(), rel=1e-5)
    wa = fk(m.skeleton, m.local_rot, m.root_pos, m.local_pos)[1]
    wb = fk(back.skeleton, back.local_rot, back.root_pos, back.local_pos)[1]
    assert np.abs(wa - wb).max() < 2e-5 * size
