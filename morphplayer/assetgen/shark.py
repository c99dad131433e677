"""The built-in shark: its skeleton and its looping swim.

Conventions as the other characters (``skeletons.py``): metres, Y up, facing
+Z, its left on +X, identity rest rotations, so bone directions are offsets.
The shark is about 2.2 m from snout to tail fork and swims ``SHARK_DEPTH``
above the floor (its mesh is not cut by a floor).

Skeleton (17 joints): ``Hips`` (root, the body's widest point) carries the
front chain ``Spine`` -> ``Spine1`` (chest, where the pectoral fins hang) ->
``Head`` (snout ``Nose``, lower ``Jaw``), the ``Dorsal`` fin on ``Spine``,
and the tail chain ``Tail1`` .. ``Tail4`` (caudal peduncle) ending in the two
lobes of the caudal fin, ``CaudalUpper`` and ``CaudalLower``.

Swim (carangiform, after Videler's description of fish swimming): a lateral
travelling wave ``x(u, c) = A(u) sin(2 pi (c - WAVES u))`` down the body
(``u`` = 0 at the snout, 1 at the tail fork; ``c`` the cycle fraction),
amplitude growing from ``A_HEAD`` at the snout to ``A_TAIL`` at the fork.
Each joint of the midline chain turns (about Y) to the heading of the wave's
midline at that joint, so the bones lie along the curve; the root follows the
wave's lateral offset at the hips and moves forward at ``SHARK_SPEED``.  The
pectoral fins scull (a pitch and a small sweep, a quarter cycle apart, as a
paddle feathers), the dorsal fin and the caudal lobes lag the body a little,
the jaw breathes.  Everything periodic uses the wrapped phase, so frame ``i``
and frame ``i + N`` have the same pose (the clip loops with the root
advanced by one cycle's travel).
"""
from __future__ import annotations

import numpy as np

from ..core.motion import Motion
from ..core.quat import qidentity, qmul
from ..core.skeleton import Skeleton
from .gait import rot_x, rot_y, rot_z
from .skeletons import flatten_spec

__all__ = ["shark_skeleton", "shark_swim", "SHARK_PERIOD", "SHARK_SPEED", "SHARK_FPS", "SHARK_CYCLES",
           "SHARK_DEPTH", "MIDLINE", "SHARK_TO_HUMAN_PAIRS", "HUMAN_TO_SHARK_PAIRS"]

SHARK_DEPTH = 0.6    # m: height of the body's axis above the floor
SHARK_PERIOD = 1.0   # s per tail beat
SHARK_SPEED = 1.1    # m/s, about half a body length per beat
SHARK_FPS = 30.0
SHARK_CYCLES = 4     # 4.0 s
A_HEAD = 0.025       # m: lateral amplitude at the snout (the head's recoil yaw)
A_TAIL = 0.22        # m: at the tail fork (about 0.1 body length, as in real fish)
WAVES = 0.85         # body wavelengths between snout and tail fork

# The midline, snout to tail: joints whose heading follows the wave.
MIDLINE = ("Head", "Spine1", "Spine", "Hips", "Tail1", "Tail2", "Tail3", "Tail4")


def _fin(side: str, s: float):
    return (f"{side}Pectoral", (s * 0.11, -0.09, 0.02), [
        (f"{side}PectoralTip", (s * 0.20, -0.07, -0.10), [], (s * 0.13, -0.04, -0.12)),
    ], None)


_SHARK = ("Hips", (0.0, SHARK_DEPTH, 0.0), [
    ("Spine", (0.0, 0.01, 0.28), [
        ("Spine1", (0.0, 0.0, 0.24), [
            ("Head", (0.0, -0.01, 0.22), [
                ("Nose", (0.0, 0.01, 0.16), [], (0.0, -0.02, 0.12)),
                ("Jaw", (0.0, -0.07, 0.03), [], (0.0, 0.0, 0.17)),
            ], None),
            _fin("Left", 1.0),
            _fin("Right", -1.0),
        ], None),
        ("Dorsal", (0.0, 0.16, -0.06), [], (0.0, 0.26, -0.20)),
    ], None),
    ("Tail1", (0.0, 0.0, -0.26), [
        ("Tail2", (0.0, 0.01, -0.24), [
            ("Tail3", (0.0, 0.01, -0.22), [
                ("Tail4", (0.0, 0.01, -0.18), [
                    ("CaudalUpper", (0.0, 0.03, -0.06), [], (0.0, 0.30, -0.26)),
                    ("CaudalLower", (0.0, -0.03, -0.06), [], (0.0, -0.19, -0.15)),
                ], None),
            ], None),
        ], None),
    ], None),
], None)


def shark_skeleton() -> Skeleton:
    """The built-in shark: 17 joints, metres, ~2.2 m long, facing +Z."""
    return flatten_spec(_SHARK)


def _midline_rest(skel: Skeleton):
    """Rest positions of the midline polyline, snout end site first, tail fork
    last ``(M + 2, 3)``, and each point's body fraction ``u (M + 2,)``."""
    _, wp = skel.rest_world()
    ends = skel.rest_end_positions()
    nose = ends[int(np.nonzero(skel.end_parents == skel.joint("Nose"))[0][0])]
    cu, cl = (ends[int(np.nonzero(skel.end_parents == skel.joint(n))[0][0])] for n in ("CaudalUpper", "CaudalLower"))
    fork = wp[skel.joint("Tail4")] + np.array([0.0, 0.0, 0.5 * (cu[2] + cl[2]) - wp[skel.joint("Tail4"), 2]])
    pts = np.vstack([nose] + [wp[skel.joint(n)] for n in MIDLINE] + [fork])
    z = pts[:, 2]
    return pts, (z[0] - z) / (z[0] - z[-1])


