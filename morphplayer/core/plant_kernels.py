"""The contacts step's FK of a few joint rows and its two-bone IK as compiled
kernels (numba), with the numpy paths (:func:`.contacts.chain_world`,
:mod:`.two_bone_ik`) as fallback and reference.

:func:`chain_fk` is the loop :func:`.contacts.chain_world` runs level by
level in numpy (one :func:`.quat.qchain_step_cm` call per depth level, ~40
numpy calls each on ``(k, F)`` rows: the calls' overhead, not the
arithmetic, was most of the contacts step), and :func:`chain_ik` the solve
and apply of :mod:`.two_bone_ik` (~90 numpy calls a limb), :func:`limb_ik`
the same with the limb's bend hint and the foot's toe turn made per frame
inside the loop (what ``foot_plant._plant`` runs; ~30 more numpy calls a
limb before), and :func:`anchor_blend` the plants' anchors and blend weights
(:func:`.foot_plant.plant_weights` and the anchoring after it, ~40 numpy
calls on ``(F, E)`` rows) and :func:`contact_states` the detection's
hysteresis, gap filling and dropping (:func:`.contacts.detect_contacts`),
written as plain
loops over rows and frames: the same products in the same order, so they
equal the numpy paths to rounding (no fast-math: no reassociation, no FMA
contraction; ``acos``/``atan2`` are libm's, within an ulp of numpy's).

Compilation is never paid by a caller that did not ask for it, as in
:mod:`.kernels`: :func:`warm_up` compiles (or loads from numba's on-disk
cache) in a background thread, or in the caller's with ``block=True``;
until it is done :func:`kernel` returns None and :func:`.contacts.chain_world`
runs numpy.  ``MORPHPLAYER_KERNELS=0`` (or numba missing) keeps numpy.
"""
from __future__ import annotations

import math
import threading

import numpy as np

__all__ = ["chain_fk", "chain_ik", "limb_ik", "anchor_blend", "contact_states", "warm_up", "wait", "kernel",
           "status"]


def chain_fk(L, root_pos, T, T_per_frame, order, pslot, W, P):
    """FK of the rows ``order (n,)`` into ``W (4, n, F)`` and ``P (3, n, F)``.

    L ``(F, J, 4)`` local rotations (wxyz), root_pos ``(F, 3)``; T: local
    offsets, ``(F, J, 3)`` when ``T_per_frame`` else ``(1, J, 3)`` (the rest
    offsets); pslot ``(n,)`` each row's parent row (rows sorted so a parent
    comes first; row 0 is the root, whose parent is ignored).  Row ``i`` is
    joint ``order[i]``: ``W_i = W_p L_i``, ``P_i = P_p + W_p T_i W_p*``
    (:func:`.quat.qchain_step_cm`'s expansion, term for term)."""
    F = L.shape[0]
    n = order.shape[0]
    j0 = order[0]
    for f in range(F):
        W[0, 0, f] = L[f, j0, 0]
        W[1, 0, f] = L[f, j0, 1]
        W[2, 0, f] = L[f, j0, 2]
        W[3, 0, f] = L[f, j0, 3]
        P[0, 0, f] = root_pos[f, 0]
        P[1, 0, f] = root_pos[f, 1]
        P[2, 0, f] = root_pos[f, 2]
    for i in range(1, n):
        j = order[i]
        p = pslot[i]
        for f in range(F):
            aw = W[0, p, f]
            ax = W[1, p, f]
            ay = W[2, p, f]
            az = W[3, p, f]
            bw = L[f, j, 0]
            bx = L[f, j, 1]
            by = L[f, j, 2]
            bz = L[f, j, 3]
            W[0, i, f] = aw * bw - ax * bx - ay * by - az * bz
            W[1, i, f] = aw * bx + ax * bw + ay * bz - az * by
            W[2, i, f] = aw * by - ax * bz + ay * bw + az * bx
            W[3, i, f] = aw * bz + ax * by - ay * bx + az * bw
            g = f if T_per_frame else 0
            vx = T[g, j, 0]
            vy = T[g, j, 1]
            vz = T[g, j, 2]
            tx = 2.0 * (ay * vz - az * vy)
            ty = 2.0 * (az * vx - ax * vz)
            tz = 2.0 * (ax * vy - ay * vx)
            P[0, i, f] = P[0, p, f] + vx + aw * tx + (ay * tz - az * ty)
            P[1, i, f] = P[1, p, f] + vy + aw * ty + (az * tx - ax * tz)
            P[2, i, f] = P[2, p, f] + vz + aw * tz + (ax * ty - ay * tx)


