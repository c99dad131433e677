"""Body shapes of the built-in characters, as lists of SDF primitives.

Primitives are placed relative to the rest-pose joint positions, so moving
a joint in ``skeletons.py`` moves its flesh with it.  Each belongs to the
joint whose bone it surrounds (a bone runs from a joint to its child), which
is where its vertices' skin weights go.  Smooth-union order matters a little:
the torso first, then limbs, then small parts with small blend radii so that
fingers, ears and the two thighs do not melt into their neighbours.
"""
from __future__ import annotations

import numpy as np

from ..core.skeleton import Skeleton
from .sdf import Prim

__all__ = ["human_body", "dog_body", "shark_body", "HUMAN_COLOR", "DOG_COLOR", "SHARK_COLOR"]

HUMAN_COLOR = (0.56, 0.62, 0.70, 1.0)   # neutral blue-grey
DOG_COLOR = (0.66, 0.45, 0.26, 1.0)     # warm tan-brown
SHARK_COLOR = (0.32, 0.40, 0.43, 1.0)   # dark slate, apart from the lighter man


def _positions(skel: Skeleton):
    _, wp = skel.rest_world()
    ends = skel.rest_end_positions()
    P = {n: wp[i] for i, n in enumerate(skel.names)}
    E = {skel.names[p]: ends[e] for e, p in enumerate(skel.end_parents)}
    return P, E


def _rot_z(deg):
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rot_x(deg):
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _v(*x):
    return np.array(x, float)


def cone(a, b, ra, rb, owner, k=0.03):
    return Prim("cone", (tuple(map(float, a)), tuple(map(float, b)), float(ra), float(rb)), owner, k)


def ell(c, r, owner, k=0.03, rot=None):
    return Prim("ellipsoid", (tuple(map(float, c)), tuple(map(float, r)),
                              None if rot is None else np.asarray(rot, float)), owner, k)


def box(c, half, owner, k=0.02, rot=None, rounding=0.01):
    return Prim("box", (tuple(map(float, c)), tuple(map(float, half)),
                        None if rot is None else np.asarray(rot, float), float(rounding)), owner, k)


def human_body(skel: Skeleton) -> list:
    """The human: torso of stacked ellipsoids, tapered limbs, mitten hands, flat-soled feet."""
    P, E = _positions(skel)
    pr = [
        ell(P["Hips"] + _v(0, -0.05, -0.01), (0.165, 0.12, 0.115), "Hips"),
        ell(P["LowerBack"] + _v(0, 0.07, 0.005), (0.145, 0.12, 0.10), "LowerBack", k=0.06),
        ell(P["Spine"] + _v(0, 0.07, 0.01), (0.155, 0.12, 0.105), "Spine", k=0.06),
        ell(P["Spine1"] + _v(0, 0.08, 0.005), (0.185, 0.14, 0.118), "Spine1", k=0.06),
        cone(P["Neck"] + _v(0, -0.03, 0), P["Neck1"], 0.058, 0.054, "Neck", k=0.04),
        cone(P["Neck1"], P["Head"], 0.054, 0.052, "Neck1", k=0.02),
        ell(P["Head"] + _v(0, 0.065, 0.01), (0.078, 0.10, 0.095), "Head", k=0.04),
        ell(P["Head"] + _v(0, 0.01, 0.045), (0.06, 0.05, 0.06), "Head", k=0.04),
        ell(P["Head"] + _v(0, 0.055, 0.105), (0.014, 0.022, 0.02), "Head", k=0.015),
    ]
    for s, L in ((1.0, "Left"), (-1.0, "Right")):
        Ls = L[0]
        pr += [
            # shoulder / trapezius, upper arm, forearm
            cone(P["Spine1"] + _v(s * 0.02, 0.18, -0.01), P[f"{L}Arm"] + _v(s * 0.01, 0.0, 0.0),
                 0.065, 0.055, f"{L}Shoulder", k=0.05),
            cone(P[f"{L}Arm"], P[f"{L}ForeArm"], 0.052, 0.04, f"{L}Arm", k=0.03),
            cone(P[f"{L}ForeArm"], P[f"{L}Hand"], 0.039, 0.027, f"{L}ForeArm", k=0.02),
            # palm, fingers (a mitten in two parts), thumb
            box(0.5 * (P[f"{L}Hand"] + P[f"{L}FingerBase"]) + _v(s * 0.005, 0, 0), (0.038, 0.008, 0.036),
                f"{L}Hand", k=0.02, rounding=0.012),
            box(0.5 * (P[f"{L}FingerBase"] + P[f"{L}HandIndex1"]) + _v(s * 0.004, -0.002, 0.0),
                (0.024, 0.004, 0.033), f"{L}FingerBase", k=0.012, rounding=0.009),
            box(0.5 * (P[f"{L}HandIndex1"] + E[f"{L}HandIndex1"]) + _v(-s * 0.008, -0.004, 0.0),
                (0.02, 0.003, 0.03), f"{L}HandIndex1", k=0.012, rounding=0.008),
            cone(P[f"{Ls}Thumb"] + _v(-s * 0.01, 0.0, -0.01), E[f"{Ls}Thumb"], 0.014, 0.011,
                 f"{Ls}Thumb", k=0.01),
            # thigh (small blend: the two thighs must not fuse), calf, shin
            cone(P[f"{L}UpLeg"] + _v(s * 0.005, 0.02, 0.0), P[f"{L}Leg"], 0.078, 0.052, f"{L}UpLeg", k=0.05),
            cone(P[f"{L}Leg"], P[f"{L}Foot"], 0.05, 0.034, f"{L}Leg", k=0.02),
            ell(P[f"{L}Leg"] + _v(0, -0.13, -0.022), (0.046, 0.11, 0.048), f"{L}Leg", k=0.02),
            # foot: heel to ball, then toes; soles at y = 0
            box(_v(P[f"{L}Foot"][0], 0.043, 0.035), (0.026, 0.013, 0.07), f"{L}Foot", k=0.03, rounding=0.03),
            box(_v(P[f"{L}ToeBase"][0] - s * 0.002, 0.019, P[f"{L}ToeBase"][2] + 0.028), (0.03, 0.001, 0.026),
                f"{L}ToeBase", k=0.045, rounding=0.018),
        ]
    return pr


