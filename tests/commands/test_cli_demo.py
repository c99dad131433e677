"""``morphplayer demo [NAME]`` / ``--list``: the built-in scenes."""
from __future__ import annotations

import json

import pytest

from morphplayer.cli import main
from morphplayer.commands.demo import DEFAULT, demo_scene
from morphplayer.resources import asset_path, assets_dir, builtin_scenes

PAPER = ("dog-to-man", "dog-on-man", "shark-on-man")


def test_the_paper_s_three_results_are_built_in():
    scenes = builtin_scenes()
    assert set(PAPER) <= set(scenes)
    for name, path in scenes.items():
        assert path.parent == assets_dir() / "scenes" and path.name == f"{name}.scene.json"
        doc = json.loads(path.read_text())
        assert doc["name"] == name and doc["description"].strip()


def test_list_prints_every_scene_with_its_description(capsys):
    assert main(["demo", "--list"]) == 0
    out = capsys.readouterr().out.splitlines()
    scenes = builtin_scenes()
    assert [line.split()[0] for line in out] == list(scenes)
    for line, (name, path) in zip(out, scenes.items()):
        assert json.loads(path.read_text())["description"] in line
        assert line.endswith("(default)") == (name == DEFAULT)


def test_default_is_the_dog_to_man_morph():
    assert DEFAULT == "dog-to-man"
    assert demo_scene() == builtin_scenes()["dog-to-man"] == demo_scene("dog-to-man")
    # the same scene as the older top-level demo.scene.json
    a = json.loads(demo_scene().read_text())
    b = json.loads(asset_path("demo.scene.json").read_text())
    strip = lambda p: p.replace("../", "") if isinstance(p, str) else p
    for k in ("a", "b"):
        assert {x: strip(v) for x, v in a[k].items()} == b[k]
    assert strip(a["map"]) == b["map"] and a["transition"] == b["transition"]


@pytest.mark.parametrize("name", ["cat", "dog-on-man.scene.json", "../demo"])
def test_unknown_name_is_one_line_listing_the_known_ones(capsys, name, tmp_path):
    rc = main(["demo", name, "--headless", "-o", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and err.startswith("morphplayer: ")
    assert repr(name) in err and all(n in err for n in builtin_scenes())
    assert not (tmp_path / "out").exists()


def test_named_scene_captures_headless_without_a_display(gl_ctx, tmp_path, capsys, monkeypatch):
    pytest.importorskip("imageio_ffmpeg")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    out = tmp_path / "cap"
    rc = main(["demo", "dog-on-man", "--size", "64x36", "-o", str(out)])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    assert "no display" in cap.err
    assert (out / "dog-on-man.mp4").stat().st_size > 1000 and (out / "dog-on-man.contact.png").is_file()