def chain_ik(a, b, c, t, hint, has_hint, qt, has_qt, W, sa, sb, sc, ix, lr, ja, jb, jc, bad):
    """Two-bone IK of one limb, solved and applied in place, frame by frame:
    :func:`.two_bone_ik.solve_two_bone_cm` then :func:`.two_bone_ik.apply_chain_cm`,
    term for term.

    a, b, c, t ``(3, F)``: hip, knee, ankle and the ankle's target; hint
    ``(3, m)`` the bend normals of straight frames (``has_hint``), qt ``(4,
    m)`` the foot's world turn (``has_qt``, else none); W ``(4, n, F)`` world
    rotations (:func:`.contacts.chain_world` rows), ``sa, sb, sc`` the rows of
    the chain's joints ``ja, jb, jc``; ix ``(m,)`` the frames to solve; lr
    ``(F, J, 4)`` local rotations, written at ``lr[ix[k], ja/jb/jc]`` (``jc``
    -1: c is not below b and is not written).
    ``bad (m,)`` is set where the swing is degenerate (the ankle's line
    (nearly) opposite its target's, or zero): those frames are left for the
    numpy path (:func:`.quat.qbetween3`'s fallback)."""
    for k in range(ix.shape[0]):
        if has_hint:
            hx, hy, hz = hint[0, k], hint[1, k], hint[2, k]
        else:
            hx, hy, hz = 0.0, 0.0, 1.0
        if has_qt:
            qw, qx, qy, qz = qt[0, k], qt[1, k], qt[2, k], qt[3, k]
        else:
            qw, qx, qy, qz = 1.0, 0.0, 0.0, 0.0
        bad[k] = _ik_frame(ix[k], a, b, c, t, hx, hy, hz, has_qt, qw, qx, qy, qz, W, sa, sb, sc, lr, ja, jb, jc)


