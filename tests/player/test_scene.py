"""Scene files: the format, table-driven key checking, paths kept inside the folder."""
import json
import shutil

import pytest

from morphplayer.errors import InputError
from morphplayer.player import scene as sc
from morphplayer.player.scene import Key, add_keys, load_session, read_scene
from morphplayer.resources import assets_dir


@pytest.fixture
def folder(tmp_path):
    for n in ("dog.glb", "human.glb", "walk.bvh", "map.json"):
        (tmp_path / n).write_bytes(b"")
    return tmp_path


def write(folder, doc, name="s.scene.json"):
    p = folder / name
    p.write_text(json.dumps(doc, indent=1) if not isinstance(doc, str) else doc)
    return p


DEMO = {"version": 1, "a": {"motion": "dog.glb#Walk", "mesh": "dog.glb"},
        "b": {"motion": "human.glb#Walk", "mesh": "human.glb"}, "map": "map.json",
        "transition": {"at": "auto", "length": 1.5, "curve": "smoothstep"}, "camera": {"follow": True}}


def test_demo_shape_reads(folder):
    s = read_scene(write(folder, DEMO))
    a, b = s.characters["a"], s.characters["b"]
    assert a.motion == (folder / "dog.glb").resolve() and a.animation == "Walk" and a.mesh.name == "dog.glb"
    assert b.motion_spec.endswith("human.glb#Walk")
    assert s.map == (folder / "map.json").resolve()
    assert s.transition == {"at": "auto", "length": 1.5, "curve": "smoothstep"}
    assert s.camera == {"follow": True}


@pytest.mark.parametrize("at, want", [("auto", "auto"), ("10:20", (10.0, 20.0)), ([3, 4.5], (3.0, 4.5))])
def test_at_forms(folder, at, want):
    doc = json.loads(json.dumps(DEMO))
    doc["transition"]["at"] = at
    assert read_scene(write(folder, doc)).transition["at"] == want


@pytest.mark.parametrize("edit, where", [
    (lambda d: d.update(colour="red"), "unknown key 'colour'"),
    (lambda d: d["a"].update(speed=2), "a: unknown key 'speed'"),
    (lambda d: d["transition"].update(lenght=1), "transition: unknown key 'lenght'"),
    (lambda d: d["camera"].update(zoom=1), "camera: unknown key 'zoom'"),
])
def test_unknown_keys_name_file_key_and_line(folder, edit, where):
    doc = json.loads(json.dumps(DEMO))
    edit(doc)
    p = write(folder, doc)
    with pytest.raises(InputError) as e:
        read_scene(p)
    assert e.value.path == str(p) and where in e.value.message
    key = where.split("'")[1]
    lines = p.read_text().splitlines()
    assert e.value.line is not None and f'"{key}"' in lines[e.value.line - 1]


@pytest.mark.parametrize("edit, msg", [
    (lambda d: d["a"].update(motion="cat.glb#Walk"), "a.motion: file 'cat.glb' not found"),
    (lambda d: d["b"].update(mesh="nope.glb"), "b.mesh: file 'nope.glb' not found"),
    (lambda d: d.update(map="maps/x.json"), "map: file 'maps/x.json' not found"),
    (lambda d: d["a"].update(motion="../walk.bvh"), "a.motion: path '../walk.bvh' escapes the folder"),
    (lambda d: d.update(map="/etc/passwd"), "map: path '/etc/passwd' is absolute"),
    (lambda d: d["transition"].update(length="1.5"), "transition.length: must be a number"),
    (lambda d: d["transition"].update(length=0), "transition.length: must be positive"),
    (lambda d: d["transition"].update(curve="bounce"), "transition.curve: \"bounce\" is not one of"),
    (lambda d: d["transition"].update(at="soon"), "transition.at: must be \"auto\""),
    (lambda d: d["camera"].update(fov=500), "camera.fov: must be between 1 and 170"),
    (lambda d: d["a"].update(loop="yes"), "a.loop: must be true or false"),
    (lambda d: d.update(version=2), "version: 2 is not supported"),
    (lambda d: d.pop("a"), "scene: missing 'a'"),
    (lambda d: d["b"].pop("motion"), "b: missing 'motion'"),
    (lambda d: d.update(b=[1]), "b: must be a JSON object"),
])
def test_bad_scenes(folder, edit, msg):
    doc = json.loads(json.dumps(DEMO))
    edit(doc)
    p = write(folder, doc)
    with pytest.raises(InputError) as e:
        read_scene(p)
    assert e.value.path == str(p)
    assert msg in e.value.message


