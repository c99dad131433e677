"""Scene save / reopen, autosave (atomic, beside the scene), bad files in the UI."""
import json

import pytest

from morphplayer.player import protocol

pytestmark = pytest.mark.usefixtures("demo_scene")


def test_saved_scene_reopens_with_the_edited_map_and_twist(make_ui, scene_copy, tmp_path):
    ui, d = make_ui((960, 540), scene=scene_copy)
    app = ui.app
    corr, align = app.panels["correspondence"], app.panels["alignment"]
    pairs = [p for p in corr.pairs if p != ("Head", "Head")]
    assert corr.edit_pairs("unpair Head", pairs)
    assert align.set_twist("LeftHand", 35.0)
    out = tmp_path / "mine.scene.json"
    assert app.save_scene(out), app.last_error
    app.jobs.wait()
    js = json.loads(out.read_text())
    assert js["a"]["motion"] == "dog.glb#Walk" and js["map"] == "mine.map.json"
    saved_map = json.loads((tmp_path / "mine.map.json").read_text())
    assert ["Head", "Head"] not in saved_map["pairs"] and saved_map["twist"] == {"LeftHand": 35.0}
    ui2, _ = make_ui((640, 360), scene=out)
    m = protocol.mapping(ui2.app.session)
    assert ("Head", "Head") not in m.pairs and m.twist == {"LeftHand": 35.0}


def test_unchanged_map_is_referenced_not_copied(make_ui, scene_copy, tmp_path):
    ui, _ = make_ui((640, 360), scene=scene_copy)
    out = tmp_path / "same.scene.json"
    assert ui.app.save_scene(out)
    ui.app.jobs.wait()
    assert json.loads(out.read_text())["map"] == "dog_to_human.map.json"
    assert not (tmp_path / "same.map.json").exists()


def test_saving_where_the_assets_are_not_is_refused(make_ui, scene_copy, tmp_path):
    ui, _ = make_ui((640, 360), scene=scene_copy)
    elsewhere = tmp_path / "sub" / "x.scene.json"
    elsewhere.parent.mkdir()
    assert not ui.app.save_scene(elsewhere)
    assert "outside" in ui.app.last_error and not elsewhere.exists()


def test_autosave_writes_beside_the_scene_after_an_edit(ui_ctx, scene_copy):
    from morphplayer.ui.offscreen import OffscreenUI
    with OffscreenUI((640, 360), ctx=ui_ctx, autosave=0.0) as ui:
        app = ui.app
        assert app.open_scene(scene_copy)
        ui.step(3)
        auto = scene_copy.parent / ".demo.autosave.json"
        assert not auto.exists(), "nothing changed: nothing written"
        app.panels["alignment"].set_twist("RightHand", -20.0)
        ui.step(2)
        app.jobs.wait()
        assert auto.exists()
        js = json.loads(auto.read_text())
        twist = json.loads((scene_copy.parent / js["map"]).read_text())["twist"]
        assert twist == {"RightHand": -20.0}
        leftovers = [p.name for p in scene_copy.parent.iterdir() if p.name.endswith(".tmp")]
        assert leftovers == [], "atomic writes leave no temporary files"
        app.panels["alignment"].set_twist("RightHand", 10.0)   # unsaved edit: written on close
    js = json.loads(auto.read_text())
    assert json.loads((scene_copy.parent / js["map"]).read_text())["twist"] == {"RightHand": 10.0}
    # and the autosave opens like any scene
    with OffscreenUI((320, 180), ctx=ui_ctx, autosave=None) as ui:
        assert ui.app.open_scene(auto), ui.app.last_error
        assert protocol.twists(ui.app.session) == {"RightHand": 10.0}


def test_a_scene_that_fails_to_load_keeps_the_current_one(make_ui, tmp_path):
    ui, d = make_ui()
    s = ui.app.session
    bad = tmp_path / "broken.scene.json"
    bad.write_text('{"version": 1, "a": {"motion": "missing.bvh"}}')
    assert not ui.app.open_scene(bad)
    assert ui.app.session is s
    assert "missing.bvh" in ui.app.last_error
    (tmp_path / "junk.scene.json").write_text("{ not json")
    ui.app.panels["characters"].dropped([str(tmp_path / "junk.scene.json")])   # background load
    ui.app.jobs.wait()
    d.frames(2)
    assert ui.app.session is s and "not valid JSON" in ui.app.last_error
    ui.app.panels["characters"].dropped([str(tmp_path / "notes.txt")])
    assert "not a scene" in ui.app.last_error
    d.frames(2)                                            # still drawing