def _ik_frame(f, a, b, c, t, h0x, h0y, h0z, has_qt, q0w, q0x, q0y, q0z, W, sa, sb, sc, lr, ja, jb, jc):
    """One frame of :func:`chain_ik` (its loop body): the straight limb's hint
    ``h0`` (``(0, 0, 1)`` when none), the foot's turn ``q0`` (read when
    ``has_qt``); True where the swing is degenerate (nothing written)."""
    ax_, ay_, az_ = a[0, f], a[1, f], a[2, f]
    abx, aby, abz = b[0, f] - ax_, b[1, f] - ay_, b[2, f] - az_
    bcx, bcy, bcz = c[0, f] - b[0, f], c[1, f] - b[1, f], c[2, f] - b[2, f]
    acx, acy, acz = c[0, f] - ax_, c[1, f] - ay_, c[2, f] - az_
    atx, aty, atz = t[0, f] - ax_, t[1, f] - ay_, t[2, f] - az_
    l1 = math.sqrt(abx * abx + aby * aby + abz * abz)
    l2 = math.sqrt(bcx * bcx + bcy * bcy + bcz * bcz)
    lac = math.sqrt(acx * acx + acy * acy + acz * acz)
    lat = math.sqrt(atx * atx + aty * aty + atz * atz)
    # n = ac x ab
    nx = acy * abz - acz * aby
    ny = acz * abx - acx * abz
    nz = acx * aby - acy * abx
    nn = math.sqrt(nx * nx + ny * ny + nz * nz)
    cn = nn  # |ac x ab|, for the hip's angle
    if nn <= 1e-9 * max(l1 * l2, 1e-300):   # straight: the hint's component across the limb
        dl = max(lac, 1e-300)
        ux, uy, uz = acx / dl, acy / dl, acz / dl
        hx, hy, hz = h0x, h0y, h0z
        dh = hx * ux + hy * uy + hz * uz
        hx, hy, hz = hx - dh * ux, hy - dh * uy, hz - dh * uz
        if hx * hx + hy * hy + hz * hz < 1e-12:
            if abs(ux) < 0.9:       # u x (1, 0, 0)
                hx, hy, hz = 0.0, uz, -uy
            else:                   # u x (0, 1, 0)
                hx, hy, hz = -uz, 0.0, ux
        nx, ny, nz = hx, hy, hz
        nn = math.sqrt(nx * nx + ny * ny + nz * nz)
    dn = max(nn, 1e-300)
    nx, ny, nz = nx / dn, ny / dn, nz / dn
    d = min(max(lat, abs(l1 - l2)), l1 + l2)
    hip1 = math.acos(min(max((l1 * l1 + d * d - l2 * l2) / max(2.0 * l1 * d, 1e-300), -1.0), 1.0))
    knee1 = math.acos(min(max((l1 * l1 + l2 * l2 - d * d) / max(2.0 * l1 * l2, 1e-300), -1.0), 1.0))
    hip0 = math.atan2(cn, acx * abx + acy * aby + acz * abz)
    # (-ab) x bc
    kx = -aby * bcz + abz * bcy
    ky = -abz * bcx + abx * bcz
    kz = -abx * bcy + aby * bcx
    knee0 = math.atan2(math.sqrt(kx * kx + ky * ky + kz * kz), -abx * bcx - aby * bcy - abz * bcz)
    h = 0.5 * (hip1 - hip0)
    s = math.sin(h)
    hw, hx, hy, hz = math.cos(h), nx * s, ny * s, nz * s            # q_hip
    h = 0.5 * (knee1 - knee0)
    s = math.sin(h)
    kw, kx, ky, kz = math.cos(h), nx * s, ny * s, nz * s            # q_knee
    mw, mx, my, mz = _qm(kw, kx, ky, kz, hw, hx, hy, hz)            # q_kh
    px, py, pz = _qr(hw, hx, hy, hz, abx, aby, abz)
    qx, qy, qz = _qr(mw, mx, my, mz, bcx, bcy, bcz)
    c1x, c1y, c1z = px + qx, py + qy, pz + qz
    # swing: shortest arc from c1 to at
    sw = math.sqrt((c1x * c1x + c1y * c1y + c1z * c1z) * (atx * atx + aty * aty + atz * atz)) \
        + (c1x * atx + c1y * aty + c1z * atz)
    sx = c1y * atz - c1z * aty
    sy = c1z * atx - c1x * atz
    sz = c1x * aty - c1y * atx
    sn = math.sqrt(((sw * sw + sx * sx) + sy * sy) + sz * sz)
    if (sn <= 1e-12 * max(sw, 0.0) + 1e-300) or (sw <= 1e-9 * sn):
        return True
    sw, sx, sy, sz = sw / sn, sx / sn, sy / sn, sz / sn
    aw, ax, ay, az = _qm(sw, sx, sy, sz, hw, hx, hy, hz)           # qa
    bw, bx, by, bz = _qm(sw, sx, sy, sz, mw, mx, my, mz)           # qb
    # apply: L_A' = L_A inv(W_A) qa W_A, L_B' = L_B inv(W_B) inv(qa) qb W_B,
    # L_C' = L_C inv(W_C) inv(qb) [qt] W_C
    _apply(lr, f, ja, W, sa, (aw, ax, ay, az))
    tw, tx, ty, tz = _qm(bw, bx, by, bz, W[0, sb, f], W[1, sb, f], W[2, sb, f], W[3, sb, f])
    uw, ux, uy, uz = _qm(aw, -ax, -ay, -az, tw, tx, ty, tz)
    _left(lr, f, jb, W, sb, uw, ux, uy, uz)
    if jc < 0:  # c is not below b (an IK effector at its end): placed by the caller
        return False
    if has_qt:
        tw, tx, ty, tz = _qm(bw, -bx, -by, -bz, q0w, q0x, q0y, q0z)
    else:
        tw, tx, ty, tz = bw, -bx, -by, -bz
    uw, ux, uy, uz = _qm(tw, tx, ty, tz, W[0, sc, f], W[1, sc, f], W[2, sc, f], W[3, sc, f])
    _left(lr, f, jc, W, sc, uw, ux, uy, uz)
    return False


