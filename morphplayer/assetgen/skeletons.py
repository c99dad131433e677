"""The built-in characters' skeletons: a human (CMU layout) and a dog.

Both are in metres, Y up, facing +Z, the character's left on +X, standing on
``y = 0`` in a rest pose with identity rest rotations (BVH-style), so a
joint's rest world frame is the world frame and bone directions are offsets.

- The human has CMU's 31 joints, names and depth-first order (as in CMU's
  ``02_01.bvh``) so CMU clips map onto it by name; rest pose is CMU's T-pose
  (arms along +-X, palms down, thumbs forward).  Unlike CMU, no offset is
  zero: every bone has a direction, which alignment and skin weights need.
- The dog is about 0.6 m at the withers, body along +Z.

Leg bones from the hip/shoulder joint down have no X component, so each leg
moves in a sagittal plane with X as its hinge axis (gait.py relies on this).
Toe/paw end sites lie on the sole (``y = 0`` at rest): a planted foot's end
site is where it touches the ground.
"""
from __future__ import annotations

import numpy as np

from ..core.skeleton import Skeleton

__all__ = ["human_skeleton", "dog_skeleton", "flatten_spec", "CMU_NAMES", "Leg", "HUMAN_LEGS", "DOG_LEGS",
           "DOG_TO_HUMAN_PAIRS"]

# A joint: (name, offset, children, end_site_offset or None).


def _leg_h(side: str, s: float):
    L = "Left" if side == "L" else "Right"
    return (f"{side}HipJoint", (s * 0.04, -0.03, 0.0), [
        (f"{L}UpLeg", (s * 0.05, -0.05, 0.0), [
            (f"{L}Leg", (0.0, -0.42, 0.0), [
                (f"{L}Foot", (0.0, -0.40, 0.0), [
                    (f"{L}ToeBase", (0.0, -0.055, 0.13), [], (0.0, -0.025, 0.065)),
                ], None),
            ], None),
        ], None),
    ], None)


def _arm_h(side: str, s: float):
    L = "Left" if side == "L" else "Right"
    return (f"{L}Shoulder", (s * 0.02, 0.17, 0.0), [
        (f"{L}Arm", (s * 0.15, 0.02, -0.01), [
            (f"{L}ForeArm", (s * 0.28, 0.0, 0.0), [
                (f"{L}Hand", (s * 0.25, 0.0, 0.0), [
                    (f"{L}FingerBase", (s * 0.08, 0.0, 0.0), [
                        (f"{L}HandIndex1", (s * 0.035, 0.0, 0.0), [], (s * 0.05, 0.0, 0.0)),
                    ], None),
                    (f"{side}Thumb", (s * 0.02, -0.01, 0.03), [], (s * 0.025, 0.0, 0.035)),
                ], None),
            ], None),
        ], None),
    ], None)


_HUMAN = ("Hips", (0.0, 0.98, 0.0), [
    _leg_h("L", 1.0),
    _leg_h("R", -1.0),
    ("LowerBack", (0.0, 0.03, -0.01), [
        ("Spine", (0.0, 0.12, 0.0), [
            ("Spine1", (0.0, 0.13, 0.01), [
                ("Neck", (0.0, 0.22, -0.01), [
                    ("Neck1", (0.0, 0.05, 0.005), [
                        ("Head", (0.0, 0.06, 0.01), [], (0.0, 0.15, 0.0)),
                    ], None),
                ], None),
                _arm_h("L", 1.0),
                _arm_h("R", -1.0),
            ], None),
        ], None),
    ], None),
], None)


def _front_d(side: str, s: float):
    p = f"Front{side}"
    return (f"{p}Shoulder", (s * 0.07, -0.01, 0.02), [          # top of the scapula
        (f"{p}Upper", (0.0, -0.13, 0.07), [                       # shoulder joint
            (f"{p}Lower", (0.0, -0.13, -0.08), [                  # elbow
                (f"{p}Wrist", (0.0, -0.20, 0.03), [               # carpus
                    (f"{p}Paw", (0.0, -0.06, 0.02), [], (0.0, -0.03, 0.05)),
                ], None),
            ], None),
        ], None),
    ], None)


def _hind_d(side: str, s: float):
    p = f"Hind{side}"
    return (f"{p}Upper", (s * 0.075, -0.04, -0.03), [             # hip joint
        (f"{p}Lower", (0.0, -0.15, 0.09), [                       # stifle
            (f"{p}Ankle", (0.0, -0.16, -0.11), [                  # hock
                (f"{p}Paw", (0.0, -0.16, 0.02), [], (0.0, -0.03, 0.05)),
            ], None),
        ], None),
    ], None)


def _tail():
    offs = [(0.0, 0.02, -0.10), (0.0, -0.01, -0.075), (0.0, -0.02, -0.07),
            (0.0, -0.025, -0.065), (0.0, -0.03, -0.06)]
    node = ("Tail5", offs[4], [], (0.0, -0.03, -0.05))
    for k in range(3, -1, -1):
        node = (f"Tail{k + 1}", offs[k], [node], None)
    return node


