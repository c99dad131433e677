"""Procedural walk cycles for the built-in characters.

A walk is planned, not keyframed: the root moves forward at a constant speed
``v`` (plus a small periodic bob and sway), every foot follows a planned
trajectory, and each leg is solved with analytic two-bone IK (``ik.py``).

Per leg and per cycle of period ``T`` (cycle fraction ``phi`` after the
foot lands, ``phase`` = cycle fraction at which it lands):

- stance (``phi < duty``): the ball (toe base / paw joint) and the toe
  segment are fixed in world space, the toe flat, so the end site does not
  move; the foot segment (ankle -> ball) rolls over the ball from
  ``theta_land`` to ``theta_off`` (after holding for the first ``flat`` of
  stance: a human's foot-flat phase), which is what lets a leg of fixed
  length reach through a long stance;
- swing: the ball moves to the next footprint, one stride ahead, with a
  smooth (C1) start and stop and a lift, while the foot pitch returns.

Footprints are one stride (``v * T``) apart, centred under the leg's rest
position at mid-stance, so every quantity is periodic in the frame index:
frame ``i`` is at cycle ``i / N`` (``N`` frames per cycle), the last frame
of ``cycles`` cycles repeats the first pose with the root advanced by
``cycles`` strides, and ``Motion.sample(mode="loop")`` is seamless apart
from that advance.  The root's height follows the legs: per frame the highest
at which every ankle target lies within ``reach`` of full extension, smoothed
over the cycle (a compass gait's bob: high at mid-stance, low in double
support), so stance legs are nearly straight, as in a real walk.

Angles are in degrees in the tables; pitch is a rotation about +X (which,
for a bone pointing down, swings its tip backwards, -Z).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.fk import fk
from ..core.motion import Motion
from ..core.skeleton import Skeleton
from ..core.quat import qconj, qidentity, qmul, qrot
from .ik import frame_rotation, two_bone_ik
from .skeletons import DOG_LEGS, HUMAN_LEGS, Leg

__all__ = ["LegGait", "WalkPlan", "plan_walk", "human_walk", "dog_walk", "rot_x", "rot_y", "rot_z"]

X = np.array([1.0, 0.0, 0.0])
Y = np.array([0.0, 1.0, 0.0])
Z = np.array([0.0, 0.0, 1.0])


def _axis_rot(axis: int, deg) -> np.ndarray:
    """Rotations ``(..., 4)`` wxyz by ``deg (...)`` degrees about a coordinate axis.

    (Not ``quat.qfrom_axis_angle``, which mis-broadcasts one axis
    against a scalar or 1-D angle.)
    """
    half = 0.5 * np.radians(np.asarray(deg, dtype=np.float64))
    q = np.zeros(half.shape + (4,))
    q[..., 0] = np.cos(half)
    q[..., 1 + axis] = np.sin(half)
    return q


def rot_x(deg):
    return _axis_rot(0, deg)


def rot_y(deg):
    return _axis_rot(1, deg)


def rot_z(deg):
    return _axis_rot(2, deg)


def _smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _smootherstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * x * (x * (6.0 * x - 15.0) + 10.0)


@dataclass(frozen=True)
class LegGait:
    """How one leg steps (see module docstring); angles in degrees."""
    leg: Leg
    phase: float            # cycle fraction at which the foot lands
    duty: float             # stance fraction of the cycle
    lift: float             # ball lift at mid-swing, metres
    theta_land: float = 0.0
    theta_off: float = 30.0
    flat: float = 0.0       # part of stance held at theta_land before rolling
    swing_flex: float = 0.0  # extra foot pitch at mid-swing
    toe_follow: float = 0.0  # share of the foot pitch the toe takes at mid-swing
    dz: float = 0.0         # footprint shift along +Z from the rest position
    dx: float = 0.0         # footprint shift along +X (step width)


@dataclass
class WalkPlan:
    """A solved walk: the motion and what was planned, for tests and tools."""
    motion: Motion
    stance: dict            # leg key -> (F,) bool, planned stance frames
    ball: dict              # leg key -> (F, 3) planned ball positions
    stride: float
    period: float
    speed: float
    root_height: float       # mean root height
    reached: bool


def _foot_plan(g: LegGait, c: np.ndarray, ball_rest: np.ndarray, root_rest: np.ndarray,
               z0: float, stride: float):
    """Ball positions (F,3), foot pitch (F,), toe pitch (F,) degrees, stance (F,)."""
    u = c - g.phase
    k = np.floor(u)
    phi = u - k
    stance = phi < g.duty
    # Footprint of cycle k: under the leg's rest position at mid-stance.
    t_mid = k + g.phase + 0.5 * g.duty
    foot_z = z0 + stride * t_mid + (ball_rest[2] - root_rest[2]) + g.dz
    s = np.where(stance, 0.0, (phi - g.duty) / (1.0 - g.duty))
    ball = np.empty(c.shape + (3,))
    ball[:, 0] = ball_rest[0] + g.dx
    ball[:, 1] = ball_rest[1] + g.lift * 16.0 * s * s * (1.0 - s) ** 2
    ball[:, 2] = foot_z + stride * _smootherstep(s)
    roll = _smoothstep((phi / g.duty - g.flat) / max(1.0 - g.flat, 1e-9))
    th_st = g.theta_land + (g.theta_off - g.theta_land) * roll
    bump = np.sin(np.pi * s) ** 2
    th_sw = g.theta_off + (g.theta_land - g.theta_off) * _smootherstep(s) + g.swing_flex * bump
    theta = np.where(stance, th_st, th_sw)
    toe = np.where(stance, 0.0, g.toe_follow * theta * bump)
    return ball, theta, toe, stance


def plan_walk(skel: Skeleton, gaits: dict, upper_body, *, period: float, speed: float,
              fps: float, cycles: int, sway, reach: float, harmonics: int = 4,
              rest_bob_cap: float = 0.0, name: str = "Walk") -> WalkPlan:
    """Solve a walk for ``skel`` (identity rest rotations, legs as in skeletons.py).

    gaits: ``{key: LegGait}``; upper_body: ``f(c (F,), local_rot (F,J,4))``
    that writes the rotations of the non-leg joints for cycle fractions ``c``
    (periodic in ``c`` with period 1); sway: ``f(c) -> (F,)`` lateral root
    offset; reach: largest allowed hip-to-ankle distance as a fraction of the
    two bones' length; harmonics: how many harmonics of the cycle the root's
    height keeps; rest_bob_cap: how far above its rest height the root may go.
    """
    N = int(round(period * fps))
    if abs(N - period * fps) > 1e-9:
        raise ValueError(f"period {period} s is not a whole number of frames at {fps} fps")
    F = cycles * N + 1
    i = np.arange(F)
    c_unwrapped = i / N
    c = (i % N) / N                 # periodic parts use the wrapped phase: exact loops
    stride = speed * period
    _, rest_wp = skel.rest_world()
    root_rest = rest_wp[0]
    z0 = float(root_rest[2])

    local = qidentity((F, skel.num_joints))
    upper_body(c, local)
    legs = {}
    for key, g in gaits.items():
        ids = [skel.joint(n) for n in g.leg.names]
        ball, theta, toe, stance = _foot_plan(g, c_unwrapped, rest_wp[ids[3]], root_rest, z0, stride)
        legs[key] = (g, ids, ball, theta, toe, stance)

    # Root height: per frame, the highest root at which every leg reaches its
    # ankle target within ``reach`` (hip positions move rigidly with the root's
    # height, so this is closed-form), capped at the rest height; then
    # low-passed over the cycle and lowered by its worst overshoot, so the
    # root bobs as a compass gait does (high at mid-stance, low in double
    # support) and every target is reachable.
    rp = np.empty((F, 3))
    rp[:, 0] = root_rest[0] + sway(c)
    rp[:, 1] = 0.0
    rp[:, 2] = z0 + stride * c_unwrapped
    wr, wp = fk(skel, local, rp)
    allow = np.full(F, float(root_rest[1]) + rest_bob_cap)
    targets = {}
    for key, (g, (u, l, a, b), ball, theta, toe, stance) in legs.items():
        l1 = np.linalg.norm(skel.offsets[l])
        l2 = np.linalg.norm(skel.offsets[a])
        foot_w = rot_x(theta)                      # (F,4) world rotation of the ankle
        ankle = ball - _qrot(foot_w, skel.offsets[b])
        horiz2 = np.sum((ankle - wp[:, u])[:, [0, 2]] ** 2, axis=1)
        R = reach * (l1 + l2)
        if np.any(horiz2 >= R * R):
            raise ValueError(f"leg {key}: stride too long for the leg (horizontal reach exceeded)")
        allow = np.minimum(allow, ankle[:, 1] - wp[:, u, 1] + np.sqrt(R * R - horiz2))
        targets[key] = (l1, l2, foot_w, rot_x(toe), ankle)
    cyc = allow[:N]
    spec = np.fft.rfft(cyc)
    spec[harmonics + 1:] = 0.0
    smooth = np.fft.irfft(spec, n=N)
    smooth -= max(0.0, float(np.max(smooth - cyc))) + 1e-4
    h_curve = np.round(smooth[i % N], 9)      # rounded: output bytes independent of FFT noise
    rp[:, 1] = h_curve
    wr, wp = fk(skel, local, rp)
    ok = True
    for key, (g, (u, l, a, b), ball, theta, toe, stance) in legs.items():
        l1, l2, foot_w, toe_w, ankle = targets[key]
        U = wp[:, u]
        knee, hinge, reached = two_bone_ik(U, ankle, l1, l2, X, g.leg.bend, reach=1.0)
        ok &= bool(reached.all())
        up_w = frame_rotation(skel.offsets[l], X, knee - U, hinge)
        lo_w = frame_rotation(skel.offsets[a], X, ankle - knee, hinge)
        local[:, u] = qmul(qconj(wr[:, skel.parents[u]]), up_w)
        local[:, l] = qmul(qconj(up_w), lo_w)
        local[:, a] = qmul(qconj(lo_w), foot_w)
        local[:, b] = qmul(qconj(foot_w), toe_w)
    h = float(h_curve.mean())
    motion = Motion(skel, fps, local, rp, None, name)
    return WalkPlan(motion, {k: v[5] for k, v in legs.items()}, {k: v[2] for k, v in legs.items()},
                    stride, period, speed, h, ok)


def _qrot(q, v):
    return qrot(q, np.broadcast_to(v, q.shape[:-1] + (3,)))


# --------------------------------------------------------------------- human
HUMAN_PERIOD = 1.1   # s per cycle (two steps)
HUMAN_SPEED = 1.0    # m/s: a relaxed walk, stride 1.1 m
HUMAN_FPS = 30.0
HUMAN_CYCLES = 4     # 4.4 s


def _human_upper(skel: Skeleton):
    j = skel.joint
    two_pi = 2.0 * np.pi

    def upper(c, local):
        cyc = np.cos(two_pi * c)               # +1 when the left foot lands
        obl = np.cos(two_pi * (c - 0.31))      # +1 at left mid-stance
        local[:, j("Hips")] = qmul(rot_y(-5.0 * cyc), rot_z(3.0 * obl))
        local[:, j("LowerBack")] = qmul(rot_y(3.0 * cyc), rot_z(-1.5 * obl))
        local[:, j("Spine")] = qmul(rot_x(3.0), qmul(rot_y(3.0 * cyc), rot_z(-1.5 * obl)))
        local[:, j("Spine1")] = rot_y(3.0 * cyc)
        local[:, j("Neck")] = rot_y(-2.0 * cyc)
        local[:, j("Head")] = qmul(rot_x(-3.0), rot_y(-2.0 * cyc))
        # Arms hang from the T-pose and swing opposite to the legs: the left
        # arm is back (pitch > 0) when the left foot lands.
        for side, s in (("Left", 1.0), ("Right", -1.0)):
            swing = 16.0 * s * cyc
            fwd = -s * cyc                      # +1 when this arm is forward
            local[:, j(f"{side}Shoulder")] = rot_z(-s * 4.0)
            local[:, j(f"{side}Arm")] = qmul(rot_x(swing + 2.0), rot_z(-s * 80.0))
            local[:, j(f"{side}ForeArm")] = rot_y(-s * (22.0 + 10.0 * fwd))
            local[:, j(f"{side}Hand")] = rot_z(-s * 6.0)
            local[:, j(f"{side}FingerBase")] = rot_z(-s * 15.0)
            local[:, j(f"{side}HandIndex1")] = rot_z(-s * 20.0)
            local[:, j(f"{side[0]}Thumb")] = rot_y(-s * 10.0)
    return upper


def human_walk(skel: Skeleton, fps: float = HUMAN_FPS, cycles: int = HUMAN_CYCLES) -> WalkPlan:
    """The human's walk: 1.1 s cycle, 1.0 m/s, arms opposite to the legs."""
    gaits = {}
    for key, phase, s in (("L", 0.0, 1.0), ("R", 0.5, -1.0)):
        gaits[key] = LegGait(HUMAN_LEGS[key], phase=phase, duty=0.62, lift=0.055,
                             theta_land=0.0, theta_off=35.0, flat=0.55, dz=-0.02, dx=-s * 0.015)
    two_pi = 2.0 * np.pi
    return plan_walk(skel, gaits, _human_upper(skel), period=HUMAN_PERIOD, speed=HUMAN_SPEED,
                     fps=fps, cycles=cycles, reach=0.997, harmonics=6,
                     sway=lambda c: 0.02 * np.cos(two_pi * (c - 0.31)))


