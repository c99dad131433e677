"""Units and up axis of a character: detect them, and convert a clip into the
canonical frame (Y up, metres) and back.

A file's convention is a :class:`Placement`: a uniform ``scale`` (file units
-> metres) and a rotation ``rot`` (wxyz, file axes -> canonical axes), with
how each was chosen.  Conversion *conjugates* every joint frame by the
similarity ``T = scale * R`` (``q' = R q R^-1``, offsets ``scale * R off``,
root path ``scale * R p``), so every world matrix becomes ``T M T^-1``: world
positions are ``T p``, a BVH's identity rest rotations stay identity, and a
glTF mesh follows with ``v' = T v``, ``IB' = T IB T^-1``.  Converting back
(:func:`from_canonical`) uses the file's own skeleton object, so a written
file keeps its offsets bit for bit.

Detection works from geometry and motion, never names:

- *up* (``Y`` or ``Z``): the axis along which the lowest points of the body
  touch a common floor plane at two or more places spread apart (the feet of
  a biped, the paws of a quadruped) while the body's bulk stands above that
  plane, in most frames; the direction the root travels is horizontal, so it
  counts against an axis.  No floor (a swimmer, a lone bone) falls back to
  the file format's convention (glTF: Y) and otherwise Y.
- *units*: the figure's size in metres under each candidate unit compared
  with plausible real sizes for its kind (``biped``: two floor contacts,
  height ~1.7 m; ``quadruped``: four, length ~1 m; ``other``).  A declared
  unit (glTF's metres) is kept unless the figure would be absurd in it; an
  undeclared one (BVH) takes the candidate nearest the kind's typical size.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .skeleton import Skeleton
from .quat import qconj, qmul, qrot

__all__ = ["UNITS", "UPS", "Placement", "parse_units", "parse_up", "detect_up", "detect_units",
           "resolve", "to_canonical", "from_canonical", "into_file_frame", "canonical", "transform_mesh",
           "IDENTITY"]

# Candidate units, metres per file unit.  "cmu": the CMU mocap database's
# ASF length unit (lengths * (1/0.45) inches), kept by its BVH conversions.
UNITS = {"m": 1.0, "dm": 0.1, "cm": 0.01, "mm": 0.001, "inch": 0.0254, "cmu": 0.0254 / 0.45}
UPS = ("Y", "Z")
# File axes -> canonical: Z up (Blender, MakeHuman: -Y forward) turns by -90
# degrees about X, so file +Z -> +Y and file -Y -> +Z (forward).
_ROT = {"Y": np.array([1.0, 0.0, 0.0, 0.0]),
        "Z": np.array([math.sqrt(0.5), -math.sqrt(0.5), 0.0, 0.0])}
# Typical sizes per kind, metres: a biped's height (a human 1.5-1.9 m), the
# others' largest extent (a dog's length).  The unit is the candidate whose
# size lies nearest (in ratio): neighbouring candidates are 1.8-4x apart, so
# the rule decides between them, not a narrow band.
KINDS = {"biped": 1.7, "quadruped": 1.0, "other": 1.0}
# A declared unit is kept while the figure stays within these sizes in it.
DECLARED_BAND = (0.02, 200.0)
# Leaves this close to the lowest plane (of the size) touch it.
FLOOR_EPS = 0.04


@dataclass(frozen=True, eq=False)
class Placement:
    """A file's convention.  ``scale``: metres per file unit; ``unit``: its
    name (``"cm"``, ``"x0.5"`` for a number); ``up``: ``"Y"``/``"Z"``;
    ``rot (4,)`` wxyz file -> canonical; ``note``: how they were chosen (for
    stderr and the Characters panel); ``kind``: the figure's kind where the
    detection found one; ``file_skeleton``: the skeleton as the file has it;
    ``declared``: ``(units, up)`` the file format declares (glTF: metres, Y);
    ``size_m``: the figure's size in metres where ``auto`` measured it;
    ``asked``: the ``(units, up)`` settings it was resolved from."""
    scale: float = 1.0
    unit: str = "m"
    up: str = "Y"
    note: str = ""
    kind: str = ""
    file_skeleton: Skeleton | None = field(default=None, repr=False)
    declared: tuple = (None, None)
    size_m: float = 0.0
    asked: tuple = ("auto", "auto")

    @property
    def rot(self) -> np.ndarray:
        return _ROT[self.up].copy()

    @property
    def identity(self) -> bool:
        return self.scale == 1.0 and self.up == "Y"

    def matrix(self) -> np.ndarray:
        """``(4, 4)`` similarity ``T`` (file -> canonical)."""
        from .quat import quat_to_mat3
        T = np.eye(4)
        T[:3, :3] = self.scale * quat_to_mat3(self.rot)
        return T

    def summary(self) -> str:
        """``"cm, Y up (why...)"``: the full story (the Characters panel)."""
        return f"{self.unit}, {self.up} up" + (f" ({self.note})" if self.note else "")

    def short(self) -> str:
        """``"cm, Y up: a biped 1.85 m tall"``: one clause for a summary line."""
        what = ""
        if self.size_m:
            k = self.kind if self.kind in ("biped", "quadruped") else "figure"
            what = f": a {k} {self.size_m:.3g} m {'tall' if k == 'biped' else 'long'}"
        return f"{self.unit}, {self.up} up{what}"


IDENTITY = Placement(1.0, "m", "Y", "as the file is")


# ------------------------------------------------------------------ parsing
def parse_units(text):
    """``"auto"`` | a unit name | a positive number (metres per file unit)
    -> ``"auto"`` or ``(name, scale)``; ValueError otherwise."""
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        v = float(text)
    else:
        s = str(text).strip()
        if s == "auto":
            return "auto"
        if s in UNITS:
            return s, UNITS[s]
        try:
            v = float(s)
        except ValueError:
            raise ValueError(f"units must be auto, {', '.join(UNITS)} or a number (metres per file unit), "
                             f"not {text!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"a units scale must be a positive number, not {text!r}")
    name = next((k for k, u in UNITS.items() if u == v), f"x{v:g}")
    return name, v


def parse_up(text) -> str:
    s = str(text).strip()
    if s in ("auto",) + UPS:
        return s
    if s.upper() in UPS:
        return s.upper()
    raise ValueError(f"up must be auto, Y or Z, not {text!r}")


# ------------------------------------------------------------------ detection
def _samples(motion, n=48):
    """World points ``(N, P, 3)`` of up to ``n`` evenly spaced frames
    (joints then end sites), a ``(P,)`` leaf mask and the root path ``(N, 3)``."""
    from .fk import end_site_positions, fk
    s = motion.skeleton
    F = motion.num_frames
    idx = np.unique(np.linspace(0, F - 1, min(F, n)).round().astype(np.int64))
    lp = None if motion.local_pos is None else motion.local_pos[idx]
    wr, wp = fk(s, motion.local_rot[idx], motion.root_pos[idx], lp)
    ends = end_site_positions(s, wr, wp)
    pts = np.concatenate([wp, ends], axis=1)
    has_child = np.zeros(s.num_joints, bool)
    has_child[s.parents[1:]] = True
    has_child[s.end_parents] = True
    leaf = np.concatenate([~has_child, np.ones(len(s.end_parents), bool)])
    return pts, leaf, wp[:, 0]


def _leaf_paths(skel: Skeleton):
    """``(P,)`` distance from the root along the tree (rest bone lengths) of
    every joint and end site, ``(P,)`` the joint each point belongs to (itself
    for joints, the parent for end sites) and ``(J,)`` the joints' distances."""
    J = skel.num_joints
    blen = np.linalg.norm(skel.offsets, axis=1)
    blen[0] = 0.0
    d = np.zeros(J)
    for lvl in skel.levels:
        d[lvl] = d[skel.parents[lvl]] + blen[lvl]
    de = d[skel.end_parents] + np.linalg.norm(skel.end_offsets, axis=1)
    return np.concatenate([d, de]), np.concatenate([np.arange(J), skel.end_parents]), d


