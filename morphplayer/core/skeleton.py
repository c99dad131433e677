"""Skeleton: an immutable joint hierarchy with its rest pose.

Shapes (J joints, E end sites):
- ``names (J,)`` unique strings;
- ``parents (J,)`` int, depth-first order: ``parents[j] < j``, root ``-1``
  (exactly one root; a file with several roots is given a synthetic one by
  its loader);
- ``offsets (J, 3)`` float64 rest translations relative to the parent
  (for the root: its rest position in the skeleton's space);
- ``rest_rot (J, 4)`` float64 wxyz rest local rotations (identity for BVH,
  the node rotation of the bind pose for glTF);
- ``end_parents (E,)`` / ``end_offsets (E, 3)``: BVH End Sites (or glTF leaf
  tips), offsets relative to their parent joint.

``channels`` optionally records the BVH channel layout of each joint (e.g.
``("Xposition", "Yposition", "Zposition", "Zrotation", "Yrotation",
"Xrotation")``) so a file written back keeps its layout; ``unit`` records the
length unit (``"cm-ish CMU units"``, ``"m"``...) and ``scale_to_m`` the factor
to metres when known.

Build-time work (validation, depth levels used by vectorised FK) happens once
in ``__post_init__``; everything else reads precomputed arrays.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .fk import fk, fk_single
from .quat import qconj, qidentity, qrot, qmul

# Largest coordinate (in the file's units) a skeleton or motion may hold: a
# finite 1e308 overflows to inf in the first sum of squares, so bound values
# where every later product (lengths squared, covariances, 1e4 joints summed)
# stays finite; 1e12 m is beyond the solar system.
MAX_COORD = 1e12
MAX_DEPTH = 256  # deeper than any real skeleton; loaders refuse deeper files


class SkeletonError(ValueError):
    """A skeleton that violates the invariants above."""


@dataclass(frozen=True, eq=False)
class Skeleton:
    names: tuple
    parents: np.ndarray
    offsets: np.ndarray
    rest_rot: np.ndarray = None
    end_parents: np.ndarray = None
    end_offsets: np.ndarray = None
    channels: tuple | None = None
    unit: str = ""
    scale_to_m: float | None = None
    # Derived in __post_init__:
    levels: tuple = field(init=False, repr=False)
    depth: np.ndarray = field(init=False, repr=False)
    index: dict = field(init=False, repr=False)

    def __post_init__(self):
        names = tuple(str(n) for n in self.names)
        parents = np.asarray(self.parents, dtype=np.int64).reshape(-1)
        J = len(names)
        if J == 0:
            raise SkeletonError("skeleton has no joints")
        if parents.shape != (J,):
            raise SkeletonError(f"parents has {parents.shape[0]} entries for {J} joints")
        if parents[0] != -1 or np.any(parents[1:] < 0):
            raise SkeletonError("joint 0 must be the only root (parent -1)")
        if np.any(parents[1:] >= np.arange(1, J)):
            bad = int(np.nonzero(parents[1:] >= np.arange(1, J))[0][0]) + 1
            raise SkeletonError(f"joint {names[bad]!r} comes before its parent (need depth-first order)")
        if len(set(names)) != J:
            seen, dup = set(), None
            for n in names:
                if n in seen:
                    dup = n
                    break
                seen.add(n)
            raise SkeletonError(f"joint name {dup!r} is used twice")
        offsets = np.asarray(self.offsets, dtype=np.float64).reshape(J, 3)
        rest_rot = qidentity(J) if self.rest_rot is None else np.asarray(self.rest_rot, np.float64).reshape(J, 4)
        if not (np.all(np.isfinite(offsets)) and np.all(np.isfinite(rest_rot))):
            raise SkeletonError("skeleton rest pose holds NaN or infinity")
        if offsets.size and np.abs(offsets).max() > MAX_COORD:
            j = int(np.argmax(np.abs(offsets).max(axis=1)))
            raise SkeletonError(f"offset of joint {names[j]!r} is {np.abs(offsets[j]).max():.3g}, beyond the "
                                f"{MAX_COORD:.0e} any skeleton can have (sums and squares would overflow)")
        end_parents = np.zeros(0, np.int64) if self.end_parents is None else np.asarray(self.end_parents, np.int64).reshape(-1)
        end_offsets = np.zeros((0, 3)) if self.end_offsets is None else np.asarray(self.end_offsets, np.float64).reshape(-1, 3)
        if end_parents.shape[0] != end_offsets.shape[0]:
            raise SkeletonError("end_parents and end_offsets differ in length")
        depth_l, par_l = [0] * J, parents.tolist()
        for j in range(1, J):  # build-time only, O(J), on a list (numpy's scalar reads cost ~10x)
            depth_l[j] = depth_l[par_l[j]] + 1
        depth = np.array(depth_l, np.int64)
        if depth.max() > MAX_DEPTH:
            raise SkeletonError(f"hierarchy is {depth.max()} joints deep (limit {MAX_DEPTH})")
        levels = tuple(np.nonzero(depth == d)[0] for d in range(1, int(depth.max()) + 1))
        for attr, val in (("names", names), ("parents", parents), ("offsets", offsets),
                          ("rest_rot", rest_rot), ("end_parents", end_parents),
                          ("end_offsets", end_offsets), ("depth", depth), ("levels", levels),
                          ("index", {n: i for i, n in enumerate(names)})):
            if isinstance(val, np.ndarray):
                val.setflags(write=False)
            object.__setattr__(self, attr, val)

    # ------------------------------------------------------------------ queries
    @property
    def num_joints(self) -> int:
        return len(self.names)

    def __len__(self) -> int:
        return len(self.names)

    def joint(self, name: str) -> int:
        """Index of joint ``name``; KeyError with the closest names otherwise."""
        try:
            return self.index[name]
        except KeyError:
            import difflib
            close = difflib.get_close_matches(name, self.names, n=3)
            hint = f" (did you mean {', '.join(map(repr, close))}?)" if close else ""
            raise KeyError(f"no joint named {name!r}{hint}") from None

    def children(self, j: int) -> np.ndarray:
        return np.nonzero(self.parents == j)[0]

    def is_ancestor(self, a: int, b: int) -> bool:
        """True if ``a`` is a strict ancestor of ``b``."""
        p = self.parents[b]
        while p >= 0:
            if p == a:
                return True
            p = self.parents[p]
        return False

    def ancestors(self) -> np.ndarray:
        """``A (J, J)`` bool, read-only: ``A[a, b]`` is True when ``a`` is a
        strict ancestor of ``b``.  Built once per skeleton (one depth level at
        a time: a joint's ancestors are its parent's plus its parent) and
        shared by correspondence checks, suggestion and retargeting."""
        anc = self.__dict__.get("_ancestors")
        if anc is None:
            J = self.num_joints
            rows = np.zeros((J, J), bool)  # rows[b, a]: a is an ancestor of b
            par = self.parents
            for lvl in self.levels:
                p = par[lvl]
                rows[lvl] = rows[p]
                rows[lvl, p] = True
            anc = np.ascontiguousarray(rows.T)
            anc.setflags(write=False)
            self.__dict__["_ancestors"] = anc  # frozen dataclass: a cache, not a field
        return anc

    def rest_world(self) -> tuple[np.ndarray, np.ndarray]:
        """World rotations ``(J,4)`` and positions ``(J,3)`` of the rest pose
        (fresh copies: the caller may write them)."""
        wr, wp, _ = self._rest()
        return wr.copy(), wp.copy()

    def rest_end_positions(self) -> np.ndarray:
        """World positions ``(E,3)`` of the end sites in the rest pose."""
        return self._rest()[2].copy()

    def rest_extent(self) -> np.ndarray:
        """Bounding-box size ``(3,)`` of the rest pose, joints and end sites."""
        hit = self.__dict__.get("_rest_extent")
        if hit is None:
            _, wp, ends = self._rest()   # one FK for joints and end sites
            pts = np.concatenate([wp, ends])
            hit = self.__dict__["_rest_extent"] = pts.max(0) - pts.min(0)
            hit.setflags(write=False)
        return hit.copy()

    def _rest(self):
        """``(world_rot, world_pos, end positions)`` of the rest pose, read-only,
        computed once: the body reading, the alignment, the IK rig and the
        size/height queries each asked for the same FK (~1 ms a call on a
        31-joint skeleton, numpy's per-level overhead) several times over."""
        hit = self.__dict__.get("_rest_cache")
        if hit is None:
            hit = fk_single(self, self.rest_rot, self.offsets[0])  # fk + end sites, on floats
            for a in hit:
                a.setflags(write=False)
            self.__dict__["_rest_cache"] = hit  # frozen: a cache, not a field (as _ancestors)
        return hit

    def height(self) -> float:
        """Vertical (Y) extent of the rest pose."""
        return float(max(self.rest_extent()[1], 1e-9))

    def size(self) -> float:
        """Largest extent of the rest pose: the scale for tolerances.

        A quadruped modelled lying along +X is longer than tall, so tolerances
        "relative to the figure" use this rather than :meth:`height`.
        """
        return float(max(self.rest_extent().max(), 1e-9))

    def with_rest_rot(self, rest_rot: np.ndarray, offsets: np.ndarray | None = None) -> "Skeleton":
        """A copy with another rest pose (names, hierarchy, end sites kept)."""
        return Skeleton(self.names, self.parents, self.offsets if offsets is None else offsets,
                        rest_rot, self.end_parents, self.end_offsets, self.channels,
                        self.unit, self.scale_to_m)

    def summary_tree(self) -> str:
        """Indented joint tree, one joint a line (for ``morphplayer info``)."""
        lines = []
        for j, n in enumerate(self.names):
            lines.append("  " * int(self.depth[j]) + n)
        return "\n".join(lines)


def rotate_rest_frames(skel: Skeleton, frame_rot: np.ndarray) -> Skeleton:
    """Same rest *geometry*, different local frames: a test and tooling helper.

    Post-multiplies each joint's world rest frame by ``frame_rot (J,4)``; child
    offsets are re-expressed so every joint stays where it was.  Retargeting
    must give the same world motion for the result (DESIGN.md twist test).
    """
    wr, wp = fk(skel, skel.rest_rot, skel.offsets[0])
    new_wr = qmul(wr, frame_rot)
    par = skel.parents
    new_local = new_wr.copy()
    new_local[1:] = qmul(qconj(new_wr[par[1:]]), new_wr[1:])
    new_off = skel.offsets.copy()
    new_off[1:] = qrot(qconj(new_wr[par[1:]]), wp[1:] - wp[par[1:]])
    end_off = qrot(qconj(new_wr[skel.end_parents]), qrot(wr[skel.end_parents], skel.end_offsets))
    return Skeleton(skel.names, par, new_off, new_local, skel.end_parents, end_off,
                    None, skel.unit, skel.scale_to_m)
