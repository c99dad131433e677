"""Foot contacts: which end effectors touch the floor, and when, in a motion.

Effectors come from the body reading (:func:`.body_labels.label_body`), never
from names: every leg and arm limb whose chain holds the three labelled
segments of a two-bone limb (``thigh``/``shin``/``foot``, or
``upper_arm``/``forearm``/``hand``) gives one :class:`LimbChain`: the IK
chain ``(a, b, c)`` (hip, knee, ankle / shoulder, elbow, wrist) and, where
the chain goes on past ``c``, its ``tip`` (the toe or the paw / finger).
Feet, toes, a quadruped's front paws and a biped's hands are all effectors;
the detection decides which of them ever touch the floor.

Detection (:func:`detect_contacts`), per effector point (each limb's ``c``
and ``tip``), vectorised over frames and effectors:

- *height*: above the floor (:func:`floor_height`: the median over frames of
  the body's lowest point, the ground the retarget puts both figures on),
  relative to the effector's own *clearance* (its 2nd percentile height: an
  ankle in contact stands its ankle height above the floor, a toe less).  An
  effector whose clearance is above ``reach`` hip heights never touches
  (a standing man's hands);
- *speed*: horizontal speed in hip heights per second (central differences);
- *hysteresis*: a contact starts where both are under the ``enter`` bounds and
  lasts while both stay under the ``leave`` bounds (wider), so noise about a
  bound does not flicker; then gaps shorter than ``min_gap`` seconds are
  filled and contacts shorter than ``min_contact`` seconds dropped.

All bounds are in hip heights (and seconds), so a dog in centimetres and a
man in metres are judged alike.  numpy only.
"""
from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np

from .fk import motion_fk
from .quat import norm1
from .motion import Motion
from .plant_kernels import kernel
from .world_rows import chain_world  # noqa: F401 - re-exported: the contacts step's FK
from .skeleton import Skeleton

__all__ = ["LimbChain", "ContactSettings", "limb_chains", "effector_points", "floor_height",
           "detect_contacts", "horizontal_speed", "runs", "foot_skate", "chain_world", "ik_effectors",
           "percentile_rows"]

_CHAIN_LABELS = {"leg": ("thigh", "shin", "foot"), "arm": ("upper_arm", "forearm", "hand")}
_TIP_LABELS = {"leg": ("toe",), "arm": ("finger",)}


@dataclass(frozen=True)
class LimbChain:
    """One effector limb: ``cls`` ``"leg"``/``"arm"``, ``side`` +1 left / -1
    right, ``a, b, c`` the two-bone IK chain (joint indices), ``tip`` the
    joint past ``c`` on the limb's main path (-1 if none), ``limb`` the
    body-structure limb id (:attr:`.body_labels.BodyLabels.limb`);
    ``attach`` the joint the limb hangs from (its root's parent) and
    ``reach (len(points),)`` the rest path length from ``attach`` to each
    effector point (what bounds how low the point can get below it).
    ``free``: ``c`` is an IK effector outside the leg's chain (a hoof hanging
    from the root, :func:`.ik_rig.find_ik_rig`) that sits at the end of
    ``b``'s bone; ``carried``: the IK effectors riding on the chain, each
    kept where it is relative to ``c`` (``b`` when ``free``) by planting."""
    cls: str
    side: int
    a: int
    b: int
    c: int
    tip: int
    limb: int
    attach: int = 0
    reach: tuple = ()
    free: bool = False
    carried: tuple = ()

    @property
    def points(self) -> tuple:
        """The effector joints: ``(c,)`` or ``(c, tip)``."""
        return (self.c,) if self.tip < 0 else (self.c, self.tip)


@dataclass(frozen=True)
class ContactSettings:
    """Detection bounds (module doc); heights and speeds in hip heights
    (per second), durations in seconds."""
    enter_height: float = 0.05
    leave_height: float = 0.08
    enter_speed: float = 0.5
    leave_speed: float = 0.8
    reach: float = 0.25
    min_contact: float = 0.06
    min_gap: float = 0.06


_CHAINS = weakref.WeakKeyDictionary()  # Skeleton -> (chains, limb of each joint); skeletons are immutable


