"""One side of the morph: a :class:`Character` (clip, optional skinned mesh,
looping, label, alignment pose) and :func:`looks_like_loop`, which decides
looping from the clip itself (:mod:`.session`'s module doc: a clip loops when
its last pose is within 2.5 frame steps of its first)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.motion import Motion
from ..core.quat import qangle


def looks_like_loop(motion: Motion) -> bool:
    """True when the clip's last pose is within 2.5 frame steps of its first
    (rotation angle of the worst joint; root height too)."""
    F = motion.num_frames
    if F < 3:
        return False
    lr = motion.local_rot
    step = np.median(qangle(lr[1:], lr[:-1]).max(axis=1))
    gap = qangle(lr[-1], lr[0]).max()
    dy = abs(motion.root_pos[-1, 1] - motion.root_pos[0, 1])
    dy_step = np.median(np.abs(np.diff(motion.root_pos[:, 1])))
    size = motion.skeleton.size()
    return bool(gap <= 2.5 * step + 1e-3 and dy <= 2.5 * dy_step + 1e-3 * size)


@dataclass(eq=False)
class Character:
    """One side of the morph: its clip, optional skinned mesh, looping, a label.

    ``motion`` is in the canonical frame (Y up, metres); ``placement``
    (:class:`~morphplayer.core.units.Placement`, None: the file was taken as
    it is) records how the file's own frame was converted, and ``file_mesh``
    the mesh as the file has it (for a later change of units or up axis).
    ``align_pose``: the pose alignment uses -- ``"rest"``, ``"auto"``, a
    frame index, or None for the map's setting (else the rest pose); see
    :mod:`morphplayer.core.pose_choice`.  ``base_motion`` is the clip on its
    own rest pose; ``motion`` the same clip on the skeleton re-posed at the
    alignment frame (``align_frame``, None for the rest pose), ``align_note``
    says which and why."""
    motion: Motion
    mesh: object = None
    loop: bool | None = None
    name: str = ""
    placement: object = None
    align_pose: object = None
    file_mesh: object = None

    def __post_init__(self):
        if self.loop is None:
            self.loop = looks_like_loop(self.motion)
        self.loop = bool(self.loop)
        if self.file_mesh is None:
            self.file_mesh = self.mesh
        self.base_motion = self.motion
        self.align_setting, self.align_frame, self.align_note = "rest", None, "rest pose"
        if self.align_pose is not None:
            self.apply_align_pose(self.align_pose)

    def posed(self, setting) -> tuple:
        """``(motion, setting, frame, note)`` for alignment pose ``setting``
        (``"rest"``, ``"auto"`` or a frame), nothing changed; ValueError for a
        bad setting or a frame outside the clip."""
        from ..core.pose_choice import choose_align_pose, parse_align_pose
        setting = parse_align_pose(setting)
        m, f, note = choose_align_pose(self.base_motion, setting)
        return m, setting, f, note

    def apply_align_pose(self, setting) -> None:
        """Use ``setting`` as the alignment pose (see :meth:`posed`)."""
        self.motion, self.align_setting, self.align_frame, self.align_note = self.posed(setting)

    def skin_binding(self, where="<character>"):
        """``(joints (K,), inverse_bind (K, 4, 4))`` of the mesh in the motion's
        skeleton (by joint name), or None without a mesh."""
        if self.mesh is None:
            return None
        from ..core.skinning import mesh_joint_map
        return (mesh_joint_map(self.mesh, self.motion.skeleton, self.name or "character", where),
                np.asarray(self.mesh.inverse_bind, np.float64))
