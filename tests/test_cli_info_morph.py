"""`morphplayer info` shows a mesh's morph targets: names, default weights
and the range the clip animates them over."""
import json

from morphplayer.cli import main
from tests.conftest import data_file
from tests.io.morph_files import morph_copy


def test_info_lists_morph_targets_and_their_weights(tmp_path, capsys):
    p = tmp_path / "m.glb"
    morph_copy(data_file("gltf/RiggedSimple.glb"), p, T=2)
    assert main(["info", str(p), "--json"]) == 0
    t = json.loads(capsys.readouterr().out)["mesh"]["morph_targets"]
    assert [e["name"] for e in t] == ["shape0", "shape1"] and [e["default"] for e in t] == [0.25, 0.0]
    lo, hi = t[1]["animated"]
    assert 0.0 <= lo < 0.05 and 0.95 < hi <= 1.0
    assert main(["info", str(p)]) == 0
    out = capsys.readouterr().out
    assert "morph      shape0: weight 0.25, animated" in out


def test_info_counts_many_targets(tmp_path, capsys):
    p = tmp_path / "m.glb"
    morph_copy(data_file("gltf/RiggedSimple.glb"), p, T=11, names=False, animate=False)
    assert main(["info", str(p)]) == 0
    out = capsys.readouterr().out
    assert out.count("  morph      2:") == 8 and "3 more targets" in out and "animated" not in out


def test_info_without_targets_says_nothing_of_them(capsys):
    assert main(["info", str(data_file("gltf/CesiumMan.glb"))]) == 0
    assert "morph " not in capsys.readouterr().out
