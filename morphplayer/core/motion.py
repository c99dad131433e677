"""Motion: a clip of poses of one skeleton, sampled at a fixed rate.

Shapes (F frames, J joints):
- ``local_rot (F, J, 4)`` float64 wxyz, absolute local rotations (the rest
  rotation is *not* factored out);
- ``root_pos (F, 3)`` root translation (replaces the root's rest offset);
- ``local_pos (F, J, 3)`` optional per-joint translations replacing the rest
  offsets (files that animate translations, meta-skeleton bone lengths);
- ``local_scale (F, J, 3)`` optional animated scale of each joint's frame,
  relative to the rest pose (all ones = rest), along the joint's local axes
  and applied after its rotation (glTF's ``T R S``): it scales the offsets
  of the joint's children and, through the skinning matrices, the mesh it
  carries.  None when nothing scales, so the rigid path pays nothing.
  FK and skinning honour it (:func:`~morphplayer.core.fk.fk_affine`);
  retargeting, the meta-skeleton and the morph read rotations and
  translations only and ignore it.

Rotations may be *deferred*: a loader can pass a :class:`DeferredRotations`
(the shape plus a function that computes the array) and the quaternions are
built on first access of ``local_rot``.  BVH loading does this, so reading a
file costs what parsing its text costs (as in pybvh, which keeps Euler angles)
and work that needs only the skeleton or the frame count (the ``map``
commands, the ``--onto`` skeleton of ``retarget``) never pays the ~6 ms of
float64 trigonometry and copies of a 2752-frame CMU clip.
The first FK or sample pays it once; after that the array is an ordinary
attribute.  The function must return finite rotations of the stated shape: the
loader validates its inputs instead (a BVH's numbers are checked finite).

Timing: frame ``i`` is at time ``i / fps``; the clip lasts
``(F - 1) / fps``.  ``sample(t)`` interpolates (slerp for rotations, lerp for
translations) so players never snap to frames.  ``mode="loop"`` wraps time
modulo the duration (so a cycle whose last frame repeats its first loops
seamlessly, as in three.js); ``"clamp"`` holds the end frames.
"""
from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np

from .skeleton import MAX_COORD, Skeleton
from .quat import qslerp, qnormalize


class MotionError(ValueError):
    pass


class DeferredRotations:
    """``local_rot`` still to be computed: its ``shape`` and a zero-argument
    ``compute`` returning the ``(F, J, 4)`` float64 array (any strides)."""

    __slots__ = ("shape", "compute")

    def __init__(self, shape: tuple, compute):
        self.shape = tuple(shape)
        self.compute = compute


class _LocalRotations:
    """Data descriptor for ``Motion.local_rot``: resolves a
    :class:`DeferredRotations` on first read, once (under a lock), and keeps
    the result."""

    _lock = threading.Lock()  # one for all motions: resolving is rare and short

    def __get__(self, obj, cls=None):
        if obj is None:
            return self
        try:
            v = obj.__dict__["local_rot"]
        except KeyError:
            raise AttributeError("local_rot") from None
        if isinstance(v, DeferredRotations):
            with self._lock:  # a loader thread and the UI may read it first together
                v = obj.__dict__["local_rot"]
                if isinstance(v, DeferredRotations):
                    v = v.compute()
                    obj.__dict__["local_rot"] = v
        return v

    def __set__(self, obj, value):
        obj.__dict__["local_rot"] = value


