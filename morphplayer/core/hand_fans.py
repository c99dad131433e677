"""Which bones of a hand's fan are palm (``hand``) and which are fingers.

A hand often ends in a *fan*: several bones starting at one joint, one a
digit.  :mod:`.body_labels` labels a fan's first bones ``hand`` where they
could be metacarpals: a digit of four bones from the wrist (a metacarpal and
three phalanges, :func:`.body_labels` ``_metacarpals``), or, where the arm
has no wrist joint, the bones fanning out of the forearm's end (a mech's
palm bones).  The same structure is also drawn with no palm bones at all:

- a wrist whose own bone spans the palm (MHX's ``Hand_L``, then its
  ``__Index1_L`` helpers at the knuckles): a metacarpal starts at the wrist
  (the carpals are short: a tenth of the forearm), so a fan whose bones
  start a quarter of the forearm or more past the wrist starts at the
  knuckles and is finger;
- a forearm fanning straight into the fingers (an astronaut's ``Index1.L``
  at the wrist): geometry cannot tell these from palm bones (both start at
  the wrist and end at the knuckles), so the joint's name decides when it
  names a finger (``index``, ``thumb``, ``finger``; ``palm`` and
  ``metacarpal`` name the hand).

:func:`finger_fans` relabels those fan bones, and their digits below stay
``finger``.  Positions are world rest positions (:class:`.body_structure.BodyStructure`).
numpy only.
"""
from __future__ import annotations

import numpy as np

__all__ = ["finger_fans", "CARPAL_SHARE"]

# Where a metacarpal may start past the wrist, in forearm lengths: between the
# carpals (~0.1 of a forearm) and a whole palm (~0.4).
CARPAL_SHARE = 0.25
_FINGER_CONCEPTS = ("finger", "thumb")


def _names_finger(name) -> bool:
    """Does the parsed name (:class:`.naming.JointName`) name a finger?"""
    c = name.concept
    return c is not None and c.split(".")[0] in _FINGER_CONCEPTS


def _forearm_length(st, label, h) -> float:
    """From the first forearm joint above ``h`` to ``h`` (twist bones inside)."""
    q, top = int(st.parents[h]), None
    while q >= 0 and label[q] in ("forearm", "twist"):
        if label[q] == "forearm":
            top = q
        q = int(st.parents[q])
    return float(np.linalg.norm(st.P[h] - st.P[top])) if top is not None else 0.0


def finger_fans(st, label, parsed) -> None:
    """Relabel, in place, fan bones labelled ``hand`` that are fingers (module
    doc).  ``st``: the :class:`.body_structure.BodyStructure`; ``label``: the
    per-joint labels so far (``(J,)`` list); ``parsed``: the parsed names."""
    P = st.P
    tol = 1e-3 * st.size
    hands = [j for j in range(len(label)) if label[j] == "hand" and st.parents[j] >= 0]
    fingers = []  # decided on the labels as they came, then applied
    for j in hands:
        p = int(st.parents[j])
        if label[p] == "hand":
            # A bone of the wrist's fan: past the carpals, or named a finger.
            fore = _forearm_length(st, label, p)
            start = float(np.linalg.norm(P[j] - P[p]))
            if (fore > 0 and start >= CARPAL_SHARE * fore) or _names_finger(parsed[j]):
                fingers.append(j)
        elif label[p] == "forearm":
            # No wrist joint: a fan out of the forearm's end, when it is one (a
            # sibling labelled hand at the same place) and its name says finger.
            fan = [c for c in st.children[p] if label[c] == "hand" and np.linalg.norm(P[c] - P[j]) < tol]
            if len(fan) > 1 and _names_finger(parsed[j]):
                fingers.append(j)
    for j in fingers:
        _to_finger(st, label, j)


def _to_finger(st, label, j):
    label[j] = "finger"
    for d in st.subtree(j):
        if label[d] == "hand":
            label[d] = "finger"
