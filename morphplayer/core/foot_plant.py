"""Keep a retargeted figure's effectors planted where its source's are (a post-transfer step).

:func:`plant_contacts` takes the retarget's output (a :class:`Motion` on the
target skeleton, canonical frame: Y up), the source clip it came from and the
bound mapping between them, and returns the output with its feet (toes, paws,
hands on the floor) held still over the frames its source's are:

1. **Contacts on the source** (:func:`.contacts.detect_contacts`): per
   effector point of each source limb (:func:`.contacts.limb_chains`).
2. **Which target limb**: a target limb takes the contacts of the source limb
   that drives its deepest mapped joint (tip, ankle, knee, hip: through the
   map's pairs, so a map that crosses limbs is followed); ankle from ankle,
   tip from tip (a target without a tip takes the source's ankle and tip
   contacts on its ankle).  A target effector that never comes near its own
   floor in the retargeted clip (clearance above ``reach`` hip heights, as in
   the detection) is not planted: a man's hands driven by a dog's paws swing
   in the air, they are not pinned there.
3. **Where**: each contact run gets one horizontal anchor, the mean of the
   target effector's retargeted positions over the run (the source's plant
   carried over by the retarget's scaled transfer, its drift averaged out);
   heights stay the retarget's (a heel rising keeps rising).  The
   desired position blends from the retargeted one to the anchor with weights
   that are 1 over the run and ease (smoothstep) to 0 over ``blend`` seconds
   either side (never past the neighbouring run: then the two anchors share
   the frames between, normalised, so the foot travels from one plant to the
   next without a pop).  A limb with a tip holds its ankle by the ankle's
   contact first, and by its tip's where only the tip is down (heel off: the
   ankle goes where the planted tip puts it, the foot keeping its
   orientation); where both are down the foot also turns about the vertical
   through the ankle to point its tip at the tip's anchor (a yaw only: the
   foot's pitch stays the retarget's).  No effector goes below the floor: the
   ankle's desired height is at least the floor plus its height above its tip.
4. **Pelvis**: where a planted limb cannot reach its anchor, the body root is
   lowered just enough (per frame, then a running maximum and a moving
   average over the blend window, which keeps it at least the need, smooth).
5. **IK** (:mod:`.two_bone_ik`): hip and knee turn to put the ankle on its
   desired position, the knee in its own plane, the ankle keeping its world
   rotation (but for the yaw of step 3); bone lengths are untouched.  Frames and limbs that need nothing
   keep their rotations bit for bit.

Floors: the source's is :func:`.contacts.floor_height` of the source, the
target's the same measure on the retargeted clip (the retarget puts its median
lowest point on the source's ground).  Everything is vectorised over frames;
the loops are over limbs (a handful).  numpy/scipy only.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import maximum_filter1d, uniform_filter1d

from .contacts import (ContactSettings, chain_world, detect_contacts, effector_points, floor_height, limb_chains,
                       percentile_rows, runs)
from .correspondence import BoundMapping
from .motion import DeferredRotations, Motion
from .plant_effectors import effector_jobs, place_effectors
from .plant_hints import bend_hint, bend_local, toe_turn
from .plant_kernels import kernel
from .quat import qconj, qrot3
from .two_bone_ik import apply_chain_cm, solve_two_bone_cm

__all__ = ["PlantResult", "plant_contacts", "plant_chains", "plant_weights", "desired_targets", "BLEND_SECONDS"]

BLEND_SECONDS = 0.2  # ease in / out of a plant: long enough not to pop, short next to a step


@dataclass
class PlantResult:
    """What :func:`plant_contacts` did.  ``motion``: the planted clip;
    ``source_points (E,)``, ``source_contacts (F, E)``: the source's effector
    joints and their contacts; ``target_points (Et,)``,
    ``target_contacts (F, Et)``, ``weights (F, Et)``: the target's effector
    joints, the frames each is planted and how much; ``drop (F,)``: how far the
    body root was lowered; ``source_hip``/``target_hip``: hip heights (the
    target's before planting) and ``source_floor``/``target_floor``."""
    motion: Motion
    source_points: np.ndarray
    source_contacts: np.ndarray
    target_points: np.ndarray
    target_contacts: np.ndarray
    weights: np.ndarray
    drop: np.ndarray
    source_hip: float
    target_hip: float
    source_floor: float
    target_floor: float


def _smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def plant_weights(contacts: np.ndarray, ramp: int):
    """Blend weights of contact runs (module doc, step 3).

    contacts: ``(F, E)`` bool; ramp: ease length in frames (>= 1).  Returns
    ``(w_prev, w_next, prev, next)``: ``(F, E)`` weights of the run at or
    before each frame and of the run after it (normalised where both are
    non-zero, summing to at most 1; the run's own weight is 1 inside it), and
    the indices ``(F, E)`` of those runs into :func:`.contacts.runs`' arrays
    (-1 where none)."""
    c = np.asarray(contacts, bool)
    F, E = c.shape
    start, stop, col = runs(c)
    R = len(start)
    ids = np.arange(R)
    mark = np.full((F, E), -1, np.int64)
    mark[start, col] = ids
    prev = np.maximum.accumulate(mark, axis=0)          # last run started at or before f
    nmark = np.where(mark >= 0, mark, R)
    nxt = np.minimum.accumulate(nmark[::-1], axis=0)[::-1]  # first run starting at or after f
    f = np.arange(F)[:, None]
    has_p, has_n = prev >= 0, nxt < R
    pi, ni = np.where(has_p, prev, 0), np.where(has_n, nxt, 0)
    last_p = stop[pi] - 1 if R else np.zeros((F, E), np.int64)
    first_n = start[ni] if R else np.zeros((F, E), np.int64)
    inside = has_p & (f <= last_p)
    d_p = np.where(inside, 0, f - last_p)
    d_n = first_n - f
    nxt = np.where(inside, -1, np.where(has_n, nxt, -1))
    # The gap between the two runs bounds both ramps: a run's weight is 0 on its neighbour.
    gap = np.where(has_p & has_n & ~inside, first_n - last_p, ramp)
    r = np.minimum(ramp, gap).astype(np.float64)
    w_p = np.where(has_p, _smoothstep(1.0 - d_p / r), 0.0)
    w_n = np.where(nxt >= 0, _smoothstep(1.0 - d_n / r), 0.0)
    s = w_p + w_n
    over = s > 1.0
    w_p = np.where(over, w_p / np.where(over, s, 1.0), w_p)
    w_n = np.where(over, w_n / np.where(over, s, 1.0), w_n)
    return w_p, w_n, np.where(has_p, prev, -1), nxt


def _anchored(pos, contacts, ramp, out=None):
    """``(correction (F, E, 3), weight (F, E))``: the blend towards each run's
    anchor (the mean position over the run) of ``pos (F, E, 3)``; written
    into ``out`` (those two arrays, any strides) where compiled."""
    F, E = contacts.shape
    start, stop, col = runs(contacts)
    fn = kernel("anchor")
    if fn is not None:  # compiled (.plant_kernels): the same weights and anchors, one pass a column
        corr, wsum = (np.empty((F, E, 3)), np.empty((F, E))) if out is None else out
        fn(np.asarray(pos, np.float64), start.astype(np.int64), stop.astype(np.int64), col.astype(np.int64),
           int(ramp), corr, wsum)
        return corr, wsum
    cs = np.concatenate([np.zeros((1, E, 3)), np.cumsum(pos, axis=0)])
    anchors = (cs[stop, col] - cs[start, col]) / (stop - start)[:, None] if len(start) else np.zeros((1, 3))
    w_p, w_n, pi, ni = plant_weights(contacts, ramp)
    A_p = anchors[np.maximum(pi, 0)]
    A_n = anchors[np.maximum(ni, 0)]
    corr = w_p[..., None] * (A_p - pos) + w_n[..., None] * (A_n - pos)
    corr[..., 1] = 0.0  # horizontal: the retarget's heights are the figure's own (a heel rising)
    return corr, w_p + w_n


def desired_targets(P, corr, wsum, chain_cols, Pt, slot, t_floor, k=None):
    """Steps 3-4 (module doc) for the limbs ``chain_cols`` (``(chain, column
    of c, column of tip or -1)``): ``D (F, n, 3)`` the ankles' desired
    positions (the ankle's plant, else the tip's; never below the floor plus
    the ankle's height above its tip), ``W (F, n)`` their weights, ``need
    (F,)`` the body root's drop the weighted limbs need to reach them.
    ``P (F, E, 3)`` the effectors' retargeted positions, ``corr``/``wsum``
    their plants (:func:`_anchored`), ``Pt``/``slot`` the limbs' FK rows
    (:func:`.contacts.chain_world`), ``k (F,)`` a strength (plants faded in
    and out) or None.  Compiled in one pass where the kernels are
    (:func:`.plant_desired.targets_pass`, the same values bit for bit)."""
    F, nC = P.shape[0], len(chain_cols)
    D = np.empty((F, nC, 3))
    W = np.zeros((F, nC))
    need = np.zeros(F)
    dk = kernel("desired")
    if dk is not None:
        rows = lambda js: np.array([slot[j] for j in js], np.int64)  # noqa: E731
        dk(P, corr, wsum, np.array([kc for _, kc, _ in chain_cols], np.int64),
           np.array([kt for _, _, kt in chain_cols], np.int64), float(t_floor),
           np.zeros(0) if k is None else np.asarray(k, np.float64), k is not None, Pt,
           rows(tc.a for tc, _, _ in chain_cols), rows(tc.b for tc, _, _ in chain_cols),
           rows(tc.c for tc, _, _ in chain_cols), D, W, need)
        return D, W, need
    for i, (tc, kc, kt) in enumerate(chain_cols):
        D[:, i] = P[:, kc] + corr[:, kc]
        W[:, i] = wsum[:, kc]
        lift = 0.0
        if kt >= 0:
            D[:, i] += (1.0 - wsum[:, kc])[:, None] * corr[:, kt]
            W[:, i] = np.maximum(W[:, i], wsum[:, kt])
            lift = np.maximum(P[:, kc, 1] - P[:, kt, 1], 0.0)  # the tip stays above the floor too
        floor_y = np.maximum(D[:, i, 1], t_floor + lift)
        D[:, i, 1] = floor_y if k is None else np.where(k > 0.0, floor_y, D[:, i, 1])
    # 4. pelvis: lowered where a planted limb cannot reach
    for i, (tc, kc, kt) in enumerate(chain_cols):
        a, b, c = Pt[:, slot[tc.a]], Pt[:, slot[tc.b]], Pt[:, slot[tc.c]]
        Lmax = (np.sqrt(((b - a) ** 2).sum(0)) + np.sqrt(((c - b) ** 2).sum(0))) * (1.0 - 1e-9)
        d = D[:, i].T - a
        hd2 = d[0] ** 2 + d[2] ** 2
        lack = -d[1] - np.sqrt(np.maximum(Lmax * Lmax - hd2, 0.0))
        need = np.maximum(need, np.where(W[:, i] > 0.0, lack, 0.0))
    return D, W, need


def _pair_chains(bound: BoundMapping, src_chains, src_limb_of, tgt_chains):
    """For each target chain: the source chain driving it, or None (module doc, step 2)."""
    by_limb = {ch.limb: ch for ch in src_chains}
    out = []
    for tc in tgt_chains:
        hit = None
        for j in (tc.tip, tc.c, tc.b, tc.a):
            if j >= 0 and bound.tgt_src[j] >= 0:
                hit = by_limb.get(int(src_limb_of[bound.tgt_src[j]]))
                break
        out.append(hit)
    return out


def plant_contacts(out: Motion, source: Motion, bound: BoundMapping, *,
                   settings: ContactSettings | None = None, blend: float = BLEND_SECONDS,
                   hips: tuple | None = None, floor: float | None = None,
                   only=None) -> PlantResult:
    """``out`` (the retarget of ``source`` through ``bound``, same frames) with
    its effectors planted over the source's contact frames (module doc).

    hips: ``(source hip height, target hip height)`` and floor: the ground
    both stand on, where the caller has them (a :class:`.retarget.Retargeter`'s
    ``h_source``, ``h_target`` and ``ground``); else measured here (three more
    FK passes).  only: source joint indices; contacts are detected on those
    effector points alone (all of them when None)."""
    st = settings or ContactSettings()
    S, T = source.skeleton, out.skeleton
    F = out.num_frames
    if source.num_frames != F:
        raise ValueError(f"the output has {F} frames, the source {source.num_frames}")
    src_chains, src_limb_of = limb_chains(S, source)
    tgt_chains, _ = limb_chains(T)
    s_pts = effector_points(src_chains)
    t_pts = effector_points(tgt_chains)
    if hips is None or floor is None:
        from .retarget import hip_height
        s_hip, t_hip = hip_height(source), hip_height(out)
        s_floor, t_floor = floor_height(source), floor_height(out)
    else:
        (s_hip, t_hip), s_floor = (float(h) for h in hips), float(floor)
        t_floor = s_floor  # the retarget puts the output's median lowest point on the source's ground
    t_con = np.zeros((F, len(t_pts)), bool)
    result = PlantResult(out, s_pts, np.zeros((F, len(s_pts)), bool), t_pts, t_con, np.zeros((F, len(t_pts))),
                         np.zeros(F), s_hip, t_hip, s_floor, t_floor)
    if not len(s_pts) or not len(t_pts):
        return result
    # 1. contacts on the source, on the limbs that can reach the floor at all:
    # a point never comes lower than where its limb hangs from, less its path
    # (the rest bone lengths; a clip that animates them is not pruned).
    lo = _prunable(S, source, src_chains, s_floor + st.reach * s_hip)
    live = np.array([not lo[i] for i, ch in enumerate(src_chains) for _ in ch.points], bool)
    s_con = np.zeros((F, len(s_pts)), bool)
    if live.any():
        _, Ps, _, slot_s = chain_world(S, source.local_rot, source.root_pos, source.local_pos, s_pts[live])
        s_con[:, live] = detect_contacts(Ps[:, slot_s[s_pts[live]]].transpose(2, 1, 0), source.fps, s_floor, s_hip, st)
    if only is not None:
        s_con[:, ~np.isin(s_pts, np.asarray(list(only), np.int64))] = False
    result.source_contacts = s_con
    # 2. which target effector takes which source contacts
    col_s = {int(j): k for k, j in enumerate(s_pts)}
    chain_cols, k = [], 0
    for tc, sc in zip(tgt_chains, _pair_chains(bound, src_chains, src_limb_of, tgt_chains)):
        kc, kt = k, (k + 1 if tc.tip >= 0 else -1)
        k += len(tc.points)
        if sc is None:
            continue
        t_con[:, kc] = s_con[:, col_s[sc.c]]
        if sc.tip >= 0:
            if kt >= 0:
                t_con[:, kt] = s_con[:, col_s[sc.tip]]
            else:
                t_con[:, kc] |= s_con[:, col_s[sc.tip]]
        if t_con[:, kc].any() or (kt >= 0 and t_con[:, kt].any()):
            chain_cols.append((tc, kc, kt))
    if not chain_cols:
        return result
    return _plant(out, chain_cols, t_pts, t_con, t_hip, t_floor, st, blend, result)


def plant_chains(out: Motion, chains, contacts, hip: float, floor: float, *,
                 settings: ContactSettings | None = None, blend: float = BLEND_SECONDS,
                 strength=None) -> PlantResult:
    """Plant ``out``'s limbs ``chains`` (:class:`.contacts.LimbChain` s of its
    skeleton) over given ``contacts (F, E)`` of their effector points
    (:func:`.contacts.effector_points` order): steps 3-5 of the module doc,
    for a figure of hip height ``hip`` on a floor at ``floor``.  The result's
    source fields are empty.  ``strength (F,)`` in [0, 1], optional: scales
    the plants' weights and the pelvis drop frame by frame (a morph fades its
    plants in and out with its window); frames where it is 0 are left
    exactly as they are."""
    F = out.num_frames
    t_pts = effector_points(chains)
    t_con = np.array(contacts, bool).reshape(F, len(t_pts))
    cols, k = [], 0
    for ch in chains:
        cols.append((ch, k, k + 1 if ch.tip >= 0 else -1))
        k += len(ch.points)
    result = PlantResult(out, np.zeros(0, np.int64), np.zeros((F, 0), bool), t_pts, t_con,
                         np.zeros((F, len(t_pts))), np.zeros(F), float("nan"), float(hip), float("nan"), float(floor))
    cols = [c for c in cols if t_con[:, c[1]].any() or (c[2] >= 0 and t_con[:, c[2]].any())]
    if not cols:
        return result
    return _plant(out, cols, t_pts, t_con, float(hip), float(floor), settings or ContactSettings(), blend, result,
                  strength)


def _plant(out, chain_cols, t_pts, t_con, t_hip, t_floor, st, blend, result, strength=None):
    """Steps 3-5 (module doc) for ``chain_cols``: ``(chain, column of c,
    column of tip or -1)``; fills and returns ``result``."""
    T, F = out.skeleton, out.num_frames
    # FK of the planted limbs only (and the floor check on every limb that gets contacts).
    joints = [j for tc, _, _ in chain_cols for j in (tc.a, tc.b, tc.c, tc.tip) + tc.carried if j >= 0]
    Wt, Pt, _, slot = chain_world(T, out.local_rot, out.root_pos, out.local_pos, joints)
    cols = np.array([kk for _, kc, kt in chain_cols for kk in ((kc,) if kt < 0 else (kc, kt))])
    P = np.zeros((F, len(t_pts), 3))
    P[:, cols] = Pt[:, slot[t_pts[cols]]].transpose(2, 1, 0)       # retargeted effector positions
    height = (P[:, cols, 1] - t_floor) / max(t_hip, 1e-12)
    keep = np.zeros(len(t_pts), bool)
    keep[cols] = np.maximum(percentile_rows(height, 2.0), 0.0) <= st.reach
    t_con &= keep
    chain_cols = [(tc, kc, kt) for tc, kc, kt in chain_cols if t_con[:, kc].any() or (kt >= 0 and t_con[:, kt].any())]
    if not chain_cols:
        return result
    # 3. desired ankle positions: by the ankle's plant, else by the tip's
    ramp = max(1, int(np.ceil(blend * out.fps - 1e-9)))
    corr = np.zeros((F, len(t_pts), 3))
    wsum = np.zeros((F, len(t_pts)))
    cols = np.array([kk for _, kc, kt in chain_cols for kk in ((kc,) if kt < 0 else (kc, kt))])
    if cols[-1] - cols[0] + 1 == len(cols) and (np.diff(cols) > 0).all():  # a run of columns: views, no gathers
        sl = slice(int(cols[0]), int(cols[-1]) + 1)
        views = corr[:, sl], wsum[:, sl]
        got = _anchored(P[:, sl], t_con[:, sl], ramp, out=views)
        if got[0] is not views[0]:  # the numpy path: new arrays
            corr[:, sl], wsum[:, sl] = got
    else:
        corr[:, cols], wsum[:, cols] = _anchored(P[:, cols], t_con[:, cols], ramp)
    if strength is not None:
        k = np.clip(np.asarray(strength, np.float64).reshape(F), 0.0, 1.0)
        corr *= k[:, None, None]
        wsum *= k[:, None]
    # 3-4: the ankles' desired positions and weights, the pelvis drop each limb needs
    D, W, need = desired_targets(P, corr, wsum, chain_cols, Pt, slot, t_floor, None if strength is None else k)
    drop = np.zeros(F)
    if need.max() > 0.0:
        drop = maximum_filter1d(need, size=2 * ramp + 1, mode="nearest")
        drop = uniform_filter1d(drop, size=2 * (ramp // 2) + 1, mode="nearest")
        drop = np.maximum(drop, need)  # an average of running maxima is >= need already; rounding aside
        if strength is not None:
            drop *= k
    lr = out.local_rot.copy(order="K")  # the retarget's joint-major layout: a memcpy, not a transpose
    rp, lp = out.root_pos, out.local_pos
    moved = drop > 0.0
    if moved.any():
        from .retarget import body_root
        r = body_root(T)
        if r == 0:
            rp = rp.copy()
            rp[:, 1] -= drop
        else:  # the body root's translation, in its parent's frame
            lp = np.broadcast_to(T.offsets, (F, T.num_joints, 3)).copy() if lp is None else lp.copy()
            pr = int(T.parents[r])
            if slot[pr] >= 0:  # an ancestor of the planted limbs: already computed
                Wpar = Wt[:, slot[pr]].T
            else:
                Wq, _, _, sl = chain_world(T, out.local_rot, out.root_pos, out.local_pos, [pr])
                Wpar = Wq[:, sl[pr]].T
            dk = kernel("drop")
            if dk is not None:  # compiled (.plant_loops): qrot3's terms, in place
                dk(Wpar.T, drop, lp[:, r])
            else:
                down = np.zeros((F, 3))
                down[:, 1] = -drop
                lp[:, r] += qrot3(qconj(Wpar), down)
        below = T.ancestors()[r]
    # 5. IK, limb by limb, on the frames that need it (component major: rows stream)
    placed = []  # (chain, frames) whose IK effectors are placed after the solves
    solved = []  # (chain, frames) solved: their joints' rotations are written
    for i, (tc, kc, kt) in enumerate(chain_cols):
        def at(j):  # (3, F) position after the drop
            p = Pt[:, slot[j]]
            if moved.any() and below[j]:
                p = p.copy()
                p[1] -= drop
            return p
        a, b, c = at(tc.a), at(tc.b), at(tc.c)
        if tc.free:  # an effector at b's end, hanging from above the body: it goes down with b
            c = b + (Pt[:, slot[tc.c]] - Pt[:, slot[tc.b]])
        Dc = np.ascontiguousarray(D[:, i].T)
        tip_w = wsum[:, kt] if kt >= 0 else np.zeros(F)
        todo = moved | (np.abs(Dc - c).max(axis=0) > 0.0) | (tip_w > 0.0)
        if not todo.any():
            continue
        solved.append((tc, todo))
        if tc.free or tc.carried:
            placed.append((tc, todo))
        ix = slice(None) if todo.all() else np.nonzero(todo)[0]  # a walk: every frame, no gathers
        lk = kernel("limb")
        if lk is not None:  # compiled (.plant_kernels): hint, toe turn, solve and apply per frame, in place
            fr = np.arange(F) if isinstance(ix, slice) else ix
            local = bend_local(Wt[:, slot[tc.a]], a, b, c)
            bad = np.zeros(len(fr), bool)
            e3 = np.zeros((3, 0))
            lk(a, b, c, Dc, np.zeros(3) if local is None else local, local is not None, kt >= 0,
               Pt[:, slot[tc.tip]] if kt >= 0 else e3, Pt[:, slot[tc.c]], corr[:, kt] if kt >= 0 else e3.T,
               tip_w, Wt, slot[tc.a], slot[tc.b], slot[tc.c], fr, lr, tc.a, tc.b, -1 if tc.free else tc.c, bad)
            if not bad.any():
                continue
            ix = fr[bad]  # degenerate swings: the numpy path below on those frames alone
        wa = Wt[:, slot[tc.a]][:, ix]
        a_, c_, D_ = a[:, ix], c[:, ix], Dc[:, ix]
        hint = bend_hint(Wt[:, slot[tc.a]], a, b, c, wa)
        qc = None
        if kt >= 0:
            # the tip rides on c (a toe below it, or below an IK effector on it): c's path, dropped
            tip = c_ + (Pt[:, slot[tc.tip]] - Pt[:, slot[tc.c]])[:, ix] + (D_ - c_)
            want = Pt[:, slot[tc.tip]][:, ix] + corr[ix, kt].T
            qc = toe_turn(D_, tip, want, tip_w[ix])
        wa, wb, wc = (Wt[:, slot[j]][:, ix] for j in (tc.a, tc.b, tc.c))
        qa, qb = solve_two_bone_cm(a_, b[:, ix], c[:, ix], D_, hint)
        ls = [np.ascontiguousarray(lr[ix, j].T) for j in (tc.a, tc.b, tc.c)]
        la, lb, lc = apply_chain_cm(*ls, wa, wb, wc, qa, qb, qc)
        lr[ix, tc.a], lr[ix, tc.b] = la.T, lb.T
        if not tc.free:  # a free effector is not below b: it is placed below
            lr[ix, tc.c] = lc.T
    jobs = effector_jobs(T, placed, moved)
    if jobs:
        lp = place_effectors(T, jobs, lr, rp, lp, out)
    written = {j for tc, _ in solved for j in (tc.a, tc.b) + (() if tc.free else (tc.c,))} | {e for e, *_ in jobs}
    result.motion = _planted_motion(out, lr, rp, lp, sorted(written))
    weights = np.zeros((F, len(t_pts)))
    for i, (tc, kc, kt) in enumerate(chain_cols):
        weights[:, kc] = W[:, i]
        if kt >= 0:
            weights[:, kt] = wsum[:, kt]
    result.weights = np.clip(weights, 0.0, 1.0)
    result.drop = drop
    return result


def _planted_motion(out, lr, rp, lp, written):
    """The planted clip: rotations ``lr`` (``out``'s, but for the joints
    ``written``), translations ``rp``, ``lp``.  ``out``'s rotations were
    checked when it was made, so only the written joints' are checked here
    (finite: the :class:`Motion` then trusts the rest, as it does a loader's
    :class:`.motion.DeferredRotations`; not finite: the full check, and its
    error).  Root and joint translations are checked as always."""
    trusted = True
    if written:
        rows = lr[:, written]
        trusted = bool(np.isfinite(rows.min()) and np.isfinite(rows.max()))
    rot = DeferredRotations(lr.shape, lambda: lr) if trusted else lr
    return Motion(out.skeleton, out.fps, rot, rp, lp, out.name, out.local_scale)


def _prunable(S, source, chains, height):
    """``(len(chains),)`` bool: chains none of whose points can come below
    ``height`` in any frame of ``source`` (module doc of step 1); computed on
    the joints the limbs hang from alone."""
    out = np.zeros(len(chains), bool)
    if not chains or (source.local_pos is not None and source.translated_joints().any()):
        return out
    att = np.array(sorted({ch.attach for ch in chains}), np.int64)
    _, P, _, slot = chain_world(S, source.local_rot, source.root_pos, None, att)
    low = P[1, slot[att]].min(axis=1)
    lowest = dict(zip(att.tolist(), low.tolist()))
    for i, ch in enumerate(chains):
        out[i] = lowest[ch.attach] - max(ch.reach) > height
    return out