@dataclass(frozen=True, eq=False, repr=False)
class Motion:
    skeleton: Skeleton
    fps: float
    local_rot: np.ndarray
    root_pos: np.ndarray
    local_pos: np.ndarray | None = None
    name: str = ""
    local_scale: np.ndarray | None = None
    # (F, T) morph-target weights of the character's mesh (glTF "weights"
    # channels, see core.morph_targets), or None: no morph animation.
    morph_weights: np.ndarray | None = None

    def __post_init__(self):
        J = self.skeleton.num_joints
        deferred = self.__dict__["local_rot"]
        if isinstance(deferred, DeferredRotations):
            lr = deferred              # shape checked below, values trusted (see module doc)
        else:
            deferred = None
            lr = np.asarray(self.local_rot, dtype=np.float64)
        rp = np.asarray(self.root_pos, dtype=np.float64)
        if len(lr.shape) != 3 or lr.shape[1:] != (J, 4):
            raise MotionError(f"local_rot has shape {lr.shape}, expected (F, {J}, 4)")
        F = lr.shape[0]
        if F < 1:
            raise MotionError("motion has no frames")
        if rp.shape != (F, 3):
            raise MotionError(f"root_pos has shape {rp.shape}, expected ({F}, 3)")
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise MotionError(f"fps must be a positive number, got {self.fps}")
        lp = None
        if self.local_pos is not None:
            lp = np.asarray(self.local_pos, dtype=np.float64)
            if lp.shape != (F, J, 3):
                raise MotionError(f"local_pos has shape {lp.shape}, expected ({F}, {J}, 3)")
        ls = None
        if self.local_scale is not None:
            ls = np.asarray(self.local_scale, dtype=np.float64)
            if ls.shape != (F, J, 3):
                raise MotionError(f"local_scale has shape {ls.shape}, expected ({F}, {J}, 3)")
        for what, arr in (("rotations", None if deferred else lr), ("root positions", rp), ("joint positions", lp),
                          ("joint scales", ls)):
            if arr is None or not arr.size:
                continue
            # min and max carry any NaN (and show any inf): two passes without
            # the temporaries of isfinite / abs (a clip's arrays are MBs)
            lo, hi = float(arr.min()), float(arr.max())
            if not (np.isfinite(lo) and np.isfinite(hi)):
                f = int(np.argmax(~np.isfinite(arr.reshape(F, -1)).all(axis=1)))
                label = f"motion {self.name!r}" if self.name else "motion"
                raise MotionError(f"{label} has NaN/inf {what} at frame {f}")
            if arr is not lr and max(-lo, hi) > MAX_COORD:
                f = int(np.argmax(np.abs(arr.reshape(F, -1)).max(axis=1)))
                label = f"motion {self.name!r}" if self.name else "motion"
                raise MotionError(f"{label} has {what} of {np.abs(arr[f]).max():.3g} at frame {f}, "
                                  f"beyond the {MAX_COORD:.0e} any motion can have")
        object.__setattr__(self, "local_rot", lr)
        object.__setattr__(self, "root_pos", rp)
        object.__setattr__(self, "local_pos", lp)
        object.__setattr__(self, "local_scale", ls)
        if self.morph_weights is not None:
            mw = np.asarray(self.morph_weights, dtype=np.float64)
            if mw.ndim != 2 or mw.shape[0] != F or not np.all(np.isfinite(mw)):
                raise MotionError(f"morph_weights has shape {mw.shape} (or NaN/inf), expected finite ({F}, T)")
            object.__setattr__(self, "morph_weights", mw)
        object.__setattr__(self, "fps", float(self.fps))

    def __repr__(self) -> str:
        # Not the dataclass repr: that prints every array (and would compute
        # deferred rotations just to show them).
        return (f"Motion({self.name!r}, {self.num_frames} frames at {self.fps:g} fps, "
                f"{self.skeleton.num_joints} joints)")

    def __getstate__(self):
        # pickle / copy: resolve deferred rotations (their function is a closure).
        self.local_rot
        return self.__dict__

    # ------------------------------------------------------------ properties
    @property
    def num_frames(self) -> int:
        return self.root_pos.shape[0]  # not local_rot: that may still be deferred

    @property
    def frame_time(self) -> float:
        return 1.0 / self.fps

    @property
    def duration(self) -> float:
        return (self.num_frames - 1) / self.fps

    @property
    def times(self) -> np.ndarray:
        return np.arange(self.num_frames) / self.fps

    def translations(self) -> np.ndarray:
        """Per-joint translations ``(F, J, 3)`` (offsets where not animated)."""
        F, J = self.num_frames, self.skeleton.num_joints
        t = np.broadcast_to(self.skeleton.offsets, (F, J, 3)).copy() if self.local_pos is None else self.local_pos.copy()
        t[:, 0] = self.root_pos
        return t

    def translated_joints(self, rel_tol: float = 1e-9) -> np.ndarray:
        """``(J,)`` bool: joints whose translation moves off its rest offset in
        some frame, by more than ``rel_tol`` of the skeleton's size (relative,
        so a rig in centimetres and one in metres are judged alike).  The root
        counts through ``local_pos`` only; its path is ``root_pos``."""
        J = self.skeleton.num_joints
        if self.local_pos is None:
            return np.zeros(J, bool)
        tol = rel_tol * self.skeleton.size()
        return np.any(np.abs(self.local_pos - self.skeleton.offsets) > tol, axis=(0, 2))

    # -------------------------------------------------------------- sampling
    def frame_coords(self, t, mode: str = "clamp"):
        """Times -> (i0, i1, alpha): the two frames around each time and the blend."""
        t = np.asarray(t, dtype=np.float64)
        F = self.num_frames
        if F == 1:
            z = np.zeros(t.shape, np.int64)
            return z, z, np.zeros(t.shape)
        f = t * self.fps
        if mode == "loop":
            f = np.mod(f, F - 1)
        elif mode == "clamp":
            f = np.clip(f, 0.0, F - 1)
        else:
            raise ValueError(f"unknown sample mode {mode!r} (clamp or loop)")
        i0 = np.minimum(np.floor(f).astype(np.int64), F - 2)
        return i0, i0 + 1, f - i0

    def sample(self, t, mode: str = "clamp"):
        """Pose(s) at time(s) ``t`` seconds.

        Returns ``(local_rot (..., J, 4), root_pos (..., 3), local_pos (..., J, 3) | None)``
        where ``...`` is the shape of ``t``.
        """
        i0, i1, a = self.frame_coords(t, mode)
        lr = qslerp(self.local_rot[i0], self.local_rot[i1], a[..., None])
        aa = a[..., None]
        rp = self.root_pos[i0] * (1 - aa) + self.root_pos[i1] * aa
        lp = None
        if self.local_pos is not None:
            lp = self.local_pos[i0] * (1 - aa[..., None]) + self.local_pos[i1] * aa[..., None]
        return lr, rp, lp

    def sample_scale(self, t, mode: str = "clamp"):
        """Animated joint scales ``(..., J, 3)`` at time(s) ``t`` (lerp between
        frames, as :meth:`sample`), or None when the clip scales nothing."""
        if self.local_scale is None:
            return None
        i0, i1, a = self.frame_coords(t, mode)
        aa = a[..., None, None]
        return self.local_scale[i0] * (1 - aa) + self.local_scale[i1] * aa

    def sample_morph(self, t, mode: str = "clamp"):
        """Morph weights ``(..., T)`` at time(s) ``t`` (lerp between frames,
        as glTF's LINEAR weights), or None when the clip has none."""
        if self.morph_weights is None:
            return None
        i0, i1, a = self.frame_coords(t, mode)
        aa = a[..., None]
        return self.morph_weights[i0] * (1 - aa) + self.morph_weights[i1] * aa

    def resampled(self, fps: float) -> "Motion":
        """The same clip at (about) another frame rate: ``round(duration * fps)
        + 1`` frames spread evenly from the first frame to the last, so the
        duration and both end frames are kept exactly and a loop stays
        seamless; the rate is adjusted to fit (within half a frame per clip).
        Snapping to exactly ``fps`` instead would end the clip short of its
        last frame, a pop at every loop."""
        fps = float(fps)
        n = resample_count(self.duration, fps)
        rate = fit_rate(self.duration, n, fps)
        t = np.minimum(np.arange(n) / rate, self.duration)
        lr, rp, lp = self.sample(t)
        return Motion(self.skeleton, rate, lr, rp, lp, self.name, self.sample_scale(t), self.sample_morph(t))

    def slice(self, start: int, stop: int | None = None) -> "Motion":
        s = slice(start, stop)
        return Motion(self.skeleton, self.fps, self.local_rot[s], self.root_pos[s],
                      None if self.local_pos is None else self.local_pos[s], self.name,
                      None if self.local_scale is None else self.local_scale[s],
                      None if self.morph_weights is None else self.morph_weights[s])

    def normalized(self) -> "Motion":
        """Copy with re-normalised quaternions (after lossy edits)."""
        return Motion(self.skeleton, self.fps, qnormalize(self.local_rot), self.root_pos,
                      self.local_pos, self.name, self.local_scale, self.morph_weights)