def limb_ik(a, b, c, t, local, has_local, has_tip, ptip, pc, corr_tip, tip_w, W, sa, sb, sc, ix, lr, ja, jb,
            jc, bad):
    """:func:`chain_ik` with the straight limb's hint and the foot's turn made
    per frame inside the loop (what ``foot_plant._plant`` computed in numpy
    before the solve, ~30 calls on ``(3, F)`` rows a limb), term for term.

    local ``(3,)``: the limb's mean bend normal in its hip's frame
    (``has_local``; :func:`.plant_hints.bend_local`), carried by the hip's world
    rotation ``W[:, sa, f]`` (:func:`.plant_hints.bend_hint`'s ``_rot``); where
    ``has_tip``: ptip, pc ``(3, F)`` the tip's and c's retargeted positions,
    corr_tip ``(F, 3)`` the tip's plant correction, tip_w ``(F,)`` its weight,
    giving :func:`.plant_hints.toe_turn`'s yaw of the tip's heading.  Other
    arguments as :func:`chain_ik`."""
    for k in range(ix.shape[0]):
        f = ix[k]
        hx, hy, hz = 0.0, 0.0, 1.0
        if has_local:
            hx, hy, hz = _qr(W[0, sa, f], W[1, sa, f], W[2, sa, f], W[3, sa, f], local[0], local[1], local[2])
        qw, qx, qy, qz = 1.0, 0.0, 0.0, 0.0
        if has_tip:
            # the tip rides on c, which goes to t: (c + (tip - c_rest)) + (t - c), as foot_plant writes it
            tx = (c[0, f] + (ptip[0, f] - pc[0, f])) + (t[0, f] - c[0, f])
            tz = (c[2, f] + (ptip[2, f] - pc[2, f])) + (t[2, f] - c[2, f])
            wx = ptip[0, f] + corr_tip[f, 0]
            wz = ptip[2, f] + corr_tip[f, 2]
            vx, vz = tx - t[0, f], tz - t[2, f]
            gx, gz = wx - t[0, f], wz - t[2, f]
            half = 0.5 * math.atan2(vz * gx - vx * gz, vx * gx + vz * gz) if tip_w[f] > 0.0 else 0.0
            qw, qx, qy, qz = math.cos(half), 0.0, math.sin(half), 0.0
        bad[k] = _ik_frame(f, a, b, c, t, hx, hy, hz, has_tip, qw, qx, qy, qz, W, sa, sb, sc, lr, ja, jb, jc)