def shark_swim(skel: Skeleton, fps: float = SHARK_FPS, cycles: int = SHARK_CYCLES, name: str = "Swim") -> Motion:
    """The shark's looping swim (module docstring): ``cycles`` tail beats."""
    N = int(round(SHARK_PERIOD * fps))
    if abs(N - SHARK_PERIOD * fps) > 1e-9:
        raise ValueError(f"period {SHARK_PERIOD} s is not a whole number of frames at {fps} fps")
    F = cycles * N + 1
    i = np.arange(F)
    c = (i % N) / N                       # wrapped phase: exact loops
    two_pi = 2.0 * np.pi
    j = skel.joint
    pts, u = _midline_rest(skel)
    amp = A_HEAD + (A_TAIL - A_HEAD) * u ** 2.2              # (P,): small at the head, large at the tail
    lateral = amp[None, :] * np.sin(two_pi * (c[:, None] - WAVES * u[None, :]))   # (F, P)
    # Heading of the midline at each point, from the wave's slope dx/dz in the
    # body's frame (z decreases towards the tail): central differences of the
    # polyline, one-sided at the ends; world yaw of a joint = its local yaw's
    # sum down the chain from the root, so locals are differences.
    P = len(u)
    z = pts[:, 2]
    k0 = np.clip(np.arange(P) - 1, 0, P - 1)
    k1 = np.clip(np.arange(P) + 1, 0, P - 1)
    slope = (lateral[:, k0] - lateral[:, k1]) / (z[k0] - z[k1])[None, :]       # dx/dz, (F, P)
    yaw = np.arctan(slope)                                  # (F, P) heading of the midline, +Z is 0
    yaw_of = {n: yaw[:, 1 + m] for m, n in enumerate(MIDLINE)}

    local = qidentity((F, skel.num_joints))
    local[:, j("Hips")] = rot_y(np.degrees(yaw_of["Hips"]))
    for chain in (("Hips", "Spine", "Spine1", "Head"), ("Hips", "Tail1", "Tail2", "Tail3", "Tail4")):
        for parent, child in zip(chain[:-1], chain[1:]):
            local[:, j(child)] = rot_y(np.degrees(yaw_of[child] - yaw_of[parent]))
    # Fins and jaw (degrees): small, phase-shifted motions on top of the body's.
    lag = np.sin(two_pi * (c - WAVES - 0.15))              # the caudal lobes trail the fork
    for n in ("CaudalUpper", "CaudalLower"):
        local[:, j(n)] = rot_y(-14.0 * lag)
    local[:, j("Dorsal")] = rot_y(-6.0 * np.sin(two_pi * (c - 0.35)))
    local[:, j("Jaw")] = rot_x(4.0 + 3.0 * (0.5 - 0.5 * np.cos(two_pi * c)))   # opens a little once a beat
    for side, s in (("Left", 1.0), ("Right", -1.0)):
        scull = np.sin(two_pi * c + (0.0 if s > 0 else np.pi))   # the two fins alternate
        feather = np.cos(two_pi * c + (0.0 if s > 0 else np.pi))
        local[:, j(f"{side}Pectoral")] = qmul(rot_z(s * 12.0 * scull), rot_y(s * 8.0 * feather))
        local[:, j(f"{side}PectoralTip")] = rot_z(s * 8.0 * np.sin(two_pi * c - 0.8 + (0.0 if s > 0 else np.pi)))
    # Root: forward at constant speed, sideways with the wave at the hips.
    _, rest_wp = skel.rest_world()
    rp = np.empty((F, 3))
    rp[:, 0] = lateral[:, 1 + MIDLINE.index("Hips")]
    rp[:, 1] = rest_wp[0, 1]
    rp[:, 2] = rest_wp[0, 2] + SHARK_SPEED * SHARK_PERIOD * (i / N)
    local = np.round(local, 12)          # output bytes independent of last-bit noise
    rp = np.round(rp, 9)
    return Motion(skel, fps, local, rp, None, name)


# Shark -> human (the paper's many-to-one case, read the other way round):
# the tail chain drives both legs, the pectoral fins the arms, the body's
# front chain the spine, the head the head.  Each tail joint is listed twice,
# once per leg: one source joint driving several target joints.
SHARK_TO_HUMAN_PAIRS = [
    ["Hips", "Hips"],
    ["Spine", "Spine"], ["Spine1", "Spine1"], ["Head", "Head"],
] + [
    [t, f"{S}{h}"] for t, h in (("Tail1", "UpLeg"), ("Tail2", "Leg"), ("Tail3", "Foot"), ("Tail4", "ToeBase"))
    for S in ("Left", "Right")
] + [
    [f"{S}Pectoral", f"{S}Arm"] for S in ("Left", "Right")
] + [
    [f"{S}PectoralTip", f"{S}ForeArm"] for S in ("Left", "Right")
]

# Human -> shark: the same correspondence read the other way, two legs onto
# one tail (several source joints share one target: their candidates average).
HUMAN_TO_SHARK_PAIRS = [[b, a] for a, b in SHARK_TO_HUMAN_PAIRS]