def resample_count(duration: float, fps: float) -> int:
    """Frames for a clip of ``duration`` seconds at about ``fps``:
    ``round(duration * fps) + 1``, and at least 2 when it lasts at all (so
    a clip shorter than half a frame keeps both its ends)."""
    n = int(round(duration * fps)) + 1
    return max(n, 2) if duration > 0 else 1


def nominal_rate(rate: float) -> float:
    """The whole rate a fitted rate came from (29.65 -> 30, see
    :meth:`Motion.resampled`) when within 2% of it; other rates as they are."""
    r = round(float(rate))
    return float(r) if r >= 1 and abs(rate - r) <= 0.02 * r else float(rate)


def fit_rate(duration: float, frames: int, fps: float) -> float:
    """The rate that puts ``frames`` evenly spaced frames exactly on
    ``[0, duration]`` (``fps`` itself for a single frame or no duration)."""
    if frames < 2 or not duration > 0:
        return float(fps)
    return (frames - 1) / float(duration)


# Installed after the dataclass is made: its generated __init__ then stores
# ``local_rot`` through the descriptor (object.__setattr__ honours data
# descriptors), and every read goes through it.
Motion.local_rot = _LocalRotations()


def rest_motion(skel: Skeleton, frames: int = 1, fps: float = 30.0) -> Motion:
    """A clip that holds the rest pose."""
    lr = np.broadcast_to(skel.rest_rot, (frames, skel.num_joints, 4)).copy()
    rp = np.broadcast_to(skel.offsets[0], (frames, 3)).copy()
    return Motion(skel, fps, lr, rp)
