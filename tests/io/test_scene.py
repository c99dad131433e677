"""io/scene.py both ways: format_scene is the inverse of parse_scene; is_morph."""
import json

import pytest

from morphplayer.errors import InputError
from morphplayer.io import scene as sc
from morphplayer.io.scene import CharacterSpec, Key, SceneSpec, add_keys, format_scene, is_morph, read_scene
from morphplayer.resources import assets_dir


@pytest.fixture
def folder(tmp_path):
    for n in ("dog.glb", "human.glb", "walk.bvh", "map.json"):
        (tmp_path / n).write_bytes(b"")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "run.bvh").write_bytes(b"")
    return tmp_path


FULL = {"version": 1, "name": "dog to man", "description": "every key",
        "a": {"motion": "dog.glb#Walk", "name": "dog", "mesh": "dog.glb", "loop": True, "units": "cm",
              "up": "Z", "align_pose": 3},
        "b": {"motion": "sub/run.bvh", "units": 0.0254, "align_pose": "auto"},
        "map": "map.json",
        "transition": {"at": [10, 20.5], "length": 1.25, "curve": "cosine", "time_warp": True,
                       "blend": "inertialize"},
        "camera": {"yaw": 35.5, "pitch": 12.0, "fov": 40.0, "follow": False},
        "view": {"meshes": False, "skeletons": True, "speed": 0.5, "loop": False}}


def _write(folder, doc, name="s.scene.json"):
    p = folder / name
    p.write_text(json.dumps(doc) if not isinstance(doc, str) else doc)
    return p


@pytest.mark.parametrize("doc", [FULL,
                                 {"version": 1, "a": {"motion": "walk.bvh"}},
                                 {"version": 1, "a": {"motion": "walk.bvh"}, "b": {"motion": "human.glb"},
                                  "map": "map.json", "transition": {"at": "7:8"}, "camera": {"follow": True}}])
def test_format_is_the_inverse_of_parse(folder, doc):
    spec = read_scene(_write(folder, doc))
    text = format_scene(spec)
    again = read_scene(_write(folder, text))
    assert again == spec
    assert format_scene(again) == text  # a formatted scene formats to itself
    assert text.endswith("}\n") and json.loads(text)["version"] == 1


def test_format_writes_relative_posix_paths_and_leaves_defaults_out(folder):
    js = json.loads(format_scene(read_scene(_write(folder, FULL))))
    assert js["b"] == {"motion": "sub/run.bvh", "units": 0.0254, "align_pose": "auto"}
    assert js["a"]["motion"] == "dog.glb#Walk" and js["map"] == "map.json"
    assert js["transition"]["at"] == [10.0, 20.5]
    assert list(js) == ["version", "name", "description", "a", "b", "map", "transition", "camera", "view"]
    assert list(js["a"]) == ["motion", "name", "mesh", "loop", "units", "up", "align_pose"]
    spec = SceneSpec(folder / "t.scene.json", {"a": CharacterSpec("a", folder / "walk.bvh", None)}, None, {}, {})
    assert format_scene(spec) == '{\n  "version": 1,\n  "a": {\n    "motion": "walk.bvh"\n  }\n}\n'


def test_format_refuses_a_file_outside_the_scene_folder(folder, tmp_path_factory):
    other = tmp_path_factory.mktemp("elsewhere") / "x.bvh"
    other.write_bytes(b"")
    spec = SceneSpec(folder / "t.scene.json", {"a": CharacterSpec("a", other, None)}, None, {}, {})
    with pytest.raises(InputError, match="a's motion .* is outside"):
        format_scene(spec)
    spec = SceneSpec(folder / "t.scene.json", {"a": CharacterSpec("a", folder / "walk.bvh", None)}, other, {}, {})
    with pytest.raises(InputError, match="the map .* is outside"):
        format_scene(spec)


def test_format_writes_sections_others_added(folder):
    saved = {k: dict(v) for k, v in sc.SCENE_KEYS.items()}
    try:
        add_keys("", {"extra": Key("object")})
        add_keys("extra", {"clip": Key("motion"), "twist": Key("object")})
        add_keys("extra.twist", {"*": Key("number")})
        doc = dict(FULL, extra={"clip": "sub/run.bvh", "twist": {"LeftHand": 90}})
        spec = read_scene(_write(folder, doc))
        text = format_scene(spec)
        assert json.loads(text)["extra"] == {"clip": "sub/run.bvh", "twist": {"LeftHand": 90.0}}
        assert read_scene(_write(folder, text)) == spec
    finally:
        sc.SCENE_KEYS.clear()
        sc.SCENE_KEYS.update(saved)


def test_is_morph(folder):
    assert is_morph(read_scene(_write(folder, FULL)))
    assert not is_morph(read_scene(_write(folder, {"version": 1, "a": {"motion": "walk.bvh"}})))
    assert not is_morph(read_scene(_write(folder, {"version": 1, "a": {"motion": "walk.bvh"},
                                                   "b": {"motion": "dog.glb"}})))
    assert not is_morph(read_scene(_write(folder, {"version": 1, "a": {"motion": "walk.bvh"}, "map": "map.json"})))


def test_the_demo_scene_formats_to_its_own_values():
    p = assets_dir() / "demo.scene.json"
    if not p.exists():
        pytest.skip("built-in assets not generated yet")
    spec = read_scene(p)
    assert json.loads(format_scene(spec)) == json.loads(p.read_text(encoding="utf-8"))
