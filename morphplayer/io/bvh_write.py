"""BVH writing: a Motion as a BVH file (:func:`format_bvh`, :func:`write_bvh`).

The semantics are the reader's (:mod:`morphplayer.io.bvh`, which re-exports
these functions): translation then the rotation channels in the order
listed, in degrees.  BVH has no rest rotations, so a motion is first moved
onto joint frames that are the world's at rest (:func:`identity_rest`); the
channel layout is the file's own when it can hold the motion exactly, else
root 6 / others 3 (:func:`default_channels`).  The file is written
atomically (never a partial output).
"""
from __future__ import annotations

import io

import numpy as np

from ..core.motion import Motion
from ..core.skeleton import Skeleton
from ..core.transforms import quat_to_euler
from ..errors import atomic_write


def default_channels(motion: Motion) -> tuple:
    """Channel layout to write: the file's own if known, else root 6 / others 3
    (6 where the motion animates that joint's translation)."""
    skel = motion.skeleton
    if skel.channels is not None and _layout_covers(skel.channels, motion):
        return skel.channels
    rot = ("Zrotation", "Yrotation", "Xrotation")
    pos = ("Xposition", "Yposition", "Zposition")
    moving = motion.translated_joints()
    return tuple(pos + rot if (j == 0 or moving[j]) else rot for j in range(skel.num_joints))


def _layout_covers(channels, motion: Motion) -> bool:
    """True if a channel layout can express the motion exactly."""
    skel = motion.skeleton
    if not any(c.endswith("position") for c in channels[0]) and np.any(
            np.abs(motion.root_pos - skel.offsets[0]) > 1e-9):
        return False
    if motion.local_pos is not None:
        moving = motion.translated_joints()
        for j in np.nonzero(moving)[0][1:] if moving[0] else np.nonzero(moving)[0]:
            if j and len([c for c in channels[j] if c.endswith("position")]) != 3:
                return False
    for chans in channels:
        if len([c for c in chans if c.endswith("rotation")]) != 3:
            return False  # partial rotation channels cannot hold arbitrary rotations
    return True


def identity_rest(motion: Motion) -> Motion:
    """The same world motion on joint frames that are the world's at rest.

    BVH has no rest rotations: its zero-channel pose is its OFFSETs with
    identity rotations.  A glTF skeleton keeps rest rotations, so for each
    joint ``j`` (rest world rotation ``R_j``, parent ``p``) the frame is turned
    by ``inv(R_j)``: local rotations ``R_p l_j inv(R_j)``, offsets, animated
    translations and end sites turned by ``R_p`` (``R_j`` for an end site of
    ``j``).  World positions are unchanged (to rounding) and the rest pose
    becomes the file's: the bind pose, so a reader (alignment, units and up
    detection) sees the figure, not its joint frames' zero pose.  A motion
    whose rest rotations are all identity is returned as it is."""
    from ..core.fk import fk
    from ..core.quat import qconj, qmul, qrot
    skel = motion.skeleton
    rest = np.asarray(skel.rest_rot, np.float64)
    if np.all(np.abs(rest[:, 1:]) == 0.0):
        return motion
    R = fk(skel, rest, skel.offsets[0])[0]                     # (J, 4) rest world rotations
    par = skel.parents
    Rp = np.concatenate([[[1.0, 0.0, 0.0, 0.0]], R[par[1:]]])  # the parent's (identity above the root)
    offsets = qrot(Rp, skel.offsets)
    offsets[0] = skel.offsets[0]
    ends = qrot(R[skel.end_parents], skel.end_offsets) if skel.end_parents.size else skel.end_offsets
    new_skel = Skeleton(skel.names, par, offsets, np.tile([1.0, 0.0, 0.0, 0.0], (skel.num_joints, 1)),
                        skel.end_parents, ends, None, skel.unit, skel.scale_to_m)
    local_rot = qmul(qmul(Rp[None], motion.local_rot), qconj(R)[None])
    local_pos = None
    if motion.local_pos is not None:
        local_pos = qrot(Rp[None], motion.local_pos)
        local_pos[:, 0] = motion.local_pos[:, 0]
    return Motion(new_skel, motion.fps, local_rot, motion.root_pos, local_pos, motion.name)