def test_a_motion_that_fails_to_load_keeps_the_character(make_ui, tmp_path):
    ui, d = make_ui()
    s = ui.app.session
    before = protocol.character_info(s, "b")["name"]
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n")
    ui.app.panels["characters"].load_character("b", str(bad))
    ui.app.jobs.wait()
    d.frames(2)
    assert ui.app.session is s and protocol.character_info(s, "b")["name"] == before
    assert "bad.bvh" in ui.app.last_error


def test_replacing_a_character_keeps_the_map_when_it_fits(make_ui, demo_scene):
    ui, d = make_ui()
    app = ui.app
    old = app.session
    app.panels["characters"].load_character("b", str(demo_scene.parent / "human.bvh"))
    app.jobs.wait()
    d.frames(2)
    s = app.session
    assert s is not old and s.b.mesh is None, app.last_error
    assert s.mapping.pairs == old.mapping.pairs
    assert protocol.character_info(s, "b")["name"] == "human"
    assert app.renderer.settings.show_skeletons, "B has no mesh: its skeleton is drawn"
    assert "human" in app.messages[-1].text


def test_a_character_the_map_does_not_fit_gets_a_suggested_map(make_ui, data):
    fox = data("gltf/Fox.glb")
    ui, d = make_ui()
    app = ui.app
    app.panels["characters"].load_character("b", f"{fox}#Walk")
    app.jobs.wait()
    d.frames(2)
    s = app.session
    assert s.b.motion.skeleton.num_joints != 31, app.last_error
    assert s.mapping.confidence is not None and len(s.mapping.pairs) >= 10
    assert "suggested map" in app.messages[-1].text
    corr = app.panels["correspondence"]
    d.frames(1)
    assert corr.pairs == list(s.mapping.pairs)


def test_view_options_and_playback_settings_round_trip(make_ui, scene_copy, tmp_path):
    ui, _ = make_ui((640, 360), scene=scene_copy)
    app = ui.app
    st = app.renderer.settings
    assert st.show_meshes and not st.show_skeletons          # the demo's defaults
    st.show_meshes, st.show_skeletons = False, True
    app.session.set_speed(0.5)
    app.session.set_loop(False)
    out = tmp_path / "view.scene.json"
    assert app.save_scene(out), app.last_error
    app.jobs.wait()
    assert json.loads(out.read_text())["view"] == {"meshes": False, "skeletons": True, "speed": 0.5,
                                                   "loop": False}
    ui2, _ = make_ui((640, 360), scene=out)
    st2 = ui2.app.renderer.settings
    assert (st2.show_meshes, st2.show_skeletons) == (False, True)
    assert ui2.app.session.speed == 0.5 and ui2.app.session.loop is False


def test_bad_view_option_is_refused_with_the_key(make_ui, scene_copy, tmp_path):
    js = json.loads(scene_copy.read_text())
    js["view"] = {"meshes": "yes"}
    bad = tmp_path / "bad.scene.json"
    bad.write_text(json.dumps(js))
    from morphplayer.errors import InputError
    from morphplayer.io.scene import read_scene
    with pytest.raises(InputError, match="view.meshes"):
        read_scene(bad)


def test_character_rate_text_says_about_for_a_fitted_rate():
    """The Characters panel shows a BVH's rate as it is and a resampled glTF
    clip's fitted rate (Fox's Walk, 29.65) as what it was read at."""
    from morphplayer.ui.panels.characters import rate_text
    assert rate_text(120.0) == "120 fps"
    assert rate_text(21 / 0.7083333) == "~30 fps"
    assert rate_text(12.5) == "12.5 fps"


def test_morph_choice_saves_and_reopens(make_ui, scene_copy, tmp_path):
    """View > Morph is written as the scene's "morph" key (left out while it
    is the default) and a reopened scene draws what it says."""
    ui, _ = make_ui((640, 360), scene=scene_copy)
    out = tmp_path / "plain.scene.json"
    assert ui.app.save_scene(out)
    ui.app.jobs.wait()
    assert "morph" not in json.loads(out.read_text())
    ui.app.panels["viewport"].morph = "dissolve"
    out = tmp_path / "d.scene.json"
    assert ui.app.save_scene(out)
    ui.app.jobs.wait()
    assert json.loads(out.read_text())["morph"] == "dissolve"
    ui2, _ = make_ui((640, 360), scene=out)
    assert ui2.app.panels["viewport"].morph_kind() == "dissolve"
