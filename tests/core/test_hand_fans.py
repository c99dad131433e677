"""Palm bones against finger bones in a hand's fan (core/hand_fans.py, issue 10):
by geometry where it can tell, by the joint's name where it cannot."""
import json
import warnings
from functools import lru_cache

import numpy as np

from morphplayer.core.body_labels import label_body
from morphplayer.core.skeleton import Skeleton
from tests.conftest import data_file


def _figure(fan_start, spread, names=None):
    """A T-posed biped (Y up, facing +Z) whose wrists fan into four digits of
    four bones each.  ``fan_start``: where the digits start past the wrist,
    along the forearm, in forearm lengths (3 units); ``spread``: how far apart
    they start across the hand.  Joint names ``j0..`` unless ``names``."""
    par, off, ends, end_off = [], [], [], []

    def add(p, o):
        par.append(p)
        off.append(o)
        return len(par) - 1

    hips = add(-1, [0, 10, 0])
    for s in (1, -1):
        thigh = add(hips, [s, 0, 0])
        shin = add(thigh, [0, -5, 0])
        foot = add(shin, [0, -4.5, 0])
        ends.append(foot)
        end_off.append([0, -0.5, 1.0])
    chest = add(hips, [0, 3, 0])
    head = add(chest, [0, 1.5, 0])
    ends.append(head)
    end_off.append([0, 1, 0])
    for s in (1, -1):
        clav = add(chest, [s * 0.5, 0.5, 0])
        uarm = add(clav, [s * 1.0, 0, 0])
        farm = add(uarm, [s * 3.0, 0, 0])
        wrist = add(farm, [s * 3.0, 0, 0])
        for k in range(4):
            q = add(wrist, [s * 3.0 * fan_start, 0, spread * (k - 1.5)])
            for length in (0.5, 0.4, 0.3):  # three more bones: four in the digit
                q = add(q, [s * length, 0, 0])
            ends.append(q)
            end_off.append([s * 0.2, 0, 0])
    names = names or [f"j{i}" for i in range(len(par))]
    return Skeleton(names, par, np.array(off, float), None, ends, np.array(end_off, float)), wrist


def _fan(skel, wrist):
    return [c for c in range(skel.num_joints) if skel.parents[c] == wrist]


def test_a_fan_at_the_wrist_is_palm_one_a_palm_past_it_is_fingers():
    """Unnamed joints, geometry alone: digits of four bones starting at the
    wrist begin with a metacarpal (hand); the same digits starting 0.4 of a
    forearm past the wrist (its own bone spans the palm) are fingers."""
    skel, wrist = _figure(fan_start=0.05, spread=0.2)
    lab = label_body(skel).label
    assert lab[wrist] == "hand" and [lab[c] for c in _fan(skel, wrist)] == ["hand"] * 4
    skel, wrist = _figure(fan_start=0.4, spread=0.0)
    lab = label_body(skel).label
    assert lab[wrist] == "hand" and [lab[c] for c in _fan(skel, wrist)] == ["finger"] * 4


def test_a_name_decides_where_geometry_cannot():
    """Fan bones starting at the wrist: named as fingers (Index1, Thumb1) they
    are fingers, named palm or nothing they stay palm bones."""
    base, wrist = _figure(fan_start=0.05, spread=0.2)
    fan = _fan(base, wrist)
    for word, want in (("Index", "finger"), ("Palm", "hand"), ("Metacarpal", "hand")):
        names = list(base.names)
        for k, c in enumerate(fan):
            names[c] = f"{word}{k + 1}"
        skel, _ = _figure(fan_start=0.05, spread=0.2, names=names)
        lab = label_body(skel).label
        assert [lab[c] for c in fan] == [want] * 4, word


@lru_cache(maxsize=None)
def _corpus_file(name):
    doc = json.loads(data_file(f"corpus/labels/{name}.json").read_text())
    from morphplayer.io.load import load_motion
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = load_motion(data_file("corpus/" + doc["file"]))
    return doc["labels"], label_body(m.skeleton, m).as_dict()


def test_hands_of_four_conventions_as_the_corpus_labels_them():
    """MakeHuman's metacarpals and a mech's palm bones are hand; MHX's
    ``__Index1_L`` helpers past its palm-long ``Hand_L`` and an astronaut's
    first knuckles at the wrist are finger: every hand and finger joint as
    in the corpus' labels."""
    for name in ("makehuman_default_tpose", "makehuman_mhx_walk1", "quaternius_mech_stan",
                 "quaternius_astronaut"):
        truth, got = _corpus_file(name)
        digits = {n: lab for n, lab in truth.items() if lab.endswith(("_hand", "_finger"))}
        assert digits and {n: got[n] for n in digits} == digits, name