# ----------------------------------------------------------------------- dog
DOG_PERIOD = 0.8     # s per cycle
DOG_SPEED = 0.75     # m/s, stride 0.6 m
DOG_FPS = 30.0
DOG_CYCLES = 5       # 4.0 s
DOG_DUTY = 0.65
# Lateral-sequence four-beat walk: LH, LF, RH, RF a quarter cycle apart.
DOG_PHASES = {"LH": 0.0, "LF": 0.25, "RH": 0.5, "RF": 0.75}


def _leg_swing_cos(c, phase, duty):
    """+1 when the foot lands, -1 when it lifts, smooth in between (periodic)."""
    phi = np.mod(c - phase, 1.0)
    st = phi < duty
    s = (phi - duty) / (1.0 - duty)
    return np.where(st, np.cos(np.pi * phi / duty), -np.cos(np.pi * s))


def _dog_upper(skel: Skeleton):
    j = skel.joint
    two_pi = 2.0 * np.pi

    def upper(c, local):
        sc = np.sin(two_pi * c)
        local[:, j("Hips")] = qmul(rot_y(2.0 * sc), rot_z(2.0 * np.cos(two_pi * (c - 0.33))))
        for n, a in (("Spine", -1.5), ("Spine1", -1.0), ("Chest", -1.0)):
            local[:, j(n)] = rot_y(a * sc)
        nod = np.cos(2 * two_pi * (c - 0.25))   # head lowest as each front foot lands
        local[:, j("Neck")] = qmul(rot_x(4.0 * nod), rot_y(3.0 * sc))
        local[:, j("Head")] = rot_x(-2.0 * nod)
        local[:, j("Jaw")] = rot_x(-3.0)
        for k in range(5):
            yaw = (6.0 + 4.0 * k) * np.sin(two_pi * c - 0.7 * k)
            local[:, j(f"Tail{k + 1}")] = qmul(rot_x(15.0 if k == 0 else -2.0), rot_y(yaw))
        for side, key in (("Left", "LF"), ("Right", "RF")):
            # The scapula swings with its leg, moving the shoulder joint forward at landing.
            local[:, j(f"Front{side}Shoulder")] = rot_x(-9.0 * _leg_swing_cos(c, DOG_PHASES[key], DOG_DUTY))
    return upper


def dog_walk(skel: Skeleton, fps: float = DOG_FPS, cycles: int = DOG_CYCLES) -> WalkPlan:
    """The dog's four-beat walk (LH, LF, RH, RF): 0.8 s cycle, 0.75 m/s."""
    gaits = {}
    for key, ph in DOG_PHASES.items():
        front = key.endswith("F")
        gaits[key] = LegGait(DOG_LEGS[key], phase=ph, duty=DOG_DUTY, lift=0.07 if front else 0.06,
                             theta_land=-5.0 if front else -10.0, theta_off=35.0 if front else 30.0,
                             swing_flex=55.0 if front else -10.0, toe_follow=1.0,
                             dz=0.02 if front else 0.0)
    two_pi = 2.0 * np.pi
    return plan_walk(skel, gaits, _dog_upper(skel), period=DOG_PERIOD, speed=DOG_SPEED,
                     fps=fps, cycles=cycles, reach=0.97,
                     sway=lambda c: 0.006 * np.sin(two_pi * c))
