"""The Characters panel's units / up axis and the Alignment panel's
alignment pose: they rebuild the morph, and the scene saves them."""
import json
import shutil

import numpy as np

import pytest

from morphplayer.player import protocol
from morphplayer.ui import scene_io

pytestmark = pytest.mark.usefixtures("demo_scene")


def test_units_and_align_pose_from_the_panels_are_saved(make_ui, scene_copy, tmp_path):
    ui, _ = make_ui((960, 540), scene=scene_copy)
    app = ui.app
    s = app.session
    info = protocol.placement_info(s, "a")
    assert info["units"] == "auto" and info["unit"] == "m" and "quadruped" in info["summary"]
    h0 = s.meta.skeleton.size()
    assert app.panels["characters"].set_placement("a", "dm", "auto"), app.last_error
    s = app.session
    assert protocol.placement_info(s, "a")["unit"] == "dm" and s.a.placement.scale == 0.1
    assert s.a.motion.skeleton.size() == pytest.approx(0.1 * s.a.placement.file_skeleton.size(), rel=1e-9)
    assert s.a.mesh.size() == pytest.approx(0.1 * s.a.file_mesh.size(), rel=1e-6)
    assert s.meta.skeleton.size() != h0
    assert app.panels["alignment"].set_align_pose("b", "auto"), app.last_error
    assert protocol.align_info(app.session, "b")["setting"] == "auto"
    assert not app.panels["alignment"].set_align_pose("b", 10 ** 6)   # reported, nothing changes
    assert protocol.align_info(app.session, "b")["setting"] == "auto"
    ui.step(2)                                                        # the panels draw the new state
    out = tmp_path / "u.scene.json"
    assert app.save_scene(out), app.last_error
    app.jobs.wait()
    js = json.loads(out.read_text())
    assert js["a"]["units"] == "dm" and "up" not in js["a"] and js["b"]["align_pose"] == "auto"
    ui2, _ = make_ui((640, 360), scene=out)
    s2 = ui2.app.session
    assert s2.a.placement.unit == "dm" and s2.b.align_pose == "auto"


def test_view_flags_change_the_characters(demo_scene, capsys, monkeypatch):
    """``view --units dm,auto --align-pose rest,auto`` applies through the panels."""
    from morphplayer.cli import main
    from morphplayer.ui import offscreen
    seen = {}
    orig = offscreen.OffscreenUI.step

    def step(self, n=1):
        if self.app.session is not None and "a" not in seen:
            s = self.app.session
            seen.update(a=s.a.placement.unit, b=s.b.placement.unit, align=s.b.align_pose)
        return orig(self, n)
    monkeypatch.setattr(offscreen.OffscreenUI, "step", step)
    rc = main(["view", str(demo_scene), "--headless", "--size", "320x180", "--exit-after", "1",
               "--units", "dm,auto", "--align-pose", "rest,auto"])
    assert rc == 0, capsys.readouterr().err
    assert seen == {"a": "dm", "b": "m", "align": "auto"}


@pytest.mark.parametrize("argv, what", [(["--units", "furlong"], "--units"), (["--up", "Q"], "--up"),
                                        (["--align-pose", "a,b,c"], "--align-pose")])
def test_view_bad_flags_are_one_line(demo_scene, capsys, argv, what):
    from morphplayer.cli import main
    rc = main(["view", str(demo_scene), "--headless", "--exit-after", "1", *argv])
    err = capsys.readouterr().err
    assert rc == 2 and what in err and err.count("\n") == 1, err


def test_a_preview_character_is_read_again_from_its_scene_folder(tmp_path, monkeypatch):
    """A single-clip scene's character is found in the scene's folder, not
    the working directory, when its units change (and saves them)."""
    from tests.conftest import data_file
    shutil.copy(data_file("bvh/02_01.bvh"), tmp_path / "walk.bvh")
    scene = tmp_path / "one.scene.json"
    scene.write_text('{"version": 1, "a": {"motion": "walk.bvh"}}')
    monkeypatch.chdir(tmp_path.parent)
    s = scene_io.load_session(scene)
    assert not protocol.is_morph(s)
    before = s.scene.characters[0].motion.root_pos.copy()
    scene_io.set_placement(s, "a", units="m")
    assert protocol.placement_info(s, "a")["unit"] == "m"
    from morphplayer.io.bvh import read_bvh
    raw = read_bvh(tmp_path / "walk.bvh").root_pos   # Y up already: metres are the file's numbers
    after = s.scene.characters[0].motion.root_pos
    assert np.array_equal(after, raw) and not np.allclose(before, raw)