def anchor_blend(pos, start, stop, col, ramp, corr, wsum):
    """The blend of ``pos (F, E, 3)`` towards its contact runs' anchors, into
    ``corr (F, E, 3)`` and ``wsum (F, E)``: :func:`.foot_plant.plant_weights`
    and the anchoring of ``foot_plant._anchored``, term for term.

    ``start, stop, col (R,)``: the runs (:func:`.contacts.runs`: ordered by
    column, then start; stop exclusive); ``ramp``: the ease in frames.  Per
    column, one pass over the frames with the run at or before each frame and
    the one after it; each weight and correction is the numpy path's
    expression on the same operands (the anchor a run's mean through the
    same running sum, ``(cs[stop] - cs[start]) / n``)."""
    F = pos.shape[0]
    E = pos.shape[1]
    R = start.shape[0]
    anchors = np.zeros((max(R, 1), 3))
    lo = np.zeros(max(R, 1))  # the running sum at each run's start (one component at a time)
    r1 = 0
    for e in range(E):
        r0 = r1  # this column's runs: the next contiguous block of the arrays
        while r0 < R and col[r0] < e:
            r0 += 1
        r1 = r0
        while r1 < R and col[r1] == e:
            r1 += 1
        if r0 < r1:
            for c in range(3):  # anchors: cs[k] the sum of pos[:k] (np.cumsum's order), cs[0] = 0
                k = r0
                if start[k] == 0:
                    lo[k] = 0.0
                    k += 1
                kk = r0
                acc = 0.0
                for f in range(F):
                    acc = pos[0, e, c] if f == 0 else acc + pos[f, e, c]   # cs[f + 1]
                    if k < r1 and start[k] == f + 1:
                        lo[k] = acc
                        k += 1
                    if kk < r1 and stop[kk] == f + 1:
                        anchors[kk, c] = (acc - lo[kk]) / (stop[kk] - start[kk])
                        kk += 1
        p = -1      # the last run started at or before f
        q = r0      # the first run starting after f
        for f in range(F):
            while q < r1 and start[q] <= f:
                p = q
                q += 1
            has_p = p >= 0
            n = p if (has_p and start[p] == f) else q   # the first run starting at or after f
            has_n = n < r1
            inside = has_p and f <= stop[p] - 1
            gap = start[n] - (stop[p] - 1) if (has_p and has_n and not inside) else ramp
            rr = float(min(ramp, gap))
            wp = 0.0
            wn = 0.0
            if has_p:
                x = min(max(1.0 - (0 if inside else f - (stop[p] - 1)) / rr, 0.0), 1.0)
                wp = x * x * (3.0 - 2.0 * x)
            nn = n if (has_n and not inside) else -1
            if nn >= 0:
                x = min(max(1.0 - (start[nn] - f) / rr, 0.0), 1.0)
                wn = x * x * (3.0 - 2.0 * x)
            s = wp + wn
            if s > 1.0:
                wp = wp / s
                wn = wn / s
            pa = p if has_p else 0   # (numpy's anchors[max(index, 0)]: weight 0 there)
            na = nn if nn >= 0 else 0
            for c in range(3):
                v = pos[f, e, c]
                corr[f, e, c] = wp * (anchors[pa, c] - v) + wn * (anchors[na, c] - v)
            corr[f, e, 1] = 0.0
            wsum[f, e] = wp + wn

def contact_states(enter, stay, touches, min_gap, min_len, out):
    """Contacts ``out (F, E)`` from the detection's bounds (``enter``, ``stay``
    ``(F, E)``, ``touches (E,)``): :func:`.contacts.detect_contacts`' hysteresis,
    then its gap filling and short-contact dropping, one pass a column each.

    Hysteresis: on at a frame inside both ``enter`` and ``stay``, off at one
    outside ``stay``, else as the frame before (off before any); then gaps
    (runs of off with contact on both sides) shorter than ``min_gap`` frames
    are filled, then contacts shorter than ``min_len`` dropped (each step
    only when its bound exceeds 1, as the numpy path)."""
    F = enter.shape[0]
    E = enter.shape[1]
    for e in range(E):
        st = False
        for f in range(F):
            if enter[f, e] and stay[f, e]:
                st = True
            elif not stay[f, e]:
                st = False
            out[f, e] = st and touches[e]
        if min_gap > 1:
            f = 0
            while f < F:
                if out[f, e]:
                    f += 1
                    continue
                g = f
                while g < F and not out[g, e]:
                    g += 1
                if f > 0 and g < F and g - f < min_gap:
                    for k in range(f, g):
                        out[k, e] = True
                f = g
        if min_len > 1:
            f = 0
            while f < F:
                if not out[f, e]:
                    f += 1
                    continue
                g = f
                while g < F and out[g, e]:
                    g += 1
                if g - f < min_len:
                    for k in range(f, g):
                        out[k, e] = False
                f = g


def _qm(aw, ax, ay, az, bw, bx, by, bz):
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


