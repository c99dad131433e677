"""The alignment pose of a character: its rest pose, a chosen frame, or auto.

Alignment and transfer (:mod:`.alignment`, :mod:`.retarget`) work from a
skeleton's rest pose.  A chosen frame becomes the rest pose of a *re-posed*
skeleton (:func:`reposed`: rest local rotations set from that frame, names,
hierarchy and offsets kept), and the clip is re-wrapped on it
(:func:`with_align_pose`): local rotations are absolute, so the motion is
unchanged and only what "rest" means moves.  Writers use the file's own
skeleton, so written files keep their real rest pose.

``auto`` keeps the rest pose unless it is degenerate (:func:`degenerate_rest`),
judged from geometry only:

- *one axis*: three quarters of the bone length lie along one line (a
  quadruped modelled with every chain pointing forward, a flat fish);
- *collapsed limbs*: at a joint where three or more chains branch off, the
  chains all point within 25 degrees of each other;
- *folded*: the rest pose's end effectors are much closer to the body than
  in the clip's frames (limbs hanging or folded while the clip spreads them).

It then uses :func:`representative_frame`: among the half of the frames
closest to the clip's mean pose (bone directions in the body's own heading
frame), the most spread one (end effectors farthest from the body root), so a
neutral, open pose that the clip really shows.
"""
from __future__ import annotations

import numpy as np

from .skeleton import Skeleton
from .quat import qconj, qrot

__all__ = ["parse_align_pose", "degenerate_rest", "representative_frame", "reposed", "with_align_pose",
           "choose_align_pose"]

MAX_FRAMES = 512  # frames examined (evenly spaced): a representative pose needs no more


def parse_align_pose(value):
    """``"rest"`` | ``"auto"`` | a frame index (int or digits) -> ``"rest"``,
    ``"auto"`` or an ``int``; ValueError otherwise."""
    if isinstance(value, bool):
        raise ValueError(f"align pose must be rest, auto or a frame number, not {value!r}")
    if isinstance(value, (int, np.integer)) or (isinstance(value, float) and float(value).is_integer()):
        f = int(value)
    else:
        s = str(value).strip()
        if s in ("rest", "auto"):
            return s
        try:
            f = int(s)
        except ValueError:
            raise ValueError(f"align pose must be rest, auto or a frame number, not {value!r}") from None
    if f < 0:
        raise ValueError(f"align pose frame must not be negative, not {f}")
    return f


def _bones(skel: Skeleton, wp: np.ndarray):
    """``(..., J-1, 3)`` bone vectors parent -> joint and ``(J-1,)`` their
    rest lengths (joints 1..J-1)."""
    return wp[..., 1:, :] - wp[..., skel.parents[1:], :], np.linalg.norm(skel.offsets[1:], axis=1)


def _leaves(skel: Skeleton) -> np.ndarray:
    has_child = np.zeros(skel.num_joints, bool)
    has_child[skel.parents[1:]] = True
    return np.nonzero(~has_child)[0]


def _body_root(skel: Skeleton) -> int:
    """The first joint from the root with two or more children (the pelvis)."""
    counts = np.bincount(skel.parents[1:], minlength=skel.num_joints)
    multi = np.nonzero(counts >= 2)[0]
    return int(multi[0]) if multi.size else 0


def _spread(skel: Skeleton, wp: np.ndarray) -> np.ndarray:
    """``(...,)`` mean distance of the end effectors from the body root."""
    leaves = _leaves(skel)
    r = _body_root(skel)
    return np.linalg.norm(wp[..., leaves, :] - wp[..., r:r + 1, :], axis=-1).mean(axis=-1)


def _one_axis(skel: Skeleton, wp: np.ndarray) -> float:
    """Fraction of the bone length within 15 degrees of the dominant line."""
    b, ln = _bones(skel, wp)
    keep = ln > 1e-9 * max(skel.size(), 1e-12)
    if keep.sum() < 3:
        return 0.0
    d = b[keep] / np.linalg.norm(b[keep], axis=1, keepdims=True)
    w = ln[keep]
    # Dominant line: top eigenvector of the length-weighted direction tensor.
    M = (d * w[:, None]).T @ d
    u = np.linalg.eigh(M)[1][:, -1]
    return float(w[np.abs(d @ u) >= np.cos(np.radians(15.0))].sum() / w.sum())


def _collapsed_joint(skel: Skeleton, wp: np.ndarray):
    """A joint where three or more child chains branch and all point within
    25 degrees of each other at rest, or None."""
    J = skel.num_joints
    anc = skel.ancestors()
    size = skel.size()
    for j in range(J):
        kids = skel.children(j)
        if len(kids) < 3:
            continue
        dirs = []
        for k in kids:
            members = np.nonzero(anc[k] | (np.arange(J) == k))[0]
            far = members[np.argmax(np.linalg.norm(wp[members] - wp[j], axis=1))]
            v = wp[far] - wp[j]
            n = np.linalg.norm(v)
            if n > 0.15 * size:  # limbs, not digits (five toes point one way)
                dirs.append(v / n)
        if len(dirs) >= 3:
            D = np.array(dirs)
            if np.min(D @ D.T) >= np.cos(np.radians(25.0)):
                return j
    return None