_DOG = ("Hips", (0.0, 0.54, -0.26), [
    ("Spine", (0.0, 0.015, 0.15), [
        ("Spine1", (0.0, 0.01, 0.15), [
            ("Chest", (0.0, -0.005, 0.14), [
                ("Neck", (0.0, 0.04, 0.12), [
                    ("Head", (0.0, 0.15, 0.10), [
                        ("Nose", (0.0, -0.03, 0.12), [], (0.0, -0.01, 0.08)),
                        ("Jaw", (0.0, -0.07, 0.03), [], (0.0, -0.005, 0.12)),
                    ], None),
                ], None),
                _front_d("Left", 1.0),
                _front_d("Right", -1.0),
            ], None),
        ], None),
    ], None),
    _hind_d("Left", 1.0),
    _hind_d("Right", -1.0),
    _tail(),
], None)


def flatten_spec(spec, unit: str = "m") -> Skeleton:
    """Nested spec -> Skeleton in depth-first pre-order (children in listed order),
    the order a BVH file of it lists joints, so a written file reads back the same."""
    names, parents, offsets, end_parents, end_offsets = [], [], [], [], []
    stack = [(spec, -1)]
    while stack:
        (name, off, kids, end), parent = stack.pop()
        j = len(names)
        names.append(name)
        parents.append(parent)
        offsets.append(off)
        if end is not None:
            end_parents.append(j)
            end_offsets.append(end)
        stack.extend((k, j) for k in reversed(kids))
    return Skeleton(tuple(names), np.array(parents), np.array(offsets, float), None,
                    np.array(end_parents, np.int64), np.array(end_offsets, float).reshape(-1, 3),
                    None, unit, 1.0)


def human_skeleton() -> Skeleton:
    """The built-in human: CMU's 31 joints in CMU order, metres, T-pose, ~1.75 m."""
    return flatten_spec(_HUMAN)


def dog_skeleton() -> Skeleton:
    """The built-in dog: 30 joints, metres, ~0.6 m at the withers, facing +Z."""
    return flatten_spec(_DOG)


CMU_NAMES = (
    "Hips", "LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase",
    "RHipJoint", "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase",
    "LowerBack", "Spine", "Spine1", "Neck", "Neck1", "Head",
    "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "LeftFingerBase", "LeftHandIndex1", "LThumb",
    "RightShoulder", "RightArm", "RightForeArm", "RightHand", "RightFingerBase", "RightHandIndex1", "RThumb",
)


class Leg:
    """One leg for the gait planner: four joint names from the hip/shoulder down.

    ``upper`` (hip/shoulder joint) -> ``lower`` (knee/elbow) -> ``ankle``
    (ankle/hock/carpus) -> ``ball`` (toe base/paw), whose end site touches the
    ground.  ``bend`` is +1 where the middle joint points forward (knees,
    stifles) and -1 where it points back (a dog's elbows).
    """

    def __init__(self, upper, lower, ankle, ball, bend):
        self.upper, self.lower, self.ankle, self.ball, self.bend = upper, lower, ankle, ball, bend
        self.names = (upper, lower, ankle, ball)


HUMAN_LEGS = {
    "L": Leg("LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", +1),
    "R": Leg("RightUpLeg", "RightLeg", "RightFoot", "RightToeBase", +1),
}

DOG_LEGS = {
    "LH": Leg("HindLeftUpper", "HindLeftLower", "HindLeftAnkle", "HindLeftPaw", +1),
    "LF": Leg("FrontLeftUpper", "FrontLeftLower", "FrontLeftWrist", "FrontLeftPaw", -1),
    "RH": Leg("HindRightUpper", "HindRightLower", "HindRightAnkle", "HindRightPaw", +1),
    "RF": Leg("FrontRightUpper", "FrontRightLower", "FrontRightWrist", "FrontRightPaw", -1),
}

# Dog -> human correspondence (DESIGN.md mapping pairs): hind legs to legs,
# front legs to arms (paw digits to the finger base), spine chain to spine
# chain, neck/head to neck/head.  Unmapped: the tail, nose and jaw; the
# human's hip-side joints, Neck1, index fingers and thumbs.
DOG_TO_HUMAN_PAIRS = [
    ["Hips", "Hips"],
    ["Spine", "LowerBack"], ["Spine1", "Spine"], ["Chest", "Spine1"],
    ["Neck", "Neck"], ["Head", "Head"],
] + [
    [f"Hind{S}{d}", f"{S}{h}"] for S in ("Left", "Right")
    for d, h in (("Upper", "UpLeg"), ("Lower", "Leg"), ("Ankle", "Foot"), ("Paw", "ToeBase"))
] + [
    [f"Front{S}{d}", f"{S}{h}"] for S in ("Left", "Right")
    for d, h in (("Shoulder", "Shoulder"), ("Upper", "Arm"), ("Lower", "ForeArm"),
                 ("Wrist", "Hand"), ("Paw", "FingerBase"))
]