def _tree_dist(skel, dist, owner, droot, i, k) -> float:
    """Tree path length between points ``i`` and ``k`` (:func:`_leaf_paths`)."""
    a, b = int(owner[i]), int(owner[k])
    anc = skel.ancestors()
    ca = anc[:, a].copy()
    ca[a] = True
    cb = anc[:, b].copy()
    cb[b] = True
    lca = int(np.nonzero(ca & cb)[0].max())  # depth-first order: the deepest common ancestor is the last
    return float(dist[i] + dist[k] - 2.0 * droot[lca])


def _hull_distance(c, pts) -> float:
    """Distance in 2-D from ``c`` to the convex hull of ``pts (K, 2)`` (0
    inside): inside some triangle of the points, else the nearest segment."""
    K = len(pts)
    if K == 1:
        return float(np.linalg.norm(c - pts[0]))

    def cross(u, v):
        return u[0] * v[1] - u[1] * v[0]
    best = np.inf
    for i in range(K):
        for k in range(i + 1, K):
            a, b = pts[i], pts[k]
            ab = b - a
            t = np.clip(np.dot(c - a, ab) / max(np.dot(ab, ab), 1e-30), 0.0, 1.0)
            best = min(best, float(np.linalg.norm(c - (a + t * ab))))
            for m in range(k + 1, K):
                d = pts[m]
                s = (cross(b - a, c - a), cross(d - b, c - b), cross(a - d, c - d))
                if min(s) >= 0 or max(s) <= 0:
                    return 0.0
    return best


