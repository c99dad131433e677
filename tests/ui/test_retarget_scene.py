"""The player opens a scene whose character plays a retargeted clip (the
built-in dog-on-man) and saves it with its ``retarget`` key."""
import json
import shutil

import numpy as np

from morphplayer.resources import assets_dir
from morphplayer.player import protocol
from morphplayer.ui import scene_io

A = assets_dir()
DOG_ON_MAN = {"version": 1,
              "a": {"motion": "dog.glb#Walk"},
              "b": {"motion": "human.glb#Walk",
                    "retarget": {"from": "dog.glb#Walk", "map": "dog_to_human.map.json"}}}


def test_player_plays_and_saves_a_retarget_scene(make_ui, tmp_path):
    for n in ("dog.glb", "human.glb", "dog_to_human.map.json"):
        shutil.copy(A / n, tmp_path / n)
    scene = tmp_path / "dog-on-man.scene.json"
    scene.write_text(json.dumps(DOG_ON_MAN))
    ui, _ = make_ui((640, 360), scene=scene)
    app = ui.app
    dog, man = app.session.scene.characters
    own = scene_io.load_session(A / "scenes" / "dog-on-man.scene.json").scene.characters[1].motion
    assert np.allclose(man.motion.local_rot, own.local_rot)      # the dog's walk on the man
    out = tmp_path / "saved.scene.json"
    assert app.save_scene(out), app.last_error
    app.jobs.wait()
    js = json.loads(out.read_text())
    assert js["b"]["retarget"] == DOG_ON_MAN["b"]["retarget"] and "retarget" not in js["a"]
    assert "map" not in js


def test_overlay_says_which_figure_plays_a_retargeted_clip(make_ui):
    ui, _ = make_ui((640, 360), scene=A / "scenes" / "dog-on-man.scene.json")
    assert "preview: human plays dog.glb#Walk retargeted" in protocol.overlay_lines(ui.app.session)
    ui2, _ = make_ui((640, 360), scene=A / "dog.bvh")
    assert "preview: each character plays its own motion" in protocol.overlay_lines(ui2.app.session)