def limb_chains(skel: Skeleton, motion: Motion | None = None) -> tuple:
    """``(chains, limb_of)``: the skeleton's :class:`LimbChain` s (module doc)
    and ``limb_of (J,)`` the limb id of each joint (-1 off the limbs).
    Cached per skeleton (the first motion given reads the facing)."""
    hit = _CHAINS.get(skel)
    if hit is not None:
        return hit
    from .body_labels import label_body
    from .ik_rig import find_ik_rig
    lab = label_body(skel, motion)
    st = lab.structure
    rig = find_ik_rig(skel)
    on = {}  # chain joint -> the IK effectors at its end
    for e, k in ik_effectors(skel).items():
        on.setdefault(int(k), []).append(int(e))
    anc = skel.ancestors()
    chains = []
    for lid, lm in enumerate(st.limbs):
        if lm.cls not in _CHAIN_LABELS:
            continue
        members = [j for j in range(skel.num_joints) if lab.limb[j] == lid]
        want = _CHAIN_LABELS[lm.cls]
        found = [next((j for j in members if lab.label[j] == w), -1) for w in want]
        a, b, c = found
        free = False
        if min(found) < 0 or not (anc[a, b] and anc[b, c]):
            # Not one chain (an IK-rooted foot outside its leg): the leg's own
            # last two bones and the effector at their end, where the rig has one.
            end = [k for k in lm.chain if int(k) in on and len(on[int(k)]) == 1 and skel.parents[k] >= 0
                   and lab.limb[skel.parents[k]] == lid]
            if not end:
                continue
            b = int(end[-1])
            a, c, free = int(skel.parents[b]), on[b][0], True
        # The tip: the first joint after c on the limb's main path, labelled toe / finger.
        path = list(lm.chain)
        tip = -1
        if c in path and not free:
            tip = next((j for j in path[path.index(c) + 1:]
                        if lab.label[j] in _TIP_LABELS[lm.cls] and anc[c, j]), -1)
        carrier = b if free else c
        carried = tuple(e for e in on.get(carrier, ()) if e != c)
        if tip < 0 and not free:  # a toe (a hoof) below an IK effector riding on c
            tip = next((j for e in carried for j in range(skel.num_joints)
                        if anc[e, j] and lab.limb[j] == lid and lab.label[j] in _TIP_LABELS[lm.cls]), -1)
        attach = max(int(skel.parents[lm.root]), 0)
        reach = tuple((_path_length(skel, attach, b) + float(norm1(rig.end[c])) if free and j == c
                       else _path_length(skel, attach, j)) for j in ((c,) if tip < 0 else (c, tip)))
        chains.append(LimbChain(lm.cls, int(lm.side), int(a), int(b), int(c), int(tip), lid, attach, reach,
                                free, carried))
    hit = (tuple(chains), np.asarray(lab.limb, np.int64))
    _CHAINS[skel] = hit
    return hit


_EFFECTORS = weakref.WeakKeyDictionary()  # Skeleton -> {effector: leg joint}


def ik_effectors(skel: Skeleton) -> dict:
    """``{effector joint: the leg joint at whose end it sits}``: the rig's IK
    effectors (:func:`.ik_rig.find_ik_rig`), cached per skeleton."""
    hit = _EFFECTORS.get(skel)
    if hit is None:
        from .ik_rig import find_ik_rig
        hit = _EFFECTORS[skel] = {int(e): int(k) for e, k in find_ik_rig(skel).effectors.items()}
    return hit


def _path_length(skel: Skeleton, top: int, j: int) -> float:
    """Sum of the rest bone lengths from ``top`` down to its descendant ``j``."""
    total = 0.0
    while j != top and j > 0:
        total += float(norm1(skel.offsets[j]))
        j = int(skel.parents[j])
    return total


def effector_points(chains) -> np.ndarray:
    """``(E,)`` the effector joints of ``chains``, limb by limb (``c`` then ``tip``)."""
    return np.array([j for ch in chains for j in ch.points], np.int64)


def floor_height(motion: Motion, world=None) -> float:
    """The floor (Y, canonical frame): median over frames of the body's lowest
    joint or end site (:func:`.retarget.lowest_points`), the ground
    :mod:`.retarget` puts source and target on."""
    from .retarget import lowest_points
    wr, wp = motion_fk(motion) if world is None else world
    return float(np.median(lowest_points(motion.skeleton, wr, wp)))


def percentile_rows(x: np.ndarray, q: float) -> np.ndarray:
    """``np.percentile(x, q, axis=0)`` (its default ``linear`` method) of
    ``x (F, E)``, bit for bit, without its set-up (~0.15 ms a call, as much as
    the selection itself at a clip's length): the same order statistics
    (one partition) and the same interpolation, ``(F - 1) q / 100`` between
    them, as numpy writes it.  A column holding a NaN gives NaN, as numpy's;
    a tie of -0.0 with 0.0 may come out with the other sign (the partitions
    differ), which no comparison sees."""
    x = np.asarray(x, np.float64)
    n = x.shape[0]
    v = (n - 1) * (float(q) / 100.0)
    p = math.floor(v)
    last = n - 1
    if v >= last:  # numpy's index above the bounds: the largest value, interpolated with itself
        p = last
    nx = min(p + 1, last)
    part = np.partition(x, sorted({p, nx, last}), axis=0)
    a, b = part[p], part[nx]
    g = v - p if v < last else v + 1.0  # numpy's gamma (the index's offset from its lower one)
    d = b - a
    out = b - d * (1.0 - g) if g >= 0.5 else a + d * g
    nan = np.isnan(part[last])
    if nan.any():
        out = np.where(nan, np.nan, out)
    return out