def _floor_evidence(pts, leaf, axis, size, skel):
    """Per frame along ``axis`` (floor at the lowest point): whether the body
    stands on that floor -- leaves within 4% of the size of it, their convex
    hull under the body's centroid (within a tenth of the size: a toe ahead of
    a heel that is no joint), at most 35% of the joints on it and their mean
    height 6% of the size -- and how many separate limbs touch it (contacts closer along the tree than a third of
    the size are one limb: a heel and its toe)."""
    h = pts[..., axis] - pts[..., axis].min(axis=1, keepdims=True)   # (N, P)
    eps, tol = FLOOR_EPS * size, 0.1 * size
    others = [a for a in range(3) if a != axis]
    dist, owner, droot = _leaf_paths(skel)
    J = skel.num_joints
    supported = np.zeros(len(pts), bool)
    limbs = np.zeros(len(pts), np.int64)
    # The body stands *above* a floor: few joints on it (a flat T-pose seen
    # along its depth has most of them in one plane) and its bulk lifted.
    hj = h[:, :J]
    upright = ((hj <= eps).mean(axis=1) <= 0.35) & (hj.mean(axis=1) >= 0.06 * size)
    cache = {}
    for f in range(len(pts)):  # N <= 48 frames, a few contacts each: small
        idx = np.nonzero(leaf & (h[f] <= eps))[0][:12]
        groups = []
        for i in idx:
            for g in groups:
                key = (min(i, g[0]), max(i, g[0]))
                if key not in cache:
                    cache[key] = _tree_dist(skel, dist, owner, droot, *key)
                if cache[key] < size / 3:
                    g.append(i)
                    break
            else:
                groups.append([i])
        limbs[f] = len(groups)
        if len(idx) >= 2 and upright[f]:
            centroid = pts[f, :J][:, others].mean(axis=0)
            supported[f] = _hull_distance(centroid, pts[f, idx][:, others]) <= tol
    return supported, limbs, float(np.median(hj.mean(axis=1))) / size