def degenerate_rest(motion) -> str | None:
    """Why ``motion``'s rest pose is no pose to align on (module docstring),
    or None when it is fine."""
    skel = motion.skeleton
    _, wp = skel.rest_world()
    frac = _one_axis(skel, wp)
    if frac >= 0.75:
        return f"{frac:.0%} of the bone length lies along one axis at rest"
    j = _collapsed_joint(skel, wp)
    if j is not None:
        return f"the chains branching at {skel.names[j]!r} all point one way at rest"
    if motion.num_frames > 1:
        _, fwp = _frames_world(motion)
        rest, frames = float(_spread(skel, wp)), _spread(skel, fwp)
        med = float(np.median(frames))
        if rest < 0.75 * med:
            return (f"the rest pose is folded: end effectors {rest / med:.0%} as far from the body "
                    f"as in the clip's median frame")
    return None


def _frames_world(motion):
    from .fk import fk
    F = motion.num_frames
    idx = np.unique(np.linspace(0, F - 1, min(F, MAX_FRAMES)).round().astype(np.int64))
    lp = None if motion.local_pos is None else motion.local_pos[idx]
    wr, wp = fk(motion.skeleton, motion.local_rot[idx], motion.root_pos[idx], lp)
    return idx, wp


def representative_frame(motion) -> int:
    """A neutral, open frame of the clip (module docstring): a frame index."""
    from .fk import fk
    skel = motion.skeleton
    F = motion.num_frames
    if F == 1:
        return 0
    idx = np.unique(np.linspace(0, F - 1, min(F, MAX_FRAMES)).round().astype(np.int64))
    lp = None if motion.local_pos is None else motion.local_pos[idx]
    wr, wp = fk(skel, motion.local_rot[idx], motion.root_pos[idx], lp)
    r = _body_root(skel)
    b, ln = _bones(skel, wp)
    # Bone directions in the body root's frame: a figure walking a circle
    # holds the same pose whatever its heading.
    local = qrot(qconj(wr[:, r:r + 1]), b)
    nrm = np.linalg.norm(local, axis=-1, keepdims=True)
    d = np.where(nrm > 0, local / np.maximum(nrm, 1e-300), 0.0)
    mean = d.mean(axis=0)
    mean /= np.maximum(np.linalg.norm(mean, axis=-1, keepdims=True), 1e-12)
    w = ln / max(ln.sum(), 1e-300)
    dev = (np.arccos(np.clip((d * mean).sum(-1), -1.0, 1.0)) * w).sum(-1)  # (N,) weighted mean angle
    neutral = dev <= np.median(dev)
    spread = np.where(neutral, _spread(skel, wp), -np.inf)
    return int(idx[int(np.argmax(spread))])


def reposed(skel: Skeleton, local_rot: np.ndarray, local_pos: np.ndarray | None = None) -> Skeleton:
    """``skel`` with rest local rotations ``local_rot (J, 4)`` and, given
    ``local_pos (J, 3)``, the frame's joint translations as offsets (the
    root's offset kept); names, hierarchy, end sites and units kept."""
    offsets = None
    if local_pos is not None:
        offsets = np.array(local_pos, np.float64)
        offsets[0] = skel.offsets[0]
    return skel.with_rest_rot(np.asarray(local_rot, np.float64), offsets)


def with_align_pose(motion, frame: int):
    """``motion`` on a skeleton re-posed at ``frame`` (the same clip): the
    frame's rotations and its animated translations, so a joint the clip moves
    by translation (a game rig's IK-held foot) is where the frame has it."""
    from .motion import Motion
    if not 0 <= frame < motion.num_frames:
        raise ValueError(f"align pose frame {frame} is not a frame of the clip (0..{motion.num_frames - 1})")
    skel = reposed(motion.skeleton, motion.local_rot[frame],
                   None if motion.local_pos is None else motion.local_pos[frame])
    return Motion(skel, motion.fps, motion.local_rot, motion.root_pos, motion.local_pos, motion.name)


def choose_align_pose(motion, setting="rest"):
    """``(motion on its alignment pose, frame or None, note)`` for a setting
    (:func:`parse_align_pose`).  ``frame`` None: the rest pose is kept."""
    s = parse_align_pose(setting)
    if s == "rest":
        return motion, None, "rest pose"
    if s == "auto":
        why = degenerate_rest(motion)
        if why is None:
            return motion, None, "rest pose (auto: it is a usable pose)"
        f = representative_frame(motion)
        return with_align_pose(motion, f), f, f"frame {f} (auto: {why})"
    return with_align_pose(motion, s), s, f"frame {s}"
