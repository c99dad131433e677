"""The morph (paper 4): the per-frame blend of two clips on the meta-skeleton.

Weight curves and the transition's timing (:class:`~.plan.TransitionPlan`)
are :mod:`.plan`.

The blend (:class:`MorphRig`, built once per settings, evaluated per frame):
for each meta joint (:mod:`..meta_skeleton`) both sides' meta *local*
rotations ``L_A``, ``L_B`` are made from the two sampled clips (a constant
4x4 "sandwich" per joint and side: ``tr_rot * l * q``), then

- rotation: ``slerp(L_A, L_B, w)`` (in the aligned meta frames);
- bone (the offset from the meta parent, in its frame): direction of
  ``lerp(off_A, off_B, w)``, length ``lerp(len_A, len_B, w)`` exactly (a
  side where the joint does not exist has a zero offset, so one-side bones
  grow from / shrink to nothing along their own direction);
- root position: ``lerp(p_A, Y p_B + T, w)``, B's path re-aligned by one rigid
  transform about the vertical axis (:meth:`MorphRig.realign`: ``T`` puts B's
  top pair -- the hips -- on A's horizontally at the window start, and B's
  ground on A's vertically, a clip's ground being the median over its frames
  of its lowest joint or end site (:func:`..retarget.lowest_points`): files
  whose floors lie at different heights -- MakeHuman's root at the origin,
  its feet 0.9 m below; CMU's feet at 0 -- end with B on A's floor, not
  above or under it; ``Y`` is the mean relative heading of the two hips over
  the window), so the figure neither jumps nor turns;
- FK of the meta-skeleton; then per character a skinning matrix with the
  uniform shrink of the parts the other side lacks (:mod:`.stretch`).  The
  dissolve weights are ``1 - w`` (A) and ``w`` (B).

Evaluation is exact at the ends: with ``w = 0`` the meta joints of A's joints
sit where A's FK puts them, with ``w = 1`` B's where B's does (after ``Y,
T``); clips are sampled by slerp between frames (tabulated per frame pair:
``q(a) = q0 cos(a theta) + v sin(a theta)``, :mod:`.tables`).

Three evaluation paths give the same numbers (tests compare them):
:meth:`MorphRig.pose` the readable one (:mod:`.reference`), the BVH export
and the reference; :meth:`MorphRig.evaluate` for up to
:attr:`MorphRig.SMALL` characters in float64 with few numpy calls
(:mod:`.small`); for crowds, the same blend in float32 with the characters
last (:mod:`.crowd`).
"""
from __future__ import annotations

import numpy as np

from .. import kernels
from ..fk import fk
from ..quat import heading_angle, qconj, qmul
from .crowd import CrowdPath
from .output import RigOutput
from .plan import TransitionPlan
from .reference import ReferencePath
from .small import SmallPath
from .tables import yaw_matrix

__all__ = ["MorphRig"]


class MorphRig(ReferencePath, SmallPath, CrowdPath):
    """The per-frame blend of two clips on a meta-skeleton (module docstring).

    meta: the :class:`MetaSkeleton`; motions: ``(motion_a, motion_b)`` on
    ``meta.a`` / ``meta.b``; loops: sample each clip looping (time modulo its
    duration, the root's horizontal travel per cycle accumulated) or clamped;
    skins: per side ``(joints (K,), inverse_bind (K, 4, 4))`` -- the side's
    joint of each skinned joint (a mesh's own joint order) and its inverse
    bind matrix -- or None for every joint with the rest pose as bind pose.
    Re-alignment ``(yaw, shift)``: :meth:`set_realign` / :meth:`realign`.
    """

    SMALL = 8  # up to this many characters the few-calls path (float64), more the crowd path (float32)

    def evaluate(self, ta, tb, w, skin: bool = True, out: RigOutput | None = None) -> RigOutput:
        """World matrices, bone lengths and skinning matrices of N characters at
        clip times ``ta``, ``tb`` and weights ``w`` (each ``(N,)`` or scalars).

        The compiled kernel (:mod:`..kernels`, float64) evaluates any N once it
        is ready; before that (or without numba) more than :attr:`SMALL`
        characters take the float32 crowd path, fewer the float64 small one.
        ``out`` (an earlier result for the same N) has its arrays overwritten
        instead of new ones allocated, as a renderer that uploads them each
        frame would do (the kernel's and the crowd path's results)."""
        ta = np.asarray(ta, np.float64).reshape(-1)
        tb = np.asarray(tb, np.float64).reshape(-1)
        w = np.asarray(w, np.float64).reshape(-1)
        N = max(ta.shape[0], tb.shape[0], w.shape[0])
        if N == 1:
            return self.evaluate1(float(ta[0]), float(tb[0]), float(w[0]), skin)
        ta, tb, w = (np.broadcast_to(x, (N,)) for x in (ta, tb, w))
        k = kernels.kernel()
        if k is not None:
            return self._run_kernel(k, np.stack([ta, tb, w], axis=1), skin, out)
        if N > self.SMALL:
            return self._run_large(ta, tb, w, skin, out)
        return self._run_small(ta, tb, w, skin)

    def realign(self, plan: TransitionPlan, samples: int = 16) -> tuple:
        """Set and return ``(yaw, shift)`` for ``plan`` (see module docstring)."""
        u = np.linspace(0.0, plan.length, samples)
        ta, tb, _ = plan.times(plan.start + u)
        self.set_realign(0.0, np.zeros(3))
        top = self.meta.top
        wa = self.side_world(0, ta)
        wb = self.side_world(1, tb)
        rel = qmul(wa[0][:, top], qconj(wb[0][:, top]))
        ang = heading_angle(rel)
        yaw = float(np.arctan2(np.sin(ang).mean(), np.cos(ang).mean()))
        pa, pb = wa[1][0, top], wb[1][0, top]
        shift = pa - yaw_matrix(yaw) @ pb
        shift[1] = self.ground(0) - self.ground(1)
        self.set_realign(yaw, shift)
        return self.yaw, self.shift.copy()

    GROUND_FRAMES = 256  # frames a ground is measured on (evenly spaced over longer clips)

    def ground(self, s: int) -> float:
        """Side ``s``'s ground: the median over its clip's frames of its lowest
        joint or end site (module docstring), cached (the clips are fixed)."""
        g = self._ground.get(s)
        if g is None:
            from ..retarget import lowest_points
            m = self.motions[s]
            F = m.num_frames
            idx = np.unique(np.linspace(0, F - 1, min(F, self.GROUND_FRAMES)).round().astype(np.int64))
            sc = getattr(m, "local_scale", None)
            wr, wp = fk(m.skeleton, m.local_rot[idx], m.root_pos[idx],
                        None if m.local_pos is None else m.local_pos[idx],
                        local_scale=None if sc is None else sc[idx])
            g = self._ground[s] = float(np.median(lowest_points(m.skeleton, wr, wp)))
        return g