def format_bvh(motion: Motion, channels: tuple | None = None, precision: int = 6) -> str:
    """The BVH text of ``motion`` (see :func:`write_bvh`)."""
    motion = identity_rest(motion)
    skel = motion.skeleton
    channels = default_channels(motion) if channels is None else tuple(channels)
    F, J = motion.num_frames, skel.num_joints
    trans = motion.translations()
    out = io.StringIO()
    out.write("HIERARCHY\n")
    kids = [[] for _ in range(J)]
    for j in range(1, J):
        kids[skel.parents[j]].append(j)
    ends = [[] for _ in range(J)]
    for e, p in enumerate(skel.end_parents):
        ends[p].append(e)
    fmt = f"{{:.{precision}f}}"

    def vec(v):
        return " ".join(fmt.format(float(x)) for x in v)

    # Iterative DFS so deep skeletons do not hit the recursion limit.
    todo = [("open", 0, 0)]
    while todo:
        op, j, d = todo.pop()
        ind = "\t" * d
        if op == "close":
            out.write(f"{ind}}}\n")
            continue
        if op == "end":
            out.write(f"{ind}End Site\n{ind}{{\n{ind}\tOFFSET {vec(skel.end_offsets[j])}\n{ind}}}\n")
            continue
        kw = "ROOT" if j == 0 else "JOINT"
        out.write(f"{ind}{kw} {skel.names[j]}\n{ind}{{\n")
        out.write(f"{ind}\tOFFSET {vec(skel.offsets[j])}\n")
        out.write(f"{ind}\tCHANNELS {len(channels[j])} {' '.join(channels[j])}\n")
        todo.append(("close", j, d))
        for e in reversed(ends[j]):
            todo.append(("end", e, d + 1))
        for c in reversed(kids[j]):
            todo.append(("open", c, d + 1))
    out.write(f"MOTION\nFrames: {F}\nFrame Time: {1.0 / motion.fps:.7g}\n")
    cols = []
    by_order: dict[str, list[int]] = {}
    for j, chans in enumerate(channels):
        axes = "".join(c[0].upper() for c in chans if c.endswith("rotation"))
        if axes:
            by_order.setdefault(axes, []).append(j)
    euler = {}
    for axes, joints in by_order.items():
        e = quat_to_euler(axes, motion.local_rot[:, joints])  # (F, n, k)
        for k, j in enumerate(joints):
            euler[j] = e[:, k]
    for j, chans in enumerate(channels):
        ri = 0
        for c in chans:
            if c.endswith("position"):
                cols.append(trans[:, j, "XYZ".index(c[0].upper())])
            else:
                cols.append(euler[j][:, ri])
                ri += 1
    data = np.stack(cols, axis=1) if cols else np.zeros((F, 0))
    data = np.where(np.abs(data) < 0.5 * 10.0 ** -precision, 0.0, data)  # no "-0.000000"
    line_fmt = " ".join([fmt] * data.shape[1]) + "\n"
    out.write("".join(line_fmt.format(*row) for row in data.tolist()))
    return out.getvalue()


def write_bvh(path, motion: Motion, channels: tuple | None = None, precision: int = 6) -> None:
    """Write ``motion`` as BVH, atomically (temporary file, then rename).

    Rest rotations that are not identity (glTF skeletons) cannot be stored in
    BVH's hierarchy; they are baked into the OFFSETs and channels
    (:func:`identity_rest`), so the animation is exact and the file's
    zero-channel pose is the skeleton's rest (bind) pose.
    """
    text = format_bvh(motion, channels, precision)
    with atomic_write(path, "w") as f:
        f.write(text)