def dog_body(skel: Skeleton) -> list:
    """The dog: deep chest, tucked belly, long neck, skull with muzzle, nose and
    floppy ears, four legs with paws, a tapering tail."""
    P, E = _positions(skel)
    pr = [
        ell(P["Hips"] + _v(0, -0.025, -0.03), (0.085, 0.085, 0.12), "Hips"),
        cone(P["Hips"] + _v(0, -0.01, 0), P["Spine"] + _v(0, -0.015, 0), 0.07, 0.068, "Hips", k=0.05),
        ell(P["Spine"] + _v(0, -0.035, 0.07), (0.085, 0.085, 0.13), "Spine", k=0.06),
        ell(P["Spine1"] + _v(0, -0.065, 0.06), (0.10, 0.115, 0.14), "Spine1", k=0.07),
        ell(P["Chest"] + _v(0, -0.1, 0.0), (0.105, 0.145, 0.15), "Chest", k=0.06),
        cone(P["Chest"] + _v(0, -0.035, 0.05), P["Neck"], 0.075, 0.072, "Chest", k=0.04),
        cone(P["Neck"], P["Head"] + _v(0, -0.015, -0.01), 0.07, 0.052, "Neck", k=0.05),
        ell(P["Head"] + _v(0, 0.0, 0.025), (0.062, 0.062, 0.08), "Head", k=0.04),
        cone(P["Nose"] + _v(0, 0.005, -0.06), E["Nose"] + _v(0, 0.005, -0.012), 0.043, 0.026, "Nose", k=0.035),
        ell(E["Nose"] + _v(0, 0.007, -0.012), (0.02, 0.016, 0.016), "Nose", k=0.012),
        cone(P["Jaw"], E["Jaw"] + _v(0, 0.005, -0.015), 0.03, 0.017, "Jaw", k=0.03),
    ]
    for s in (1.0, -1.0):
        # floppy ears: flat ellipsoids hanging from the top of the skull, tilted out
        pr.append(ell(P["Head"] + _v(s * 0.065, -0.01, -0.005), (0.011, 0.058, 0.036), "Head",
                      k=0.012, rot=_rot_z(s * 18.0) @ _rot_x(-12.0)))
    for side in ("Left", "Right"):
        f, h = f"Front{side}", f"Hind{side}"
        pr += [
            ell(0.5 * (P[f"{f}Shoulder"] + P[f"{f}Upper"]), (0.045, 0.09, 0.06), f"{f}Shoulder", k=0.05,
                rot=_rot_x(-28.0)),
            cone(P[f"{f}Upper"], P[f"{f}Lower"], 0.05, 0.038, f"{f}Upper", k=0.04),
            cone(P[f"{f}Lower"], P[f"{f}Wrist"], 0.033, 0.022, f"{f}Lower", k=0.025),
            cone(P[f"{f}Wrist"], P[f"{f}Paw"], 0.022, 0.022, f"{f}Wrist", k=0.015),
            ell(P[f"{f}Paw"] + _v(0, -0.006, 0.018), (0.029, 0.024, 0.042), f"{f}Paw", k=0.02),
            # haunch, gaskin, metatarsus, paw
            ell(0.5 * (P[f"{h}Upper"] + P[f"{h}Lower"]) + _v(0, 0.01, -0.02), (0.055, 0.1, 0.075), f"{h}Upper",
                k=0.05, rot=_rot_x(-30.0)),
            cone(P[f"{h}Lower"], P[f"{h}Ankle"], 0.04, 0.022, f"{h}Lower", k=0.03),
            cone(P[f"{h}Ankle"], P[f"{h}Paw"], 0.021, 0.02, f"{h}Ankle", k=0.015),
            ell(P[f"{h}Paw"] + _v(0, -0.006, 0.018), (0.028, 0.024, 0.04), f"{h}Paw", k=0.02),
        ]
    radii = [0.032, 0.026, 0.021, 0.017, 0.013, 0.009]
    chain = ["Tail1", "Tail2", "Tail3", "Tail4", "Tail5"]
    pts = [P[n] for n in chain] + [E["Tail5"]]
    for k, n in enumerate(chain):
        pr.append(cone(pts[k], pts[k + 1], radii[k], radii[k + 1], n, k=0.03 if k == 0 else 0.015))
    return pr


