"""The planting's IK hints (:mod:`.foot_plant`, step 5), in numpy: a
straight limb's bend-plane normal and a planted foot's turn about the
vertical.  :func:`.plant_kernels.limb_ik` makes the same terms frame by frame
inside its compiled solve; these are its fallback and its reference (and
what the degenerate frames it leaves run).  The bend normal's per-frame
terms run compiled where the kernels are (:mod:`.plant_loops`, the same bits).  Component major: quaternions
``(4, n)``, vectors ``(3, n)``.
"""
from __future__ import annotations

import numpy as np

from .plant_kernels import kernel

__all__ = ["toe_turn", "bend_local", "bend_hint"]


def toe_turn(ankle, tip, want, w):
    """World turns ``(4, n)`` of a foot about the vertical through its ankle
    ``(3, n)`` (already on its desired position) that take the heading of its
    tip ``(3, n)`` (where the unturned foot carries it) onto ``want (3, n)``
    (the tip's own blended plant, step 3, weight ``w (n,)``).  A turn about the
    vertical keeps the tip's height (so the floor holds) and the foot's pitch
    (the retarget's, continuous: a turn that also pitched the foot to reach the
    plant's distance would flip where the foot is level).  Where ``w`` is 0, or
    the ankle is not planted (then the ankle already carries the tip onto its
    plant), the turn is the identity or within rounding of it."""
    vx, vz = tip[0] - ankle[0], tip[2] - ankle[2]
    hx, hz = want[0] - ankle[0], want[2] - ankle[2]
    # yaw from v to h about +Y: sin ~ (v x h).y = vz hx - vx hz
    half = 0.5 * np.arctan2(vz * hx - vx * hz, vx * hx + vz * hz)
    half = np.where(w > 0.0, half, 0.0)
    z = np.zeros_like(half)
    return np.array([np.cos(half), z, np.sin(half), z])


def bend_local(wa_all, a, b, c):
    """The limb's mean bend-plane normal ``(3,)`` in its hip joint's frame,
    over the frames it is bent (None where it is never bent): the hint
    :func:`bend_hint` carries to each frame.  ``wa_all (4, F)``, ``a, b, c
    (3, F)``: every frame's hip rotation and positions."""
    step = max(1, a.shape[1] // 256)  # a hint: a few hundred frames tell the limb's bend as well as all
    a, b, c, wa_all = a[:, ::step], b[:, ::step], c[:, ::step], wa_all[:, ::step]
    bend, turn = kernel("bend"), kernel("turn")
    if bend is not None and turn is not None:  # compiled (.plant_loops): the same terms; numpy's own mean
        n, nn = np.empty(a.shape), np.empty(a.shape[1])
        bend(a, b, c, n, nn)
    else:
        n = _cross(c - a, b - a)
        nn = np.sqrt((n * n).sum(0))
    ok = nn > 1e-6 * max(float(nn.max()), 1e-300)
    if not ok.any():
        return None
    if bend is not None and turn is not None:
        idx = np.nonzero(ok)[0]
        out = np.empty((3, len(idx)))
        turn(wa_all, n, nn, idx, out)
        return out.mean(axis=1)
    return _rot(_conj(wa_all[:, ok]), n[:, ok] / nn[ok]).mean(axis=1)


def bend_hint(wa_all, a, b, c, wa_sel):
    """Bend-plane normals ``(3, n)`` for straight frames: the limb's mean
    normal in its hip joint's frame (:func:`bend_local`), carried by the
    hip's world rotation of each selected frame ``wa_sel (4, n)``."""
    local = bend_local(wa_all, a, b, c)
    if local is None:
        return None
    return _rot(wa_sel, np.broadcast_to(local[:, None], (3, wa_sel.shape[1])))


def _cross(u, v):
    return np.array([u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]])


def _conj(q):
    return np.array([q[0], -q[1], -q[2], -q[3]])


def _rot(q, v):
    """Rotate ``v (3, n)`` by ``q (4, n)`` (component major, qrot's formula)."""
    u = q[1:]
    t = 2.0 * _cross(u, v)
    return v + q[0] * t + _cross(u, t)
