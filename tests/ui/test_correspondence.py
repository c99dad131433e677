"""The correspondence panel: pairing, unpairing, invalid pairs, suggest, undo."""
import numpy as np
import pytest
from imgui_bundle import imgui

from morphplayer.player import protocol
from morphplayer.ui.testing import center

pytestmark = pytest.mark.usefixtures("demo_scene")
SIZE = (1280, 720)   # the joint lists need room


def _find(d, panel, text):
    """Filter the lists to ``text`` so its row is visible, then return the panel."""
    x, y = center(panel.rects["filter"])
    d.click(x, y)
    io = d.io
    io.add_key_event(imgui.Key.mod_ctrl, True)
    io.add_key_event(imgui.Key.a, True)
    d.frames()
    io = d.io
    io.add_key_event(imgui.Key.a, False)
    io.add_key_event(imgui.Key.mod_ctrl, False)
    io.add_key_event(imgui.Key.backspace, True)
    d.frames()
    d.io.add_key_event(imgui.Key.backspace, False)
    d.type(text)
    d.frames()


def test_pairing_two_bones_changes_the_map(make_ui):
    ui, d = make_ui(SIZE)
    s, panel = ui.app.session, ui.app.panels["correspondence"]
    before = protocol.mapping(s)
    meta_before = s.meta
    t_mid = sum(s.window) / 2
    pose_before = s.evaluate(t_mid).world.copy()
    # The dog's tail has no partner in the demo map; pair its first joint with the
    # human's hips, next to the dog's own hips (many-to-one).
    _find(d, panel, "Tail1")
    d.click(*center(panel.rects["src:Tail1"]))
    assert panel.sel_a == {"Tail1"}
    _find(d, panel, "Hips")
    d.click(*center(panel.rects["tgt:Hips"]))
    assert panel.sel_b == "Hips"
    d.click(*center(panel.rects["pair"]))
    after = protocol.mapping(s)
    assert ("Tail1", "Hips") in after.pairs, ui.app.last_error
    assert len(after.pairs) == len(before.pairs) + 1
    assert not panel.invalid
    # ... and the retarget/morph: the session rebuilt its meta-skeleton from the new map,
    # and the dog's hips now average in its tail, so the morphing pose changes.
    assert s.mapping is after and s.bound.many_to_one and s.meta is not meta_before
    pose_after = s.evaluate(t_mid).world
    assert np.abs(pose_after[0, :3, :3] - pose_before[0, :3, :3]).max() > 1e-3
    # Undo puts the old map back (and the old pose), redo the new one.
    d.key(imgui.Key.z, ctrl=True)
    assert protocol.mapping(s).pairs == before.pairs
    assert np.allclose(s.evaluate(t_mid).world, pose_before, atol=1e-9)
    d.key(imgui.Key.y, ctrl=True)
    assert ("Tail1", "Hips") in protocol.mapping(s).pairs


def test_a_pair_that_makes_the_meta_skeleton_ambiguous_is_red(make_ui):
    ui, d = make_ui(SIZE)
    s, panel = ui.app.session, ui.app.panels["correspondence"]
    before = protocol.mapping(s)
    panel.sel_a, panel.sel_b = {"Tail1"}, "LHipJoint"     # above the human's left leg, not the dog's
    assert panel.pair_selected()
    assert protocol.mapping(s) is before
    k = panel.pairs.index(("Tail1", "LHipJoint"))
    assert list(panel.invalid) == [k], "the new pair is the one marked, not the leg it clashes with"
    assert "ambiguous" in panel.invalid[k]


def test_removing_a_pair_with_its_button(make_ui):
    ui, d = make_ui(SIZE)
    s, panel = ui.app.session, ui.app.panels["correspondence"]
    first = protocol.mapping(s).pairs[0]
    k = len(protocol.mapping(s).pairs)
    last = protocol.mapping(s).pairs[1]
    d.click(*center(panel.rects["remove:1"]))
    pairs = protocol.mapping(s).pairs
    assert len(pairs) == k - 1 and last not in pairs and pairs[0] == first


def test_an_invalid_pair_is_red_with_the_reason_and_the_map_stays(make_ui):
    ui, d = make_ui(SIZE)
    s, panel = ui.app.session, ui.app.panels["correspondence"]
    before = protocol.mapping(s)
    # Crossed ancestry: re-pair the dog's Head (below its Neck, which drives the human's Neck)
    # onto the human's LowerBack, which is above the human's Neck.
    _find(d, panel, "Head")
    d.click(*center(panel.rects["src:Head"]))
    _find(d, panel, "LowerBack")
    d.click(*center(panel.rects["tgt:LowerBack"]))
    d.click(*center(panel.rects["pair"]))
    d.frames()
    assert protocol.mapping(s) is before, "the session keeps the last valid map"
    bad = [panel.pairs[k] for k in panel.invalid]
    assert ("Head", "LowerBack") in bad
    reason = panel.invalid[panel.pairs.index(("Head", "LowerBack"))]
    assert "crossed ancestry" in reason and "'Head'" in reason
    assert "crossed ancestry" in ui.app.last_error          # the status bar shows it
    assert "invalid_reason" in panel.rects                 # and the panel, in red, under the table
    # Unpairing the offending pair makes the draft valid again, and it is applied.
    d.click(*center(panel.rects[f"remove:{panel.pairs.index(('Head', 'LowerBack'))}"]))
    assert not panel.invalid
    assert set(protocol.mapping(s).pairs) == set(before.pairs) - {("Head", "Head")}
    # Undo twice: back to the original map (the removal, then the refused pair).
    d.key(imgui.Key.z, ctrl=True)
    d.key(imgui.Key.z, ctrl=True)
    assert protocol.mapping(s).pairs == before.pairs and not panel.invalid