def horizontal_speed(pos: np.ndarray, fps: float) -> np.ndarray:
    """``(F, E)`` horizontal (XZ) speed of ``pos (F, E, 3)``, central differences
    (one-sided at the ends; zero for one frame)."""
    F = pos.shape[0]
    if F < 2:
        return np.zeros(pos.shape[:2])
    fn = kernel("speed")
    if fn is not None:  # compiled (.plant_loops): the same differences and sums, one pass
        out = np.empty(pos.shape[:2])
        fn(np.asarray(pos, np.float64), float(fps), out)
        return out
    xz = pos[..., [0, 2]]
    g = np.gradient(xz, axis=0) * fps
    return np.sqrt((g * g).sum(-1))


def runs(mask: np.ndarray):
    """Runs of True along axis 0 of ``mask (F, E)``: ``(start, stop, col)``
    arrays (stop exclusive), ordered by column then start."""
    m = np.asarray(mask, bool)
    F, E = m.shape
    pad = np.zeros((F + 2, E), np.int8)
    pad[1:-1] = m
    d = np.diff(pad, axis=0)  # (F + 1, E): +1 where a run starts, -1 after it ends
    sc, sf = np.nonzero(d.T == 1)
    ec, ef = np.nonzero(d.T == -1)
    return sf, ef, sc


def _hysteresis(enter: np.ndarray, stay: np.ndarray) -> np.ndarray:
    """``(F, E)`` state: on where ``enter``; stays on while ``stay``; off
    elsewhere.  Vectorised: each frame takes the state of the last frame
    that decided it (an ``enter`` frame: on; a frame outside ``stay``: off)."""
    F, E = enter.shape
    on = enter & stay
    off = ~stay
    decided = on | off
    idx = np.where(decided, np.arange(F)[:, None], -1)
    last = np.maximum.accumulate(idx, axis=0)
    cols = np.broadcast_to(np.arange(E), (F, E))
    state = np.where(last >= 0, on[np.maximum(last, 0), cols], False)
    return state


def _fill_and_drop(state: np.ndarray, min_gap: int, min_len: int) -> np.ndarray:
    """Fill gaps shorter than ``min_gap`` frames between contacts, then drop
    contacts shorter than ``min_len`` frames."""
    s = state.copy()
    F = s.shape[0]
    if min_gap > 1:
        a, b, col = runs(~s)
        inner = (a > 0) & (b < F) & (b - a < min_gap)
        _paint(s, a[inner], b[inner], col[inner], True)
    if min_len > 1:
        a, b, col = runs(s)
        short = b - a < min_len
        _paint(s, a[short], b[short], col[short], False)
    return s


def _paint(s, a, b, col, value):
    """Set ``s[a_k:b_k, col_k] = value`` for every run k (no loop over frames)."""
    if a.size == 0:
        return
    F, E = s.shape
    delta = np.zeros((F + 1, E), np.int64)
    np.add.at(delta, (a, col), 1)
    np.add.at(delta, (b, col), -1)
    cover = np.cumsum(delta, axis=0)[:F] > 0
    s[cover] = value


def detect_contacts(pos: np.ndarray, fps: float, floor: float, hip: float,
                    settings: ContactSettings | None = None) -> np.ndarray:
    """``(F, E)`` bool contacts of effector positions ``pos (F, E, 3)``
    (canonical frame, Y up) over a floor at height ``floor``, for a body of
    hip height ``hip`` (module doc)."""
    st = settings or ContactSettings()
    F, E = pos.shape[:2]
    hip = max(float(hip), 1e-12)
    height = (pos[..., 1] - floor) / hip                 # (F, E), hip heights
    clearance = np.maximum(percentile_rows(height, 2.0), 0.0) if F else np.zeros(E)
    touches = clearance <= st.reach
    speed = horizontal_speed(pos, fps) / hip               # hip heights / s
    rel = height - clearance
    enter = (rel < st.enter_height) & (speed < st.enter_speed)
    stay = (rel < st.leave_height) & (speed < st.leave_speed)
    frames = lambda sec: int(np.ceil(sec * fps - 1e-9))  # noqa: E731
    fn = kernel("states")
    if fn is not None:  # compiled (.plant_kernels): the same states, one pass a column
        out = np.empty((F, E), bool)
        fn(enter, stay, np.asarray(touches, bool), frames(st.min_gap), frames(st.min_contact), out)
        return out
    state = _hysteresis(enter, stay) & touches
    return _fill_and_drop(state, frames(st.min_gap), frames(st.min_contact))


def foot_skate(pos: np.ndarray, contacts: np.ndarray, fps: float, hip: float) -> float:
    """Median horizontal speed of ``pos (F, E, 3)`` over the frames where
    ``contacts (F, E)`` holds, in hip heights per second (NaN without any)."""
    c = np.asarray(contacts, bool)
    if not c.any():
        return float("nan")
    return float(np.median(horizontal_speed(pos, fps)[c]) / max(float(hip), 1e-12))