def _axis_scores(motion, pts, leaf, root, size):
    travel = root[-1] - root[0]
    tl = float(np.linalg.norm(travel))
    scores, kinds, nlimbs, lifts = {}, {}, {}, {}
    for up, axis in (("Y", 1), ("Z", 2)):
        sup, limbs, lifts[up] = _floor_evidence(pts, leaf, axis, size, motion.skeleton)
        s = float(sup.mean())
        if tl > 0.25 * size:  # the root travels: along the floor, not up it
            s *= 1.0 - abs(travel[axis]) / tl
        scores[up] = s
        c = limbs[sup]
        med = float(np.median(c)) if c.size else 0.0
        nlimbs[up] = med
        kinds[up] = "biped" if 0 < med <= 2.5 else ("quadruped" if 2.5 < med <= 4.5 else "other")
    return scores, kinds, nlimbs, lifts


def detect_up(motion, declared: str | None = None) -> tuple:
    """``(up, kind, note)``: the up axis (``"Y"``/``"Z"``) of a clip, the
    figure's kind from the limbs touching its floor (``"biped"``,
    ``"quadruped"``, ``"other"``) and a note saying why (module docstring).
    The motion decides; where it shows no clear floor, the rest pose does."""
    from .motion import rest_motion
    pts, leaf, root = _samples(motion)
    ext = pts.max(axis=1) - pts.min(axis=1)
    size = float(max(np.median(ext, axis=0).max(), motion.skeleton.size(), 1e-9))
    total = {"Y": 0.0, "Z": 0.0}
    order = [("the motion", motion), ("the rest pose", rest_motion(motion.skeleton))]
    if np.median(ext, axis=0).max() < 0.5 * motion.skeleton.size():
        order.reverse()  # frames far smaller than the rest pose show no figure standing: rest first
    motion_kinds = None
    for what, m in order:
        pts, leaf, root = _samples(m)
        scores, kinds, nlimbs, lifts = _axis_scores(m, pts, leaf, root, size)
        for k in total:
            total[k] += scores[k]
        best = max(scores, key=scores.get)
        other = "Z" if best == "Y" else "Y"
        if declared is None and scores[best] >= 0.3 and scores[other] >= 0.3 and scores[best] < 1.5 * scores[other]:
            # Both look like floors (a flat spider's hind feet reach back
            # along the ground): the one more limbs stand on.
            if abs(nlimbs["Y"] - nlimbs["Z"]) >= 1:
                best = max(nlimbs, key=nlimbs.get)
                other = "Z" if best == "Y" else "Y"
                return best, kinds[best], (f"the floor of {what}: {nlimbs[best]:g} limbs stand on it "
                                           f"({nlimbs[other]:g} for {other} up)")
            if max(lifts.values()) >= 2.0 * min(lifts.values()):
                # As many limbs on both (a T-pose's toes and nose on its front
                # plane): the floor the body rises farther above.
                best = max(lifts, key=lifts.get)
                other = "Z" if best == "Y" else "Y"
                return best, kinds[best], (f"the floor of {what}: the body rises {lifts[best]:.0%} of its size "
                                           f"above it ({lifts[other]:.0%} for {other} up)")
        # Overruling what the format declares takes clear evidence.
        need = (0.3, 1.5) if declared in (None, best) else (0.6, 2.0)
        if scores[best] >= need[0] and scores[best] >= need[1] * scores[other]:
            return best, kinds[best], (f"the floor of {what} (stands on it in {scores[best]:.0%} of frames, "
                                       f"{scores[other]:.0%} for {other} up)")
        if what == "the motion" or motion_kinds is None:
            motion_kinds = kinds
    best = max(total, key=total.get)
    other = "Z" if best == "Y" else "Y"
    if declared in (None, best) and total[best] >= 0.1 and total[other] == 0.0:
        # Some standing frames and no sign of another floor (a run, a jump).
        return best, motion_kinds[best], f"the floor of a few frames ({total[best]:.0%} of the motion and rest)"
    up = declared or "Y"
    return up, "other", "no clear floor; " + ("the format's convention" if declared else "the common convention")