def test_suggest_fills_the_table_with_confidences(make_ui):
    ui, d = make_ui(SIZE)
    s, panel = ui.app.session, ui.app.panels["correspondence"]
    panel.edit_pairs("clear", [])
    assert panel.general_error is not None      # an empty map is refused, the old one stays
    d.click(*center(panel.rects["suggest"]))
    m = protocol.mapping(s)
    assert len(m.pairs) >= 15 and ("Hips", "Hips") in m.pairs
    assert all(0.0 < panel.confidence[p] <= 1.0 for p in m.pairs)
    assert m.confidence is not None and len(m.confidence) == len(m.pairs)


def test_loading_a_bad_map_shows_the_error_and_keeps_the_map(make_ui, tmp_path):
    ui, d = make_ui(SIZE)
    s, panel = ui.app.session, ui.app.panels["correspondence"]
    before = protocol.mapping(s)
    bad = tmp_path / "bad.map.json"
    bad.write_text('{"pairs": [["Hips", "Hips"], ')
    panel.load_map(bad)                       # read in the background, like the Load button
    ui.app.jobs.wait()
    d.frames(1)
    assert protocol.mapping(s) is before and panel.pairs == list(before.pairs)
    assert "bad.map.json" in ui.app.last_error
    other = tmp_path / "other.map.json"
    other.write_text('{"pairs": [["Foo", "Bar"], ["Baz", "Qux"]]}')
    assert not panel.load_map(other, background=False)
    assert "other skeletons" in ui.app.last_error
    assert protocol.mapping(s) is before
    d.frames(2)                                   # and the UI still draws


def test_dragging_a_link_in_the_graph_pairs_two_bones(make_ui):
    ui, d = make_ui(SIZE)
    s, panel = ui.app.session, ui.app.panels["correspondence"]
    d.click(*center(panel.rects["tab:graph"]))
    d.frames(4)                                  # the graph fits itself to the view at its third frame
    g = panel.graph
    a, b = g.pin_rects[("a", "Tail1")], g.pin_rects[("b", "Hips")]
    d.drag(*center(a), *center(b), steps=10)
    d.frames(2)                                  # the editor accepts the link the frame after the release
    assert ("Tail1", "Hips") in protocol.mapping(s).pairs
    # Deleting the link (what Delete on a selected link does) unpairs it, in one undo step.
    k = panel.pairs.index(("Tail1", "Hips"))
    assert g.unlink([k])
    assert ("Tail1", "Hips") not in protocol.mapping(s).pairs
    ui.app.undo()
    assert ("Tail1", "Hips") in protocol.mapping(s).pairs


def test_dragging_a_twist_slider_is_one_undo_step(make_ui):
    ui, d = make_ui(SIZE)
    s, panel = ui.app.session, ui.app.panels["alignment"]
    ui.app.bring_to_front.add("Alignment")
    d.frames(2)
    x, y, w, h = panel.rects["twist:LeftUpLeg"]
    t_mid = sum(s.window) / 2                                   # the twist shows while morphing
    pose0 = s.evaluate(t_mid).world.copy()
    d.drag(x + w / 2, y + h / 2, x + w * 0.8, y + h / 2, steps=5)
    deg = protocol.twists(s).get("LeftUpLeg", 0.0)
    assert deg > 20, ui.app.last_error                        # right of centre: a positive twist
    assert not np.allclose(s.evaluate(t_mid).world, pose0)     # the live pose follows
    assert ui.app.history.undo_label.startswith("twist LeftUpLeg")
    n = len(ui.app.history)
    ui.app.undo()
    assert protocol.twists(s).get("LeftUpLeg", 0.0) == 0.0 and len(ui.app.history) == n - 1
    assert np.allclose(s.evaluate(t_mid).world, pose0, atol=1e-9)


def test_a_bad_twist_is_refused(make_ui):
    ui, _ = make_ui()
    s = ui.app.session
    assert not ui.app.panels["alignment"].set_twist("NoSuchJoint", 10.0)
    assert "NoSuchJoint" in ui.app.last_error and "NoSuchJoint" not in protocol.twists(s)


def test_save_then_load_a_map_round_trips_pairs_and_twists(make_ui, tmp_path):
    ui, d = make_ui()
    s, panel = ui.app.session, ui.app.panels["correspondence"]
    ui.app.panels["alignment"].set_twist("LeftHand", 25.0)
    before = protocol.mapping(s)
    out = tmp_path / "mine.map.json"
    assert panel.save_map(out)
    ui.app.jobs.wait()
    assert out.exists()
    panel.edit_pairs("drop head", [p for p in panel.pairs if p[0] != "Head"])
    ui.app.panels["alignment"].set_twist("LeftHand", 0.0)
    panel.load_map(out)
    ui.app.jobs.wait()
    d.frames(1)
    m = protocol.mapping(s)
    assert m.pairs == before.pairs and m.twist == {"LeftHand": 25.0}
    ui.app.undo()                              # the load is one step
    assert ("Head", "Head") not in protocol.mapping(s).pairs
