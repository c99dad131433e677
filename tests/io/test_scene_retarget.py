"""The scene key ``retarget`` (a character playing another clip retargeted onto
its skeleton) and the built-in scenes' confinement to the assets folder."""
import json
import shutil

import numpy as np
import pytest

from morphplayer.cli import main
from morphplayer.errors import InputError
from morphplayer.io.bvh import read_bvh
from morphplayer.io.scene import format_scene, is_morph, read_scene, scene_root
from tests.render.scenes import load_scene
from morphplayer.resources import assets_dir, builtin_scenes

A = assets_dir()


@pytest.fixture
def folder(tmp_path):
    for n in ("dog.glb", "human.glb", "dog.bvh", "human.bvh", "dog_to_human.map.json"):
        shutil.copy(A / n, tmp_path / n)
    return tmp_path


DOG_ON_MAN = {"version": 1, "name": "dog-on-man",
              "a": {"motion": "dog.glb#Walk"},
              "b": {"motion": "human.glb#Walk", "name": "man",
                    "retarget": {"from": "dog.glb#Walk", "map": "dog_to_human.map.json"}}}


def _write(folder, doc, name="s.scene.json"):
    p = folder / name
    p.write_text(json.dumps(doc, indent=2) if not isinstance(doc, str) else doc)
    return p


def test_retarget_key_reads_and_formats_back(folder):
    spec = read_scene(_write(folder, DOG_ON_MAN))
    assert not is_morph(spec)
    b = spec.characters["b"]
    assert b.retarget == (folder / "dog.glb", "Walk", folder / "dog_to_human.map.json")
    assert spec.characters["a"].retarget is None
    text = format_scene(spec)
    assert json.loads(text)["b"]["retarget"] == DOG_ON_MAN["b"]["retarget"]
    again = read_scene(_write(folder, text, "t.scene.json"))
    assert again.characters == spec.characters and format_scene(again) == text


def test_the_character_plays_what_the_retarget_command_writes(folder, tmp_path_factory):
    """Exact invariant: the scene's man is ``morphplayer retarget`` of the dog's walk."""
    out = tmp_path_factory.mktemp("cmd") / "dog_on_man.bvh"
    assert main(["retarget", str(folder / "dog.glb#Walk"), "--onto", str(folder / "human.glb#Walk"),
                 "--map", str(folder / "dog_to_human.map.json"), "-o", str(out), "--quiet"]) == 0
    ref = read_bvh(out)
    scene = load_scene(_write(folder, DOG_ON_MAN))
    dog, man = scene.characters
    assert man.motion.skeleton.names == ref.skeleton.names and man.mesh is not None
    assert man.motion.num_frames == dog.motion.num_frames == ref.num_frames
    # BVH stores Euler degrees with 6 decimals: agreement to ~1e-6 of a turn
    from morphplayer.core.fk import motion_fk
    from morphplayer.core.motion import Motion
    own = Motion(man.motion.skeleton, man.motion.fps, man.motion.local_rot, man.motion.root_pos,
                 man.motion.local_pos, "x")
    _, wp = motion_fk(own)
    _, wp_ref = motion_fk(ref)
    assert np.abs(wp - wp_ref).max() < 1e-4
    # ...and it is not the man's own walk.
    own_walk = load_scene(str(folder / "human.glb#Walk")).characters[0].motion
    assert np.abs(own_walk.root_pos[:10] - man.motion.root_pos[:10]).max() > 0.01


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["b"]["retarget"].pop("map"), "missing 'map'"),
    (lambda d: d["b"]["retarget"].update(speed=2), "unknown key 'speed'"),
    (lambda d: d["b"]["retarget"].update({"from": "cat.bvh"}), "b.retarget.from: file 'cat.bvh' not found"),
    (lambda d: d["b"].update(retarget="dog.glb"), "b.retarget: must be a JSON object"),
    (lambda d: d.update(map="dog_to_human.map.json"), "only in a scene without a morph"),
])
def test_bad_retarget_keys_are_one_line_errors(folder, edit, message):
    doc = json.loads(json.dumps(DOG_ON_MAN))
    edit(doc)
    with pytest.raises(InputError) as e:
        read_scene(_write(folder, doc))
    assert message in e.value.message and "\n" not in str(e.value)
    assert e.value.path.endswith("s.scene.json")


def test_a_map_that_does_not_fit_names_the_map(folder):
    doc = json.loads(json.dumps(DOG_ON_MAN))
    doc["b"]["retarget"]["from"] = "human.bvh"           # the man's walk through the dog's map onto the man
    with pytest.raises(InputError) as e:
        load_scene(_write(folder, doc))
    assert e.value.path.endswith("dog_to_human.map.json") and "s.scene.json" in e.value.message


def test_cli_render_of_a_bad_retarget_scene_is_exit_2(folder, capsys, tmp_path_factory):
    doc = json.loads(json.dumps(DOG_ON_MAN))
    doc["b"]["retarget"]["from"] = "human.bvh"
    rc = main(["render", str(_write(folder, doc)), "-o", str(tmp_path_factory.mktemp("o")), "-q"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and err.startswith("morphplayer: ")


# ------------------------------------------------------- where paths may go
def test_scene_root_is_the_assets_folder_for_built_in_scenes(folder):
    assert scene_root(A / "scenes" / "x.scene.json") == A.resolve()
    assert scene_root(A / "demo.scene.json") == A.resolve()
    assert scene_root(folder / "s.scene.json") == folder.resolve()


def test_a_user_scene_still_may_not_leave_its_folder(folder):
    (folder / "sub").mkdir()
    doc = json.loads(json.dumps(DOG_ON_MAN))
    doc["a"]["motion"] = "../dog.glb#Walk"
    with pytest.raises(InputError, match="escapes the folder"):
        read_scene(_write(folder / "sub", doc))


def test_built_in_scenes_name_assets_but_nothing_outside(tmp_path):
    for name, path in builtin_scenes().items():
        spec = read_scene(path)                        # ../dog.glb etc. are inside the assets folder
        for c in spec.characters.values():
            assert A.resolve() in c.motion.parents
    # A built-in scene reaching out of the assets folder is refused like any other.
    bad = A / "scenes" / "zz-escape-test.scene.json"
    text = json.dumps({"version": 1, "a": {"motion": "../../README.md"}})
    with pytest.raises(InputError, match="escapes the folder"):
        from morphplayer.io.scene import parse_scene
        parse_scene(text, bad)
    with pytest.raises(InputError, match="absolute"):
        parse_scene(json.dumps({"version": 1, "a": {"motion": str(A / "dog.bvh")}}), bad)

