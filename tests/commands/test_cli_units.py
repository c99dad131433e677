"""Units, up axis and alignment poses on the command line, in scene and map
files: written files keep the target's own convention, the morph blends true
sizes (metres), bad values get one line and exit 2."""
import json
from pathlib import Path

import numpy as np
import pytest

from morphplayer.cli import main
from morphplayer.core.correspondence import Mapping
from morphplayer.core.fk import motion_fk
from morphplayer.core.suggest import suggest_mapping
from morphplayer.core.units import Placement, into_file_frame, resolve
from morphplayer.io.bvh import read_bvh, write_bvh
from morphplayer.io.load import load_motion, load_placed
from morphplayer.io.mapfile import parse_mapfile, read_mapfile, write_mapfile
from morphplayer.resources import assets_dir
from tests.conftest import data_file

ASSETS = assets_dir()


def cli(capsys, *argv):
    rc = main([str(a) for a in argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


def suggested_map(tmp_path, a, b, name="m.json"):
    sa, sb = load_placed(a)[0].skeleton, load_placed(b)[0].skeleton
    pairs = suggest_mapping(sa, sb)
    p = tmp_path / name
    write_mapfile(p, Mapping(tuple((x.source, x.target) for x in pairs)))
    return p


def _height(motion, axis):
    _, wp = motion_fk(motion)
    ext = wp.max(axis=1) - wp.min(axis=1)
    return float(np.median(ext[:, axis]))


# ------------------------------------------------------------------ retarget
def test_retarget_writes_the_target_in_its_own_units_and_axes(tmp_path, capsys):
    """CMU (CMU units, Y up) onto MakeHuman (decimetres, Z up): the written file
    is MakeHuman's skeleton exactly, Z up, a man ~16.4 dm tall."""
    src_p = data_file("bvh/02_01.bvh")
    tgt_p = data_file("corpus/files/makehuman_mhx_walk1.bvh")
    mp = suggested_map(tmp_path, src_p, tgt_p)
    out = tmp_path / "out.bvh"
    rc, _, err = cli(capsys, "retarget", src_p, "--onto", tgt_p, "--map", mp, "-o", out)
    assert rc == 0, err
    assert "makehuman_mhx_walk1.bvh in dm, Z up" in err and "02_01.bvh in cmu, Y up" in err
    got, tgt = read_bvh(out), read_bvh(tgt_p)
    assert got.skeleton.names == tgt.skeleton.names
    assert np.array_equal(np.round(got.skeleton.offsets, 6), np.round(tgt.skeleton.offsets, 6))
    # the body stands along the file's Z, its height in the file's decimetres
    h_z, h_y = _height(got, 2), _height(got, 1)
    assert h_z > 2 * h_y and 12.0 < h_z < 20.0, (h_z, h_y)
    assert resolve(got).up == "Z"


def test_retarget_round_trip_keeps_the_units(tmp_path, capsys):
    """MakeHuman (dm, Z up) onto the CMU Daz-friendly rig (cm) and back: each
    written file is in its target's units, and the walk's stride comes back."""
    mh = data_file("corpus/files/makehuman_mhx_walk1.bvh")
    daz = data_file("corpus/files/cmu_dazfriendly_03_03.bvh")
    m1 = suggested_map(tmp_path, mh, daz, "a.json")
    m2 = suggested_map(tmp_path, daz, mh, "b.json")
    out1, out2 = tmp_path / "on_daz.bvh", tmp_path / "back.bvh"
    assert cli(capsys, "retarget", mh, "--onto", daz, "--map", m1, "-o", out1)[0] == 0
    assert cli(capsys, "retarget", out1, "--onto", mh, "--map", m2, "-o", out2)[0] == 0
    on_daz = read_bvh(out1)
    assert 100.0 < _height(on_daz, 1) < 190.0           # centimetres (joints), Y up
    # the writer's 6 decimals (a pre-existing choice of write_bvh); the root's are its channels
    assert np.abs(on_daz.skeleton.offsets[1:] - read_bvh(daz).skeleton.offsets[1:]).max() <= 5.0001e-7
    back, orig = read_bvh(out2), read_bvh(mh)
    assert np.abs(back.skeleton.offsets[1:] - orig.skeleton.offsets[1:]).max() <= 5.0001e-7
    # same units as the original: heights agree to a few percent
    assert _height(back, 2) == pytest.approx(_height(orig, 2), rel=0.05)


def test_explicit_units_override_auto(tmp_path, capsys):
    src_p = data_file("bvh/02_01.bvh")
    tgt_p = data_file("bvh/07_01.bvh")
    mp = suggested_map(tmp_path, src_p, tgt_p)
    out = tmp_path / "o.bvh"
    rc, _, err = cli(capsys, "retarget", src_p, "--onto", tgt_p, "--map", mp, "-o", out, "--units", "inch,cm")
    assert rc == 0 and "02_01.bvh in inch" in err and "07_01.bvh in cm" in err, err


@pytest.mark.parametrize("flags, what", [
    (("--units", "furlong"), "--units"),
    (("--up", "X"), "--up"),
    (("--units", "cm,m,dm"), "--units"),
    (("--align-pose", "sideways"), "--align-pose"),
    (("--align-pose", "rest,99999"), "not a frame"),
])
def test_bad_values_are_one_line(tmp_path, capsys, flags, what):
    src_p, tgt_p = data_file("bvh/02_01.bvh"), data_file("bvh/07_01.bvh")
    mp = suggested_map(tmp_path, src_p, tgt_p)
    out = tmp_path / "o.bvh"
    rc, _, err = cli(capsys, "retarget", src_p, "--onto", tgt_p, "--map", mp, "-o", out, *flags)
    lines = err.strip().splitlines()
    assert rc == 2 and len(lines) == 1 and what in lines[0], err
    assert not out.exists()


# ------------------------------------------------------------------ morph
def _dog_in_cm(tmp_path):
    """The built-in dog written as a centimetre BVH (87-ish units tall)."""
    dog = load_motion(ASSETS / "dog.bvh")
    p = tmp_path / "dog_cm.bvh"
    write_bvh(p, into_file_frame(dog, Placement(0.01, "cm", "Y")))
    return p


def test_morph_blends_true_sizes(tmp_path, capsys):
    """A dog in centimetres into a CMU man: the B end of the morph is the man's
    true size in metres (not a quarter of it), the A end the dog's."""
    from morphplayer.player.scene import load_character
    from morphplayer.player.session import Session
    dog_p, man_p = _dog_in_cm(tmp_path), data_file("bvh/02_01.bvh")
    mp = suggested_map(tmp_path, dog_p, man_p)
    a, b = load_character(str(dog_p), key="a"), load_character(str(man_p), key="b")
    assert (a.placement.unit, b.placement.unit) == ("cm", "cmu")
    s = Session(a, b, read_mapfile(mp))
    dog_m, man_m = load_motion(ASSETS / "dog.bvh"), b.motion

    def height_at(t):
        f = s.evaluate(t)
        return float(np.ptp(f.world_pos[:, 1])), f

    h0, f0 = height_at(0.0)
    _, wp = motion_fk(dog_m)
    assert f0.w == 0.0 and h0 == pytest.approx(float(np.ptp(wp[0, :, 1])), rel=1e-6)
    t_end = s.window[1] + 0.2
    h1, f1 = height_at(t_end)
    assert f1.w == 1.0
    _, wm = motion_fk(man_m)
    k = int(round(f1.b_time * man_m.fps))
    assert h1 == pytest.approx(float(np.ptp(wm[k, :, 1])), rel=0.02)   # B's true height (joints), metres
    assert 1.1 < h1 < 1.8


def test_transition_writes_in_a_units(tmp_path, capsys):
    dog_p, man_p = _dog_in_cm(tmp_path), data_file("bvh/02_01.bvh")
    mp = suggested_map(tmp_path, dog_p, man_p)
    out = tmp_path / "t.bvh"
    rc, _, err = cli(capsys, "transition", dog_p, man_p, "--map", mp, "-o", out, "--length", "0.5")
    assert rc == 0, err
    t = read_bvh(out)
    _, wp = motion_fk(t)
    h = np.ptp(wp[:, :, 1], axis=1)
    assert 40 < h[0] < 100          # the dog, in its centimetres
    assert 110 < h[-1] < 180        # the man at his true size, in the dog's centimetres


# ------------------------------------------------------------------ files
def test_scene_keys(tmp_path):
    from morphplayer.io.scene import parse_scene
    from morphplayer.errors import InputError
    (tmp_path / "w.bvh").write_bytes(Path(ASSETS / "human.bvh").read_bytes())
    doc = {"version": 1, "a": {"motion": "w.bvh", "units": "cm", "up": "Z", "align_pose": "auto"},
           "b": {"motion": "w.bvh", "units": 0.5, "align_pose": 3}}
    sc = parse_scene(json.dumps(doc), tmp_path / "s.scene.json")
    a, b = sc.characters["a"], sc.characters["b"]
    assert (a.units, a.up, a.align_pose) == ("cm", "Z", "auto")
    assert (b.units, b.up, b.align_pose) == (0.5, "auto", 3)
    for bad in ({"units": "furlong"}, {"up": "X"}, {"align_pose": -1}, {"align_pose": "sideways"},
                {"units": True}):
        d = {"version": 1, "a": {"motion": "w.bvh", **bad}}
        with pytest.raises(InputError):
            parse_scene(json.dumps(d), tmp_path / "s.scene.json")


def test_scene_units_reach_the_session(tmp_path):
    from morphplayer.player.scene import load_session
    for n in ("dog.bvh", "human.bvh", "dog_to_human.map.json"):
        (tmp_path / n).write_bytes((ASSETS / n).read_bytes())
    doc = {"version": 1, "a": {"motion": "dog.bvh", "units": "dm"}, "b": {"motion": "human.bvh", "up": "Y",
                                                                           "align_pose": "auto"},
           "map": "dog_to_human.map.json"}
    p = tmp_path / "s.scene.json"
    p.write_text(json.dumps(doc))
    s = load_session(p)
    assert s.a.placement.unit == "dm" and s.a.placement.scale == 0.1
    assert s.b.placement.unit == "m" and s.b.align_pose == "auto" and s.b.align_frame is None  # T-pose kept


def test_map_align_pose_round_trip(tmp_path):
    text = '{"pairs": [["a", "b"]], "align_pose": {"source": "auto", "target": 12}}'
    m = parse_mapfile(text, tmp_path / "m.json")
    assert m.align_pose == {"source": "auto", "target": 12}
    assert m.reversed().align_pose == {"target": "auto", "source": 12}
    write_mapfile(tmp_path / "w.json", m)
    assert read_mapfile(tmp_path / "w.json").align_pose == m.align_pose
    assert parse_mapfile('{"pairs": [], "align_pose": "rest"}').align_pose == {"source": "rest", "target": "rest"}
    from morphplayer.errors import InputError
    for bad in ('"sideways"', '{"left": "rest"}', '{"source": -2}', '{"source": true}'):
        with pytest.raises(InputError):
            parse_mapfile('{"pairs": [],\n "align_pose": ' + bad + '}', "m.json")


def test_map_suggest_records_align_pose(tmp_path, capsys):
    out = tmp_path / "m.json"
    rc, so, err = cli(capsys, "map", "suggest", data_file("bvh/02_01.bvh"),
                      data_file("corpus/files/pybvh_xsens_style_test2.bvh"), "-o", out, "--align-pose", "rest,auto")
    assert rc == 0, err
    assert json.loads(out.read_text())["align_pose"] == {"source": "rest", "target": "auto"}
    assert "target aligns on frame" in so


def test_retarget_with_an_align_pose_writes_the_real_rest(tmp_path, capsys):
    """Onto a rig whose rest is degenerate (arms hanging, legs straight), aligned
    on a frame of its clip: the file holds the rig's own skeleton, and its
    bones follow the source's directions (the retarget invariant)."""
    from morphplayer.core.correspondence import bind_mapping
    from tests.core.test_retarget import worst_invariant_deg
    src_p, tgt_p = data_file("bvh/02_01.bvh"), data_file("corpus/files/pybvh_xsens_style_test2.bvh")
    mp = suggested_map(tmp_path, src_p, tgt_p)
    out = tmp_path / "o.bvh"
    rc, _, err = cli(capsys, "retarget", src_p, "--onto", tgt_p, "--map", mp, "-o", out, "--align-pose", "rest,auto",
                     "--no-limits", "--no-contacts")  # the pure transfer: the invariant holds
    assert rc == 0 and "target pybvh_xsens_style_test2.bvh aligns on frame" in err, err
    got, tgt = read_bvh(out), read_bvh(tgt_p)
    assert np.abs(got.skeleton.offsets[1:] - tgt.skeleton.offsets[1:]).max() <= 5.0001e-7
    assert np.array_equal(got.skeleton.rest_rot, tgt.skeleton.rest_rot)
    src = read_bvh(src_p)
    b = bind_mapping(read_mapfile(mp), src.skeleton, got.skeleton)
    worst, n = worst_invariant_deg(src, got, b)
    assert n >= 10 and worst < 0.05, worst   # 6 written decimals of degrees


def test_info_says_what_auto_detects(capsys):
    rc, out, _ = cli(capsys, "info", data_file("corpus/files/makehuman_mhx_walk1.bvh"), "--json")
    det = json.loads(out)["detected"]
    assert rc == 0 and (det["units"], det["up"], det["kind"]) == ("dm", "Z", "biped")
    assert 1.5 < det["size_m"] < 1.8 and "floor" in det["why"]