def _frame(along, normal):
    """Rotation (3,3), columns local X, Y, Z in world: Y along ``along``, X as
    close to ``normal`` as is perpendicular to it (a fin's thickness axis)."""
    y = np.asarray(along, float) / np.linalg.norm(along)
    x = np.asarray(normal, float) - y * (y @ np.asarray(normal, float))
    x /= np.linalg.norm(x)
    return np.stack([x, y, np.cross(x, y)], axis=1)


def _fin(a, b, chord, thick, normal, owner, k=0.02, fwd=0.0):
    """A flat leaf-shaped fin from ``a`` (root) to ``b`` (tip): an ellipsoid
    of half-chord ``chord`` and half-thickness ``thick`` (across ``normal``)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    rot = _frame(b - a, normal)
    c = 0.5 * (a + b) + fwd * rot[:, 2]
    return ell(c, (thick, 0.5 * np.linalg.norm(b - a) + 0.02, chord), owner, k=k, rot=rot)


def shark_body(skel: Skeleton) -> list:
    """The shark: a fusiform body (deepest at the chest, laterally compressed
    towards the tail), conical snout over a lower jaw, a swept dorsal fin,
    pectoral fins angled down and back, a forked caudal fin (upper lobe longer)."""
    P, E = _positions(skel)
    X, Y = _v(1, 0, 0), _v(0, 1, 0)
    mid = lambda a, b: 0.5 * (P[a] + P[b])
    # The trunk: tapered capsules joint to joint along the midline, radii
    # peaking at the chest, blended wide so the profile is smooth, plus a
    # flattened head (a shark's head is wider than deep).
    fork = 0.5 * (P["CaudalUpper"] + P["CaudalLower"])
    pt = {"snout": (E["Nose"], 0.02), "Nose": (P["Nose"], 0.085), "Head": (P["Head"], 0.13),
          "Spine1": (P["Spine1"], 0.17), "Spine": (P["Spine"], 0.182), "Hips": (P["Hips"], 0.175),
          "Tail1": (P["Tail1"], 0.14), "Tail2": (P["Tail2"], 0.098), "Tail3": (P["Tail3"], 0.062),
          "Tail4": (P["Tail4"], 0.038), "fork": (fork, 0.03)}
    # (from, to, owner): each capsule belongs to the joint whose bone it is.
    segs = [("Nose", "snout", "Nose"), ("Head", "Nose", "Head"), ("Spine1", "Head", "Spine1"),
            ("Spine", "Spine1", "Spine"), ("Hips", "Spine", "Hips"), ("Hips", "Tail1", "Hips"),
            ("Tail1", "Tail2", "Tail1"), ("Tail2", "Tail3", "Tail2"), ("Tail3", "Tail4", "Tail3"),
            ("Tail4", "fork", "Tail4")]
    # Capsules meet on a shared sphere, so a small blend radius: a large one
    # would bulge every joint into a rib.
    pr = [cone(pt[a][0], pt[b][0], pt[a][1], pt[b][1], owner, k=0.004) for a, b, owner in segs]
    pr += [
        ell(P["Head"] + _v(0, -0.02, 0.06), (0.13, 0.10, 0.2), "Head", k=0.06),
        ell(mid("Spine", "Spine1") + _v(0, -0.03, 0), (0.16, 0.17, 0.3), "Spine", k=0.08),
        cone(P["Jaw"] + _v(0, 0.0, -0.02), E["Jaw"] + _v(0, 0.0, -0.02), 0.07, 0.025, "Jaw", k=0.04),
        _fin(P["Dorsal"] + _v(0, -0.06, 0.03), E["Dorsal"], 0.10, 0.018, X, "Dorsal", k=0.04, fwd=0.035),
        _fin(P["CaudalUpper"] + _v(0, -0.02, 0.01), E["CaudalUpper"], 0.055, 0.014, X, "CaudalUpper",
             k=0.03, fwd=0.02),
        _fin(P["CaudalLower"] + _v(0, 0.02, 0.01), E["CaudalLower"], 0.05, 0.014, X, "CaudalLower",
             k=0.03, fwd=0.015),
    ]
    for side in ("Left", "Right"):
        p, t = f"{side}Pectoral", f"{side}PectoralTip"
        pr += [
            _fin(P[p] + _v(0, 0.02, 0.0), P[t], 0.12, 0.02, Y, p, k=0.04, fwd=0.03),
            _fin(P[t], E[t], 0.075, 0.014, Y, t, k=0.03, fwd=0.02),
        ]
    return pr
