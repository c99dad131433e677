"""`morphplayer map suggest`: the file it writes, --json, one-line errors (exit 2, no output)."""
import json

import pytest

from morphplayer.cli import main
from morphplayer.core.suggest import suggest_mapping
from morphplayer.io.load import load_motion
from tests.conftest import data_file


def test_suggest_writes_mapping_file(tmp_path, capsys):
    src, tgt = data_file("bvh/02_01.bvh"), data_file("gltf/Fox.glb")
    out = tmp_path / "sub" / "man_fox.json"
    assert main(["map", "suggest", str(src), str(tgt), "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "LeftArm" in text and "b_LeftUpperArm_09" in text and f"wrote {out}" in text
    d = json.loads(out.read_text())
    assert set(d) == {"source", "target", "pairs", "confidence"}
    assert d["source"] == str(src) and d["target"] == str(tgt)
    want = suggest_mapping(load_motion(src).skeleton, load_motion(tgt).skeleton)
    assert d["pairs"] == [[p.source, p.target] for p in want]
    assert d["confidence"] == [p.confidence for p in want]
    assert ["Hips", "b_Hip_01"] in d["pairs"]
    assert list(tmp_path.glob("sub/.*")) == []  # no temporary file left behind


def test_suggest_json_stdout(tmp_path, capsys):
    src, tgt = data_file("bvh/02_01.bvh"), data_file("bvh/07_01.bvh")
    out = tmp_path / "m.json"
    assert main(["map", "suggest", str(src), str(tgt), "-o", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert [[p["source"], p["target"]] for p in d["pairs"]] == json.loads(out.read_text())["pairs"]
    assert len(d["pairs"]) == 31 and d["unmapped_source"] == [] and d["unmapped_target"] == []
    assert all(0.9 < p["confidence"] <= 1.0 and p["reason"] for p in d["pairs"])


def test_suggested_file_loads_as_a_valid_mapping(tmp_path, capsys):
    mapfile = pytest.importorskip("morphplayer.io.mapfile")
    corr = pytest.importorskip("morphplayer.core.correspondence")
    src, tgt = data_file("gltf/Fox.glb"), data_file("bvh/cmu_12_01_walk.bvh")
    out = tmp_path / "fox_man.json"
    assert main(["map", "suggest", str(src), str(tgt), "-o", str(out)]) == 0
    m = mapfile.read_mapfile(out)
    corr.bind_mapping(m, load_motion(src).skeleton, load_motion(tgt).skeleton)  # raises if invalid
    d = dict(m.pairs)
    # A quadruped's front legs onto the man's arms, hind legs onto his legs; no tail.
    assert d["b_LeftUpperArm_09"] == "LeftArm" and d["b_RightUpperArm_06"] == "RightArm"
    assert d["b_LeftLeg01_015"] == "LeftUpLeg"
    assert not any(a.startswith("b_Tail") for a in d)


def test_suggest_bad_input(tmp_path, capsys):
    good = str(data_file("bvh/02_01.bvh"))
    out = tmp_path / "m.json"
    out.write_text("old")  # a failing run must leave an existing file alone
    assert main(["map", "suggest", str(tmp_path / "missing.bvh"), good, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("morphplayer: ") and "no such file" in err
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 1 Zrotation\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\nx\n")
    assert main(["map", "suggest", good, str(bad), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.strip() == f"morphplayer: {bad}:10: 'x' is not a number"
    assert main(["map", "suggest", good, good, "-o", str(tmp_path / "m.txt")]) == 2
    assert "must be .json" in capsys.readouterr().err
    assert main(["map", "suggest", good, good, "-o", str(out), "--min-confidence", "2"]) == 2
    assert "outside 0..1" in capsys.readouterr().err
    assert out.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.bvh", "m.json"]
