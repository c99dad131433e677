"""Necks, heads, clavicles and spines read from geometry (core/body_labels.py,
issue 10): a clavicle in two bones, a head pivot on two joints at one place,
a ribcage joint behind the arm roots; on built figures (geometry alone) and on the corpus files that
showed each."""
import json
import warnings
from functools import lru_cache

import numpy as np

from morphplayer.core.body_labels import label_body
from morphplayer.core.skeleton import Skeleton
from tests.conftest import data_file


def _figure(shoulder_helper=None, head_pivot=False):
    """A T-posed biped (Y up, facing +Z), joint names ``j0..`` (no name cue).
    ``shoulder_helper``: a bone (offset) before each clavicle, mirrored;
    ``head_pivot``: the neck ends in a joint with a zero-length bone and the
    head sits on it.  Returns the skeleton and a dict of named joint indices."""
    par, off, ends, end_off, at = [], [], [], [], {}

    def add(p, o, name=None):
        par.append(p)
        off.append(o)
        if name:
            at[name] = len(par) - 1
        return len(par) - 1

    hips = add(-1, [0, 10, 0], "hips")
    for s in (1, -1):
        q = add(hips, [s, 0, 0])
        q = add(q, [0, -5, 0])
        q = add(q, [0, -4.5, 0])
        ends.append(q)
        end_off.append([0, -0.5, 1.0])
    chest = add(hips, [0, 3, 0], "chest")
    neck = add(chest, [0, 1.0, 0], "neck")
    q = neck
    if head_pivot:
        q = add(neck, [0, 0.5, 0], "pivot")
    head = add(q, [0, 0.5 if not head_pivot else 0.0, 0], "head")
    add(head, [0, 1.2, 0.1], "top")  # a bare leaf: the head's end
    for s, side in ((1, "L"), (-1, "R")):
        q = chest
        if shoulder_helper is not None:
            q = add(q, [s * shoulder_helper[0], shoulder_helper[1], shoulder_helper[2]], f"helper.{side}")
        q = add(q, [s * 0.3, 0.5, 0], f"clav1.{side}")
        q = add(q, [s * 0.5, 0, 0], f"clav2.{side}")
        q = add(q, [s * 0.5, 0, 0], f"uarm.{side}")
        q = add(q, [s * 3.0, 0, 0], f"farm.{side}")
        q = add(q, [s * 3.0, 0, 0], f"hand.{side}")
        ends.append(q)
        end_off.append([s * 0.8, 0, 0])
    names = [f"j{i}" for i in range(len(par))]
    return Skeleton(names, par, np.array(off, float), None, ends, np.array(end_off, float)), at


def test_a_clavicle_in_two_bones_and_a_helper_before_it():
    """Two bones running across the body before the upper arm are both
    clavicle; a bone before them pointing up (a helper) is not."""
    skel, at = _figure()
    bl = label_body(skel)
    assert [bl.label[at[f"clav{k}.L"]] for k in (1, 2)] == ["clavicle", "clavicle"]
    assert bl.label[at["uarm.L"]] == "upper_arm" and bl.label[at["farm.R"]] == "forearm"
    skel, at = _figure(shoulder_helper=(0.0, 0.4, 0.1))
    bl = label_body(skel)
    assert bl.label[at["helper.L"]].startswith("extra") and bl.label[at["clav2.L"]] == "clavicle"


def test_a_head_pivot_on_two_joints_at_one_place():
    """neck -> pivot -> head, the pivot's bone of zero length: the head starts
    at the pivot's place; the pivot and the head's bare end leaf are extras."""
    skel, at = _figure(head_pivot=True)
    lab = label_body(skel).label
    assert (lab[at["neck"]], lab[at["pivot"]], lab[at["head"]], lab[at["top"]]) == ("neck", "extra", "head", "extra")
    skel, at = _figure(head_pivot=False)  # no pivot: the bare leaf is the head, as before
    lab = label_body(skel).label
    assert (lab[at["neck"]], lab[at["head"]]) == ("neck", "neck") and lab[at["top"]] == "head"


@lru_cache(maxsize=None)
def _labels(name):
    doc = json.loads(data_file(f"corpus/labels/{name}.json").read_text())
    from morphplayer.io.load import load_motion
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = load_motion(data_file("corpus/" + doc["file"]))
    return doc["labels"], label_body(m.skeleton, m).as_dict()


_SPINE = {"spine_lower": "spine", "chest": "spine"}  # one class, as score_labels reads it


def test_corpus_files_as_labelled():
    """The joints that showed each rule, as the corpus labels them: Godot's
    robot (neck, headtracker, head, vent), MakeHuman's clavicle and
    shoulder01, a frog whose ribcage joint sits behind its arm roots."""
    for name, joints in (("godot_platformer_robot", ["neck", "headtracker", "head", "vent", "chest"]),
                         ("makehuman_default_tpose", ["clavicle.L", "shoulder01.L", "clavicle.R", "shoulder01.R"]),
                         ("quaternius_frog", ["Body", "Shoulders", "Neck", "Head"])):
        truth, got = _labels(name)
        assert {j: got[j] for j in joints} == {j: _SPINE.get(truth[j], truth[j]) for j in joints}, name