def test_not_json_and_not_object(folder):
    with pytest.raises(InputError) as e:
        read_scene(write(folder, '{"version": 1,\n "a": {"motion": "walk.bvh"},\n}'))
    assert "not valid JSON" in e.value.message and e.value.line == 3
    with pytest.raises(InputError, match="JSON object"):
        read_scene(write(folder, "[1, 2]"))
    with pytest.raises(InputError, match="no such file"):
        read_scene(folder / "absent.scene.json")


def test_keys_are_a_table_others_extend(folder):
    saved = {k: dict(v) for k, v in sc.SCENE_KEYS.items()}
    try:
        add_keys("", {"view": Key("object")})
        add_keys("view", {"skeleton": Key("bool"), "twist": Key("object")})
        add_keys("view.twist", {"*": Key("number")})
        doc = dict(DEMO, view={"skeleton": True, "twist": {"LeftHand": 90}})
        s = read_scene(write(folder, doc))
        assert s.sections["view"]["skeleton"] is True and s.sections["view.twist"] == {"LeftHand": 90.0}
        doc["view"]["grid"] = 1
        with pytest.raises(InputError, match="view: unknown key 'grid'"):
            read_scene(write(folder, doc))
        doc["view"] = {"twist": {"LeftHand": "ninety"}}
        with pytest.raises(InputError, match="view.twist.LeftHand: must be a number"):
            read_scene(write(folder, doc))
    finally:
        sc.SCENE_KEYS.clear()
        sc.SCENE_KEYS.update(saved)


def _real_folder(tmp_path):
    assets = assets_dir()
    if not (assets / "demo.scene.json").exists():
        pytest.skip("built-in assets not generated yet")
    for n in ("dog.glb", "human.glb", "dog_to_human.map.json"):
        shutil.copy(assets / n, tmp_path / n)
    return tmp_path


def test_load_session_and_its_errors(tmp_path):
    f = _real_folder(tmp_path)
    doc = {"version": 1, "a": {"motion": "dog.glb#Walk"}, "b": {"motion": "human.glb#Walk", "loop": False},
           "map": "dog_to_human.map.json", "transition": {"at": [5, 10], "length": 0.5, "curve": "cosine"}}
    s = load_session(write(f, doc))
    assert s.a.mesh is not None  # the motion file's own mesh
    assert not s.b.loop and s.settings.curve == "cosine" and s.plan.a_start == pytest.approx(5 / 30)
    # frames out of range: an InputError naming the transition
    doc["transition"]["at"] = [5, 10000]
    with pytest.raises(InputError, match="transition: frame 10000 is out of range for B"):
        load_session(write(f, doc))
    doc["transition"]["at"] = "auto"
    doc["b"]["motion"] = "human.glb#Run"
    with pytest.raises(InputError, match="b: .*no animation named 'Run'"):
        load_session(write(f, doc))
    doc.pop("b")
    with pytest.raises(InputError, match="a morph needs 'b'"):
        load_session(write(f, doc))


def test_an_align_pose_outside_the_clip_names_the_scene_key_and_line_once(tmp_path):
    """A character's align_pose past its clip's end: one message naming the scene
    file, the line of that key and the key (it read 'S: a: S: a: align pose ...')."""
    f = _real_folder(tmp_path)
    doc = {"version": 1, "a": {"motion": "dog.glb#Walk"},
           "b": {"motion": "human.glb#Walk", "align_pose": 99999}, "map": "dog_to_human.map.json"}
    p = write(f, doc)
    with pytest.raises(InputError) as e:
        load_session(p)
    line = next(i for i, ln in enumerate(p.read_text().splitlines(), 1) if '"align_pose"' in ln)
    assert str(e.value) == f"{p}:{line}: b.align_pose: align pose frame 99999 is not a frame of the clip (0..132)"
