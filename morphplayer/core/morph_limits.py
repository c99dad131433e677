"""Joint limits for the morph: the meta-skeleton's joints held to what the two bodies do.

In the window of a morph each meta joint's rotation is a blend of the two
clips (``slerp(L_A, L_B, w)``, or B with A's offset decaying under
inertialization): a rotation neither figure takes on its own.  The limits of
a meta joint (:mod:`.joint_limits`) are derived from both sides' own poses in
the meta frames -- every frame of A's clip as side A shows it (``w = 0``),
every frame of B's as side B does (``w = 1``), and both rest poses -- so a
joint may do in the window whatever either figure does in its own clip, plus
the soft margin.  Outside the window each figure plays its own clip and
nothing is limited (the two ends of a morph stay exactly the paper's).

:func:`meta_limits` derives them from a :class:`~.morph.MorphRig`;
:func:`limit_poses` applies them to meta poses ``(N, M, 4)``.
"""
from __future__ import annotations

import numpy as np

from .quat import qidentity, qmul
from .joint_limits import DEFAULT_MARGIN, JointLimits, LimitReport
from .joint_limits_derive import derive_limits, limited_joints, moves

__all__ = ["meta_limits", "limit_poses"]


def _frame_times(motion) -> np.ndarray:
    return np.arange(motion.num_frames, dtype=np.float64) / motion.fps


def meta_limits(rig, margin: float = DEFAULT_MARGIN) -> JointLimits | None:
    """Limits of the meta joints of ``rig`` (a :class:`~.morph.MorphRig`) from
    both clips' own frames, or None where neither clip moves."""
    ma, mb = rig.motions
    if not (moves(ma.local_rot) or moves(mb.local_rot)):
        return None
    La = rig.side_poses(_frame_times(ma), np.zeros(1), sides=(0,))[0][0]
    Lb = rig.side_poses(np.zeros(1), _frame_times(mb), sides=(1,))[0][1]
    skel = rig.meta.skeleton
    samples = [La, Lb] + [_rest_pose(rig.meta, s, m.skeleton) for s, m in enumerate(rig.motions)]
    return derive_limits(skel, samples, margin, joints=limited_joints(skel))


def _rest_pose(meta, s: int, side_skel) -> np.ndarray:
    """``(1, M, 4)``: side ``s``'s rest pose in the meta frames (as
    :meth:`~.morph.MorphRig.side_poses` takes a clip's frames there)."""
    ri = meta.rot_in[s]
    x = np.where((ri >= 0)[:, None], side_skel.rest_rot[np.maximum(ri, 0)], qidentity())
    return qmul(qmul(meta.tr_rot[s], x), meta.q[s])[None]


def limit_poses(limits: JointLimits | None, skel, lr: np.ndarray, where=None):
    """``(lr', report)``: meta local rotations ``lr (N, M, 4)`` limited on the
    rows where ``where (N,)`` is True (default all), the others as they are;
    ``report`` a :class:`~.joint_limits.LimitReport` over all N rows (its
    ``mask (N, M)`` says which meta joint went past on which row)."""
    lr = np.asarray(lr, np.float64)
    N = lr.shape[0]
    if limits is None:
        return lr, LimitReport((), N, np.zeros((N, skel.num_joints), bool))
    rows = np.arange(N) if where is None else np.nonzero(np.asarray(where, bool))[0]
    out = lr.copy()
    if rows.size == 0:
        return out, LimitReport((), N, np.zeros((N, skel.num_joints), bool))
    part, rep = limits.apply(skel, lr[rows])
    out[rows] = part
    mask = np.zeros((N, skel.num_joints), bool)
    mask[rows] = rep.mask
    hits = tuple(type(h)(h.name, h.frames, int(rows[h.first]), int(rows[h.last]), h.degrees) for h in rep.hits)
    return out, LimitReport(hits, N, mask)