def _qr(qw, qx, qy, qz, vx, vy, vz):
    tx = 2.0 * (qy * vz - qz * vy)
    ty = 2.0 * (qz * vx - qx * vz)
    tz = 2.0 * (qx * vy - qy * vx)
    return (vx + qw * tx + (qy * tz - qz * ty), vy + qw * ty + (qz * tx - qx * tz),
            vz + qw * tz + (qx * ty - qy * tx))


def _apply(lr, f, j, W, s, q):
    """``lr[f, j] = lr[f, j] inv(W) (q W)``, W the joint's world rotation."""
    uw, ux, uy, uz = _qm(q[0], q[1], q[2], q[3], W[0, s, f], W[1, s, f], W[2, s, f], W[3, s, f])
    _left(lr, f, j, W, s, uw, ux, uy, uz)


def _left(lr, f, j, W, s, uw, ux, uy, uz):
    """``lr[f, j] = lr[f, j] (inv(W) u)``."""
    vw, vx, vy, vz = _qm(W[0, s, f], -W[1, s, f], -W[2, s, f], -W[3, s, f], uw, ux, uy, uz)
    rw, rx, ry, rz = _qm(lr[f, j, 0], lr[f, j, 1], lr[f, j, 2], lr[f, j, 3], vw, vx, vy, vz)
    lr[f, j, 0], lr[f, j, 1], lr[f, j, 2], lr[f, j, 3] = rw, rx, ry, rz


def _signatures(numba):
    """Inputs typed read-only and any strides (a writable array converts; a
    read-only one, or the retarget's joint-major rotations seen as
    ``(F, J, 4)``, is taken without a copy), outputs writable; by kernel name."""
    t = numba.types
    ro = lambda nd, dt=t.float64: t.Array(dt, nd, "A", readonly=True)  # noqa: E731
    out = t.Array(t.float64, 3, "C")
    i8, b1 = t.int64, t.boolean
    i1 = ro(1, i8)
    return {
        "fk": t.void(ro(3), ro(2), ro(3), b1, i1, i1, out, out),
        "ik": t.void(ro(2), ro(2), ro(2), ro(2), ro(2), b1, ro(2), b1, ro(3), i8, i8, i8, i1,
                     t.Array(t.float64, 3, "A"), i8, i8, i8, t.Array(t.boolean, 1, "C")),
        "limb": t.void(ro(2), ro(2), ro(2), ro(2), ro(1), b1, b1, ro(2), ro(2), ro(2), ro(1), ro(3), i8, i8, i8,
                       i1, t.Array(t.float64, 3, "A"), i8, i8, i8, t.Array(t.boolean, 1, "C")),
        "desired": t.void(ro(3), ro(3), ro(2), i1, i1, t.float64, ro(1), b1, ro(3), i1, i1, i1, out,
                          t.Array(t.float64, 2, "C"), t.Array(t.float64, 1, "C")),
        "anchor": t.void(ro(3), i1, i1, i1, i8, t.Array(t.float64, 3, "A"), t.Array(t.float64, 2, "A")),
        "states": t.void(ro(2, t.boolean), ro(2, t.boolean), ro(1, t.boolean), i8, i8, t.Array(t.boolean, 2, "C")),
        "paths": t.void(ro(3), t.Array(i8, 2, "A", readonly=True), out),
        "speed": t.void(ro(3), t.float64, t.Array(t.float64, 2, "C")),
        "drop": t.void(ro(2), ro(1), t.Array(t.float64, 2, "A")),
        "bend": t.void(ro(2), ro(2), ro(2), t.Array(t.float64, 2, "C"), t.Array(t.float64, 1, "C")),
        "turn": t.void(ro(2), ro(2), ro(1), i1, t.Array(t.float64, 2, "C")),
    }


# The kernels :func:`warm_up` compiles, by name.  ``ik`` (:func:`chain_ik`)
# is compiled on first ask instead: the tests' reference for :func:`limb_ik`;
# nothing in the package calls it, so no warm-up pays for it.
_PYTHON = {"fk": chain_fk, "ik": chain_ik, "limb": limb_ik, "anchor": anchor_blend, "states": contact_states}
_WARM = ("fk", "limb", "desired", "anchor", "states", "paths", "speed", "drop", "bend", "turn")