def figure_size(motion, up: str = "Y", kind: str = "other") -> float:
    """The figure's size in file units: a biped's height along ``up`` (the
    larger of the rest pose's and the motion's median), else its largest
    extent (rest or median motion frame)."""
    pts, _, _ = _samples(motion)
    s = motion.skeleton
    from .fk import end_site_positions
    wr, wp = s.rest_world()
    rest = np.concatenate([wp, end_site_positions(s, wr, wp)])
    rext = rest.max(0) - rest.min(0)
    mext = np.median(pts.max(axis=1) - pts.min(axis=1), axis=0)
    if kind == "biped":
        a = 1 if up == "Y" else 2
        return float(max(rext[a], mext[a], 1e-12))
    return float(max(rext.max(), mext.max(), 1e-12))


def detect_units(size: float, kind: str = "other", declared: str | None = None) -> tuple:
    """``(unit name, scale, note)`` for a figure ``size`` file units big."""
    typical = KINDS.get(kind, KINDS["other"])
    if declared is not None:
        u = UNITS[declared]
        if DECLARED_BAND[0] <= size * u <= DECLARED_BAND[1]:
            k = kind if kind != "other" else "figure"
            return declared, u, f"declared by the format; a {k} {size * u:.3g} m {_measure(kind)}"
    name = min(UNITS, key=lambda k: abs(math.log(size * UNITS[k] / typical)))
    m = size * UNITS[name]
    return name, UNITS[name], (f"a {kind if kind != 'other' else 'figure'} {m:.3g} m {_measure(kind)} "
                               f"(typical {typical:g} m)")


def _measure(kind):
    return "tall" if kind == "biped" else "long"


def resolve(motion, units="auto", up="auto", declared_units: str | None = None,
            declared_up: str | None = None) -> Placement:
    """The :class:`Placement` of ``motion`` (a file-frame clip) for the given
    settings (``units``: ``"auto"``, a name of :data:`UNITS` or a number;
    ``up``: ``"auto"``, ``"Y"``, ``"Z"``); ``declared_*``: what the file
    format says (glTF: metres, Y up), used by ``auto``."""
    u = parse_units(units)
    upv = parse_up(up)
    notes, kind = [], ""
    if upv == "auto" or u == "auto":
        det_up, kind, why = detect_up(motion, declared_up)
        if upv == "auto":
            upv = det_up
            notes.append(f"up {upv}: {why}")
    if u == "auto":
        # The kind (it sets the plausible size) from the body's structure, legs
        # against arms (:mod:`.body_structure`, the one the correspondence
        # reads): counting limbs on the floor takes a game rig's IK feet for
        # more legs.  Only units need it, so fixed units pay nothing for it.
        from .body_structure import find_structure
        body = find_structure(motion.skeleton, motion).kind
        kind = body if body in ("biped", "quadruped") else ("other" if body else kind)
        size = figure_size(motion, upv, kind)
        name, scale, why = detect_units(size, kind, declared_units)
        notes.append(f"units {name}: {why}")
        size_m = size * scale
    else:
        name, scale = u
        size_m = 0.0
    return Placement(float(scale), name, upv, "; ".join(notes), kind, motion.skeleton,
                     (declared_units, declared_up), float(size_m),
                     ("auto" if u == "auto" else (units if isinstance(units, str) else float(units)), parse_up(up)))


# ------------------------------------------------------------------ conversion
def _conj(R, q):
    return qmul(qmul(R, q), qconj(R))


def _convert_skeleton(skel: Skeleton, s: float, R: np.ndarray, unit: str, scale_to_m) -> Skeleton:
    """``skel`` conjugated by ``s R``, its numbers now in ``unit`` (metres per
    unit ``scale_to_m``)."""
    off = s * qrot(R, skel.offsets)
    rr = _conj(R, skel.rest_rot)
    eo = s * qrot(R, skel.end_offsets) if len(skel.end_offsets) else skel.end_offsets
    return Skeleton(skel.names, skel.parents, off, rr, skel.end_parents, eo, skel.channels, unit, scale_to_m)


