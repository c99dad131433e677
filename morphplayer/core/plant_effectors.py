"""IK effectors carried along by a plant (:mod:`.foot_plant`, step 5): a game
rig's IK target (a foot outside its leg's chain, :func:`.contacts.ik_effectors`)
goes back where it sat relative to its leg joint once the leg has been
planted or the pelvis lowered, so the planted clip keeps its IK rig
consistent.  Vectorised over frames; the loop is over effectors (a few)."""
from __future__ import annotations

import numpy as np

from .contacts import chain_world, ik_effectors
from .quat import qconj, qmul, qrot3

__all__ = ["effector_jobs", "place_effectors"]


def effector_jobs(T, placed, moved):
    """``[(e, k, keep, frames (F,) bool)]``: every IK effector ``e`` of ``T``
    (:func:`.contacts.ik_effectors`) to put back on its leg joint ``k``: on the
    frames its chain was planted (``placed``: ``(chain, frames)``) and those
    the pelvis went down (``moved``: the leg goes down, an effector hanging
    from the root would not); ``keep``: it keeps its world rotation (a free
    ``c``, the planted foot)."""
    jobs = {}
    for e, k in ik_effectors(T).items():
        if moved.any():
            jobs[e] = [e, k, False, moved]
    for tc, todo in placed:
        for e in ((tc.c,) if tc.free else ()) + tc.carried:
            job = jobs.setdefault(e, [e, tc.b if (tc.free and e == tc.c) else tc.c, False, np.zeros_like(todo)])
            job[2] = job[2] or (tc.free and e == tc.c)
            job[3] = job[3] | todo
    return [tuple(j) for j in jobs.values() if j[3].any()]


def place_effectors(T, jobs, lr, rp, lp, out):
    """Put IK effectors (``jobs``, :func:`effector_jobs`) back where they
    sat relative to their leg joint ``k`` in ``out`` (the clip before
    planting), on their frames: ``P_e' = P_k' + W_k' W_k^-1 (P_e - P_k)``; a
    ``keep`` effector keeps its world rotation, the others turn with ``k``.
    ``lr (F, J, 4)`` (planted) is written in place; returns the new local
    translations ``(F, J, 3)``."""
    F = lr.shape[0]
    lp = np.broadcast_to(T.offsets, (F, T.num_joints, 3)).copy() if lp is None else lp.copy()
    par = T.parents
    need = sorted({j for e, k, _, _ in jobs for j in (e, k, int(par[e]))})
    Wt, Pt, _, slot = chain_world(T, out.local_rot, out.root_pos, out.local_pos, need)
    W2, P2, _, s2 = chain_world(T, lr, rp, lp, need)
    for e, k, keep, todo in jobs:
        f = np.nonzero(todo)[0]
        q = lambda W, sl, j: W[:, sl[j]][:, f].T  # noqa: E731 - (n, 4) / (n, 3) rows of the frames
        Wk, Pk, We, Pe = q(Wt, slot, k), q(Pt, slot, k), q(Wt, slot, e), q(Pt, slot, e)
        Wk2, Pk2 = q(W2, s2, k), q(P2, s2, k)
        Wp2, Pp2 = q(W2, s2, int(par[e])), q(P2, s2, int(par[e]))
        turn = qmul(Wk2, qconj(Wk))
        pos = Pk2 + qrot3(turn, Pe - Pk)
        rot = We if keep else qmul(turn, We)
        lp[f, e] = qrot3(qconj(Wp2), pos - Pp2)
        lr[f, e] = qmul(qconj(Wp2), rot)
    return lp