_lock = threading.Lock()
_state = {"status": "idle", "fns": {}, "cache": True, "thread": None, "error": None}


def _python(name):
    if name == "desired":
        from . import plant_desired
        return plant_desired.targets_pass
    if name == "paths":
        from . import transfer_paths
        return transfer_paths.path_products
    if name in ("speed", "drop", "bend", "turn"):
        from . import plant_loops
        return {"speed": plant_loops.speed_rows, "drop": plant_loops.drop_rows, "bend": plant_loops.bend_normals,
                "turn": plant_loops.turned_normals}[name]
    return _PYTHON[name]


def _compile():
    try:
        import numba
    except ImportError as e:  # an install without numba: the numpy path
        _state.update(status="unavailable", error=str(e))
        return
    try:
        try:
            fns = _jit(numba, _WARM, True)
        except RuntimeError:  # no writable cache folder ("no locator available")
            fns = _jit(numba, _WARM, False)
            _state["cache"] = False
    except Exception as e:  # noqa: BLE001 - any compiler failure leaves the numpy path
        _state.update(status="failed", error=f"{type(e).__name__}: {e}")
        return
    _state["fns"].update(fns)
    _state["status"] = "ready"


def _jit(numba, names, cache):
    """The compiled kernels ``names`` (a dict by name).  The scalar helpers
    they call are compiled first, once, in their modules (only the compiled
    kernels use them)."""
    from . import plant_desired
    g = globals()
    opts = dict(cache=cache, nogil=True, error_model="numpy")
    for name in ("_qm", "_qr", "_apply", "_left", "_ik_frame"):
        if not hasattr(g[name], "py_func"):  # inlined in numba's IR: ~12% off the IK (no call set-up a frame)
            g[name] = numba.njit(inline="always", **opts)(g[name])
    if not hasattr(plant_desired.nan_max, "py_func"):
        plant_desired.nan_max = numba.njit(**opts)(plant_desired.nan_max)
    sigs = _signatures(numba)
    return {name: numba.njit(sigs[name], boundscheck=False, **opts)(_python(name)) for name in names}


def warm_up(block: bool = False) -> None:
    """Compile (or load from numba's on-disk cache) the contacts kernels
    once, in a background thread (``block``: wait for it).  Nothing when
    kernels are off (:func:`.kernels.enabled`)."""
    from .kernels import start_compile
    start_compile(_state, _lock, _compile, "morphplayer-plant-kernel", block)


def wait(timeout: float | None = None) -> bool:
    """Wait for a compile started by :func:`warm_up`; True when ready."""
    from .kernels import wait_for
    return wait_for(_state, timeout)


def kernel(name: str = "fk"):
    """The compiled kernel ``name``, or None (not compiled yet, kernels off,
    or numba unavailable: the numpy path).  Names: ``fk`` :func:`chain_fk`,
    ``limb`` :func:`limb_ik`, ``desired`` :func:`.plant_desired.targets_pass`,
    ``anchor`` :func:`anchor_blend`, ``states`` :func:`contact_states`,
    ``paths`` :func:`.transfer_paths.path_products` (the retarget's direct
    path, compiled here with the rest: every retarget with contacts runs it),
    ``speed`` :func:`.plant_loops.speed_rows`, ``drop`` :func:`.plant_loops.drop_rows`,
    ``bend`` :func:`.plant_loops.bend_normals`, ``turn`` :func:`.plant_loops.turned_normals`,
    and ``ik`` :func:`chain_ik` (compiled on its first ask, once the others are)."""
    from .kernels import enabled
    if not enabled():
        return None
    fns = _state["fns"]
    if name == "ik" and name not in fns and _state["status"] == "ready":
        import numba
        with _lock:
            if name not in fns:
                fns.update(_jit(numba, (name,), _state["cache"]))
    return fns.get(name)


def status() -> dict:
    """``{"status": idle|compiling|ready|unavailable|failed, "error": str|None}``."""
    return {k: _state[k] for k in ("status", "error")}