def _convert_motion(motion, skel: Skeleton, s: float, R: np.ndarray):
    from .motion import DeferredRotations, Motion
    raw = motion.__dict__.get("local_rot")
    if isinstance(raw, DeferredRotations):  # keep the loader's laziness
        lr = DeferredRotations(raw.shape, lambda raw=raw: _conj(R, raw.compute()))
    else:
        lr = _conj(R, motion.local_rot)
    rp = s * qrot(R, motion.root_pos)
    lp = None if motion.local_pos is None else s * qrot(R, motion.local_pos)
    # morph weights have no unit and no axis: carried as they are
    return Motion(skel, motion.fps, lr, rp, lp, motion.name, morph_weights=motion.morph_weights)


def to_canonical(motion, placement: Placement):
    """``motion`` (file frame) in the canonical frame.  An identity placement
    returns ``motion`` itself, so metre, Y-up files cost nothing."""
    if placement.identity:
        return motion
    R = placement.rot
    skel = _convert_skeleton(motion.skeleton, placement.scale, R, "m", 1.0)
    return _convert_motion(motion, skel, placement.scale, R)


def from_canonical(motion, placement: Placement):
    """A canonical-frame clip of the placement's skeleton back in the file's
    frame, on the file's own skeleton object (offsets exactly the file's)."""
    skel = placement.file_skeleton
    if skel is None:
        raise ValueError("placement has no file skeleton")
    if motion.skeleton.names != skel.names:
        raise ValueError("motion is not on the placement's skeleton")
    if placement.identity:
        if motion.skeleton is skel:
            return motion
        from .motion import Motion
        return Motion(skel, motion.fps, motion.local_rot, motion.root_pos, motion.local_pos, motion.name,
                      morph_weights=motion.morph_weights)
    return _convert_motion(motion, skel, 1.0 / placement.scale, qconj(placement.rot))


def canonical(motion, units="auto", up="auto", declared_units=None, declared_up=None):
    """``(canonical motion, placement)``: :func:`resolve` then :func:`to_canonical`."""
    p = resolve(motion, units, up, declared_units, declared_up)
    return to_canonical(motion, p), p


def transform_mesh(mesh, placement: Placement):
    """A :class:`~morphplayer.core.skinning.SkinnedMesh` in the canonical
    frame: vertices ``T v``, normals ``R n``, inverse binds ``T IB T^-1``,
    skeleton converted as the motion's.  Identity: the mesh itself."""
    if placement.identity or mesh is None:
        return mesh
    import dataclasses
    T = placement.matrix()
    Ti = np.linalg.inv(T)
    R = placement.rot
    changes = {}
    for f in dataclasses.fields(mesh):
        v = getattr(mesh, f.name)
        if f.name in ("positions", "vertices"):
            changes[f.name] = (np.asarray(v) @ T[:3, :3].T).astype(np.asarray(v).dtype)
        elif f.name == "normals" and v is not None:
            changes[f.name] = qrot(R, np.asarray(v, np.float64)).astype(np.asarray(v).dtype)
        elif f.name == "inverse_bind":
            changes[f.name] = T @ np.asarray(v, np.float64) @ Ti
        elif f.name == "skeleton" and isinstance(v, Skeleton):
            changes[f.name] = _convert_skeleton(v, placement.scale, R, "m", 1.0)
        elif f.name == "morph" and v is not None:   # deltas are vectors: the linear part only
            changes[f.name] = dataclasses.replace(
                v, positions=(np.asarray(v.positions) @ T[:3, :3].T).astype(np.float32),
                normals=None if v.normals is None else qrot(R, np.asarray(v.normals, np.float64)).astype(np.float32))
    return dataclasses.replace(mesh, **changes)


def into_file_frame(motion, placement: Placement):
    """Any canonical-frame clip (the meta-skeleton's, say) in the
    placement's file frame -- its units and up axis -- on a converted copy of
    its skeleton.  Identity: ``motion`` itself."""
    if placement.identity:
        return motion
    R = qconj(placement.rot)
    s = 1.0 / placement.scale
    skel = _convert_skeleton(motion.skeleton, s, R, placement.unit, placement.scale)
    return _convert_motion(motion, skel, s, R)
