"""`morphplayer info` on real files and bad input (exit 2, one line)."""
import json

import pytest

from morphplayer.cli import main
from tests.conftest import data_file


def test_info_json(capsys):
    assert main(["info", str(data_file("bvh/02_01.bvh")), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["frames"] == 344 and d["fps"] == pytest.approx(120, rel=1e-4)
    assert len(d["joints"]) == 31 and d["parents"][0] == -1 and d["parents"][1] == 0
    assert d["animations"] == []
    assert d["duration"] == pytest.approx(343 / 120, rel=1e-4)


def test_info_text_tree(capsys):
    assert main(["info", str(data_file("bvh/07_01.bvh"))]) == 0
    out = capsys.readouterr().out
    assert "317 at 120 fps" in out
    assert "\n        LeftUpLeg  [L_thigh]\n" in out  # indented under Hips > LHipJoint, with its label


def test_info_bad_input(tmp_path, capsys):
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 1 Zrotation\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\nx\n")
    assert main(["info", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.strip() == f"morphplayer: {bad}:10: 'x' is not a number"
    assert main(["info", str(tmp_path / "missing.bvh")]) == 2
    assert "no such file" in capsys.readouterr().err
    (tmp_path / "x.txt").write_text("hello")
    assert main(["info", str(tmp_path / "x.txt")]) == 2
    assert "unknown file type" in capsys.readouterr().err


def test_info_text_of_a_gltf_names_the_clip_and_its_resampling(capsys):
    """A glTF has key times, not frames: the text says which clip it shows
    and 'about 30 fps', not the fitted 29.6471 (which --json keeps exactly)."""
    fox = str(data_file("gltf/Fox.glb"))
    assert main(["info", fox]) == 0
    assert "  frames     104 over 3.417 s ('Survey', resampled at about 30 fps)\n" in capsys.readouterr().out
    assert main(["info", fox + "#Walk"]) == 0
    assert "  frames     22 over 0.708 s ('Walk', resampled at about 30 fps)\n" in capsys.readouterr().out
    assert main(["info", fox + "#Walk", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["fps"] == pytest.approx(21 / 0.7083333, rel=1e-5)


def test_info_text_says_which_axis_the_rest_height_is_along_and_a_figure_of_no_kind(capsys):
    """MakeHuman's BVH is Z up: the rest 'height' (the Y extent, 2.057 dm) is not
    its height (16.4 dm, which 'detected' gives), so the line says its axis; the
    Fox is a quadruped (its body structure: legs and arms on the floor), and a
    figure of no kind (a shark) reads 'a figure', not 'a other'."""
    assert main(["info", str(data_file("corpus/files/makehuman_mhx_walk1.bvh"))]) == 0
    out = capsys.readouterr().out
    assert "  rest pose  height 2.057 file units (along the file's Y)\n" in out
    assert "  detected   dm, Z up: a biped 1.64 m " in out
    assert main(["info", str(data_file("gltf/Fox.glb"))]) == 0
    out = capsys.readouterr().out
    assert "  detected   m, Y up: a quadruped 103 m " in out
    assert main(["info", str(data_file("corpus/files/quaternius_shark.glb"))]) == 0
    out = capsys.readouterr().out
    assert "  detected   m, Y up: a figure " in out and "a other" not in out


def test_info_shows_how_map_suggest_reads_the_body(capsys):
    """The body line and the labels in the tree: the knight's feet hang from
    the floor bone as IK effectors, yet are its feet; MakeHuman stands up +Z."""
    assert main(["info", str(data_file("corpus/files/quaternius_knight.glb"))]) == 0
    out = capsys.readouterr().out
    assert "  body       a biped, up +Y, facing +Z: 2 legs, 2 arms; IK effectors Foot.L, Foot.R" in out
    assert "      Foot.L  [L_foot]\n" in out and "      Body  [pelvis]\n" in out
    assert "    Bone\n" in out  # a control root: no label shown
    assert main(["info", "--json", str(data_file("corpus/files/makehuman_mhx_walk1.bvh"))]) == 0
    b = json.loads(capsys.readouterr().out)["body"]
    assert (b["kind"], b["up"], b["forward"], b["legs"], b["arms"]) == ("biped", "+Z", "-Y", 2, 2)
    assert b["labels"]["UpLeg_L"] == "L_thigh" and b["labels"]["Root"] == "pelvis"
