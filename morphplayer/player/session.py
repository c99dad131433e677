"""The live morph: two characters, their map, the transition settings and a clock.

A :class:`Session` is what the viewer and the renderer talk to.  It holds

- two :class:`Character` s (a :class:`~morphplayer.core.motion.Motion`, an
  optional :class:`~morphplayer.core.skinning.SkinnedMesh`, whether the clip
  loops), A the one the morph starts from;
- the correspondence (:class:`~morphplayer.core.correspondence.Mapping`, in
  either direction: a map written B -> A serves too), from which it builds
  the alignment, the meta-skeleton and the :class:`~morphplayer.core.morph.MorphRig`;
- the transition settings (:class:`TransitionSettings`: where, how long,
  which weight curve, time warping, which blend) and from them the
  :class:`~morphplayer.core.morph.plan.TransitionPlan`, B's re-alignment
  and, for ``blend="inertialize"``, the
  :class:`~morphplayer.core.inertialize.Inertialization`;
- a clock (time, playing, speed, looping over the timeline).

The UI changes things only through intent methods -- :meth:`set_transition`,
:meth:`set_twist`, :meth:`set_map`, :meth:`set_align_pose`,
:meth:`set_placement`, :meth:`set_contacts`, :meth:`play`, :meth:`pause`,
:meth:`seek`, :meth:`step`, :meth:`set_speed`, :meth:`set_loop`,
:meth:`advance` -- and draws what :meth:`evaluate` returns.  A change rebuilds
only what depends on it (a map: everything; a twist: alignment onwards, the
chosen frames kept; a transition setting: the plan and re-alignment, the
frame matching only when ``at`` is ``"auto"`` and the length changed), so any
setting may change between two frames.  Nothing is baked: every
:meth:`evaluate` samples both clips, retargets, blends, runs FK and makes
the skinning matrices.

Foot contacts (on by default, :meth:`set_contacts`): inside the window the
morph's feet are planted as ``transition`` writes them, by corrections a
:class:`~.contacts_track.ContactTrack` bakes once per setting and lays over
the live pose; outside it the evaluation is untouched.

Timeline (seconds): A plays from its time 0; the window opens at A's time
``a_start`` (B at ``b_start``) and lasts ``length``; B plays on after it --
to its end for a clamped clip, one more cycle for a looping one
(:attr:`Session.duration`).

A character's ``loop`` (None: decided from the clip) samples its clip
modulo its duration, its root's horizontal travel per cycle carried on, as
three.js plays a looping action; a clip loops when its last pose is within
2.5 frame steps of its first (so a captured walk that starts in a T-pose
does not).  Characters without a mesh still get skinning matrices, with
their skeleton's rest pose as the bind pose.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..core.alignment import align
from ..core.morph import MorphRig
from ..core.inertialize import Inertialization, shape_weight
from ..core.morph.plan import TransitionPlan
from ..core.correspondence import Mapping, bind_mapping
from ..core.meta_skeleton import MetaSkeletonError, bind_for_morph, build_meta_skeleton
from ..core.morph_pairs import morph_mapping, without_pairs
from ..core.motion_match import estimate_period, find_matches
from ..core.quat import mat3_to_quat
from ..io.scene import parse_at  # noqa: F401 - part of this module's API too
from .character import Character, looks_like_loop  # noqa: F401 - part of this module's API
from .clock import Clock
from .settings import TransitionSettings

__all__ = ["Character", "TransitionSettings", "Session", "Frame", "FrameBatch", "CharacterFrame",
           "looks_like_loop"]


# --------------------------------------------------------------------- frames
@dataclass
class CharacterFrame:
    """One character in a frame.

    skin: ``(J, 4, 4)`` skinning matrices in its mesh's joint order (its
    skeleton's without a mesh); sigma ``(J,)``: the uniform scale of each
    joint (1 on its own side, shrinking parts -> 0); weight: its dissolve
    weight (A: ``1 - w``, B: ``w``).
    """
    skin: np.ndarray
    sigma: np.ndarray
    weight: float


@dataclass
class Frame:
    """What :meth:`Session.evaluate` returns for one time.

    time: timeline seconds; w: morph weight; a_time / b_time: the clip times
    sampled (seconds, after looping or clamping), None for a clip not shown
    (``w`` = 1 / 0); world: ``(M, 4, 4)`` meta-skeleton world matrices (meta
    joint order, :attr:`Session.meta`); bone_length ``(M,)``: each meta
    joint's bone (from its parent) now, ``lerp(len_A, len_B, w)``;
    characters: ``(A, B)`` :class:`CharacterFrame` s; limited: ``(M,)`` bool,
    the meta joints held by a joint limit in this frame (None: none were).
    """
    time: float
    w: float
    a_time: float | None
    b_time: float | None
    world: np.ndarray
    bone_length: np.ndarray
    characters: tuple
    limited: np.ndarray | None = None

    @property
    def world_pos(self) -> np.ndarray:
        """``(M, 3)`` meta joint positions."""
        return self.world[..., :3, 3]

    @property
    def world_rot(self) -> np.ndarray:
        """``(M, 4)`` meta joint world rotations, wxyz (computed on access)."""
        return mat3_to_quat(self.world[..., :3, :3])

    @property
    def phase(self) -> str:
        """``"a"`` before the window, ``"b"`` after it, else ``"morph"``."""
        return "a" if self.w <= 0.0 else ("b" if self.w >= 1.0 else "morph")


@dataclass
class FrameBatch:
    """:meth:`Session.evaluate_batch`: N characters, each at its own time.

    Arrays carry a leading ``N``; a_time / b_time are NaN where unused; world
    and bone_length are float64 from the compiled kernel, float32 from the
    numpy crowd path (N > 8, before the kernel is ready or without numba),
    assembled there when first read; characters hold ``skin (N, J, 4, 4)``,
    ``sigma (N, J)`` and ``weight (N,)``.
    """
    time: np.ndarray
    w: np.ndarray
    a_time: np.ndarray
    b_time: np.ndarray
    characters: tuple
    _out: object = field(repr=False, default=None)

    @property
    def world(self) -> np.ndarray:
        return self._out.world

    @property
    def bone_length(self) -> np.ndarray:
        return self._out.length


# -------------------------------------------------------------------- session
class Session(Clock):
    """The player state (see module docstring).

    a, b: :class:`Character` s; mapping: the joint map (A -> B or B -> A);
    transition: :class:`TransitionSettings` (default: auto, 1.5 s, smoothstep);
    path: where it came from (messages).
    """

    is_morph = True   # the player protocol's flag (a ClipSession plays single clips)

    def __init__(self, a: Character, b: Character, mapping: Mapping,
                 transition: TransitionSettings | None = None, path=None, camera: dict | None = None,
                 fit_map: bool = False):
        self.a, self.b = a, b
        # fit_map: pairs of a *suggested* map (it carries confidences) that
        # the meta-skeleton cannot nest are left unpaired with a warning
        # (files opened as they are: transition, a scene); a hand-written map
        # is the user's word and is refused, and so is a map set later (an
        # edit in the UI).
        self.fit_map = bool(fit_map) and getattr(mapping, "confidence", None) is not None
        self.path = path
        self.camera = dict(camera or {})
        self.settings = transition or TransitionSettings()
        # clock
        self._init_clock()
        self._matches = None
        self._match_key = None
        self._periods = None
        self.limits_on = True  # joint limits in the window (:mod:`morphplayer.core.morph_limits`)
        self._limits_key, self._limits = None, None
        self.contacts = True         # plant the morph's feet through the window (:mod:`.contacts_track`)
        self._contact_track = None
        self._set_map(mapping, fit=self.fit_map)
        self._set_plan()

    # ------------------------------------------------------------ properties
    @property
    def joint_limits(self):
        """The meta joints' limits (:func:`~morphplayer.core.morph_limits.meta_limits`,
        derived from both clips on first use), or None: limits off or none known."""
        if not self.limits_on:
            return None
        if self._limits_key is not self.rig:
            from ..core.morph_limits import meta_limits
            self._limits, self._limits_key = meta_limits(self.rig), self.rig
        return self._limits

    def set_limits(self, on: bool) -> None:
        """Joint limits on or off (on by default where the clips give them)."""
        self.limits_on = bool(on)
        self._contact_track = None   # its plants were baked over the limited (or pure) window

    @property
    def characters(self) -> tuple:
        return (self.a, self.b)

    @property
    def meshes(self) -> dict:
        """``{character key: SkinnedMesh}`` the renderer must upload (the protocol's)."""
        return {k: c.mesh for k, c in zip("ab", self.characters) if c.mesh is not None}

    @property
    def fps(self) -> float:
        """Display rate: the faster clip's."""
        return max(self.a.motion.fps, self.b.motion.fps)

    @property
    def duration(self) -> float:
        """Timeline length (see module docstring)."""
        p = self.plan
        mb = self.b.motion
        rest = mb.duration if self.b.loop else max(0.0, mb.duration - p.b_end)
        return float(p.end + rest)

    @property
    def window(self) -> tuple:
        """``(start, end)`` of the morph window on the timeline, seconds."""
        return self.plan.start, self.plan.end

    @property
    def realignment(self) -> tuple:
        """``(yaw radians, shift (3,))``: B's rigid re-alignment about +Y."""
        return self.rig.yaw, self.rig.shift.copy()

    @property
    def periods(self):
        """``(PA, PB)``: the gait periods (s) found for time warping, either
        ``None`` where a clip has no clear cycle; ``None`` until time warp is on."""
        return self._periods

    @property
    def matches(self):
        """The ranked frame matches (:class:`~morphplayer.core.motion_match.MatchResult`)
        for the current window length, computed on first use."""
        ext = self._window_extents()
        key = (self.settings.length, ext, id(self.meta))
        if self._matches is None or self._match_key != key:
            self._matches = find_matches(self.meta, self.a.motion, self.b.motion, self.settings.length,
                                         (self.a.loop, self.b.loop), extents=ext)
            self._match_key = key
        return self._matches

    def _window_extents(self) -> tuple:
        """``(eA, eB)``: the clip time (s) the window covers in A and in B -- the
        length, or under time warping the warped spans -- so that automatic
        matching ranks only windows that fit (:func:`find_matches`)."""
        st = self.settings
        periods = self._warp_periods()
        if periods is None:
            return (st.length, st.length)
        p = TransitionPlan(0.0, 0.0, st.length, st.curve, periods)
        return (p.a_end, p.b_end)

    def _warp_periods(self):
        """The gait periods the plan warps with, or None (time warp off, or no cycle found)."""
        if not self.settings.time_warp:
            return None
        if self._periods is None:
            self._periods = (estimate_period(self.meta, 0, self.a.motion, self.a.loop),
                             estimate_period(self.meta, 1, self.b.motion, self.b.loop))
        return None if None in self._periods else self._periods

    def weight_at(self, t) -> float:
        if self.inertial is not None:
            return float(self.inertial.weight(float(t)))
        return float(self.plan.times(float(t))[2])

    def weight_curve(self, n: int = 64) -> list:
        """``[(u, w(u))]`` across the window, for drawing (inertialization: the
        figure's shape weight, :func:`~morphplayer.core.inertialize.shape_weight`)."""
        from ..core.morph.plan import weight
        u = np.linspace(0.0, 1.0, max(int(n), 2))
        w = shape_weight(u, 1.0) if self.settings.blend == "inertialize" else weight(u, self.settings.curve)
        return list(zip(u.tolist(), np.asarray(w).tolist()))

    # Clock intents (play, pause, seek, step, set_speed, set_loop, advance): player.clock.Clock

    # ------------------------------------------------------------ intents: morph
    def set_transition(self, at=None, length=None, curve=None, time_warp=None, blend=None):
        """Change any of the transition settings (None: keep); see
        :class:`TransitionSettings`.  Bad values raise ValueError and change nothing."""
        kw = {k: v for k, v in (("at", at), ("length", length), ("curve", curve), ("time_warp", time_warp),
                                ("blend", blend)) if v is not None}
        new = replace(self.settings, **kw)
        old = self.settings
        self.settings = new
        try:
            self._set_plan()
        except Exception:
            self.settings = old
            self._set_plan()
            raise

    def set_twist(self, joint: str, degrees: float):
        """Set the user twist (degrees about the aligned bone) of a joint of the
        map's target skeleton; 0 removes it.  The chosen frames are kept."""
        if not (isinstance(degrees, (int, float)) and math.isfinite(degrees)):
            raise ValueError(f"twist must be a finite number of degrees, not {degrees!r}")
        tw = dict(self.mapping.twist)
        if degrees == 0:
            tw.pop(joint, None)
        else:
            tw[joint] = float(degrees)
        self.set_map(replace(self.mapping, twist=tw), keep_frames=True)

    def set_map(self, mapping: Mapping, keep_frames: bool = False):
        """Use another joint map (rebuilds alignment, meta-skeleton and rig).
        A map that does not fit raises its MappingError and changes nothing."""
        old = (self.mapping, self.bound, self.a_side, self.alignment, self.meta, self.rig)
        at = self.plan.a_start, self.plan.b_start
        try:
            self._set_map(mapping, fit=self.fit_map and mapping is self.mapping)
            if keep_frames and self.settings.at == "auto":
                self._set_plan(fixed_times=at)
            else:
                self._set_plan()
        except Exception:
            (self.mapping, self.bound, self.a_side, self.alignment, self.meta, self.rig) = old
            self._set_plan()
            raise

    # ------------------------------------------------------------ evaluation
    def evaluate(self, t: float | None = None) -> Frame:
        """The frame at timeline time ``t`` (default: the clock's)."""
        t = self.time if t is None else float(t)
        ta, tb, w = self.plan.times(t)
        rig = self.rig
        inert = self.inertial
        limited = None
        if inert is not None and self.plan.start < t:
            # inertialization: B from the switch on, its offset from A decaying
            w = float(inert.weight(t))
            track = self.contact_track() if self.contacts else None
            planted = track is not None and track.applies(t)
            if w < 1.0 or planted:
                lr, _, lp, _ = inert.pose(np.array([t]))
                if self._window_needs_limits():
                    lr, limited = self._limit(lr)
                if planted:  # transfer -> limits -> contacts (.contacts_track)
                    track.apply(t, lr[0], lp[0])
                out = rig.skin_pose(lr, lp, [w])
            else:
                out = rig.evaluate1(ta, tb, 1.0)
        else:
            out = None
            track = self.contact_track() if self.contacts else None
            planted = track is not None and track.applies(t)
            if planted or (0.0 < w < 1.0 and self._window_needs_limits()):
                # the readable path: transfer -> limits -> contacts (.contacts_track)
                lr, _, lp = rig.pose(np.array([ta]), np.array([tb]), np.array([w]))
                if 0.0 < w < 1.0 and self._window_needs_limits():
                    lr, limited = self._limit(lr)
                if planted:
                    track.apply(t, lr[0], lp[0])
                if limited is not None or planted:  # else the fast path's own numbers
                    out = rig.skin_pose(lr, lp, [w])
            if out is None:
                out = rig.evaluate1(ta, tb, w)
        a_t = b_t = None
        if w < 1.0 and not (inert is not None and t > self.plan.start):  # A is not sampled after the switch
            a_t = self._clip_time(0, ta)
        if w > 0.0:
            b_t = self._clip_time(1, tb)
        sa, sb = out.skin
        ga, gb = out.sigma
        return Frame(t, w, a_t, b_t, out.world[0], out.length[0],
                     (CharacterFrame(sa[0], ga[0], 1.0 - w), CharacterFrame(sb[0], gb[0], w)), limited)

    #: below this (radians) past a range, the soft limit moves a rotation by
    #: less than ``x^3 / (3 margin^2)`` ~ 1e-8: a window that never goes further
    #: is drawn by the fast path
    LIMIT_CHECK = 1e-3

    def _window_needs_limits(self) -> bool:
        """Whether the window goes past a joint limit anywhere, found once per
        rig, plan and blend from the window sampled at 240 Hz (vectorised); a
        window that does not is drawn by the fast path, bit for bit as without
        limits."""
        lim = self.joint_limits
        if lim is None:
            return False
        key = (self.rig, self.plan, self.inertial)
        if getattr(self, "_need_key", None) != key:
            p = self.plan
            ts = np.linspace(p.start, p.end, max(32, int(p.length * 240)))[1:-1]
            if self.inertial is not None:
                lr = self.inertial.pose(ts)[0]
            else:
                ta, tb, w = p.times(ts)
                lr = self.rig.pose(ta, tb, w)[0]
            idx = lim.indices(self.meta.skeleton)
            ok = idx >= 0
            ex = lim.select(ok).excess(lr[:, idx[ok]]) if ok.any() else np.zeros(1)
            self._need, self._need_key = bool(ex.max(initial=0.0) > self.LIMIT_CHECK), key
        return self._need

    def _limit(self, lr):
        """``(lr', mask (M,) or None)``: one meta pose ``lr (1, M, 4)`` of the
        window under the joint limits (as it is where none apply)."""
        lim = self.joint_limits
        if lim is None:
            return lr, None
        from ..core.morph_limits import limit_poses
        out, rep = limit_poses(lim, self.meta.skeleton, lr)
        return (out, rep.mask[0]) if rep.hits else (lr, None)

    def evaluate_batch(self, times, out: "FrameBatch | None" = None) -> FrameBatch:
        """N characters at timeline times ``times (N,)`` at once (a crowd).

        ``out``: an earlier batch of the same size whose (crowd-path) arrays are
        overwritten rather than new ones allocated -- what a renderer that
        uploads them every frame wants; the earlier batch then shows this frame."""
        times = np.asarray(times, np.float64).reshape(-1)
        ta, tb, w = self.plan.times(times)
        inert = self.inertial
        if inert is not None:
            out, w = self._inertial_batch(times, ta, tb, w)
            a_used = times <= self.plan.start
        else:
            track = self.contact_track() if self.contacts else None
            inside = np.zeros(times.shape, bool) if track is None else (times > track.t0) & (times < track.t1)
            limits = times.shape[0] <= self.rig.SMALL and self._window_needs_limits()  # a crowd: unlimited
            if inside.any():  # foot contacts: those times by the planted path (.contacts_track)
                limit = None
                if limits:
                    from ..core.morph_limits import limit_poses
                    limit = lambda lr: limit_poses(self.joint_limits, self.meta.skeleton, lr)[0]  # noqa: E731
                out = track.batch(self.rig, times, ta, tb, w, inside, None if out is None else out._out, limit)
            else:
                out = self.rig.evaluate(ta, tb, w, out=None if out is None else out._out)
            a_used = w < 1.0
            if limits:  # the rows the planted path did not draw
                out = self._limit_batch(out, ta, tb, w, skip=inside)
        sa, sb = self.rig.sample_times(ta, tb)
        a_t = np.where(a_used, sa, np.nan)
        b_t = np.where(w > 0.0, sb, np.nan)
        chars = (CharacterFrame(out.skin[0], out.sigma[0], 1.0 - w), CharacterFrame(out.skin[1], out.sigma[1], w))
        return FrameBatch(times, w, a_t, b_t, chars, out)

    def _inertial_batch(self, times, ta, tb, w):
        """:meth:`evaluate_batch` under inertialization: the times inside the
        window by :class:`Inertialization` and :meth:`MorphRig.skin_pose`, the
        others by the crossfade's own evaluation at ``w`` = 0 / 1 (its crowd
        path for many).  Returns ``(RigOutput, w)``."""
        from ..core.morph import RigOutput
        inert, rig = self.inertial, self.rig
        u = times - self.plan.start
        inside = (u > 0.0) & (u < self.plan.length)
        w = inert.weight(times)
        parts = []
        i, o = np.nonzero(inside)[0], np.nonzero(~inside)[0]
        if i.size:
            lr, _, lp, _ = inert.pose(times[i])
            if self._window_needs_limits():
                from ..core.morph_limits import limit_poses
                lr = limit_poses(self.joint_limits, self.meta.skeleton, lr)[0]
            track = self.contact_track() if self.contacts else None
            if track is not None:  # foot contacts, as evaluate (.contacts_track)
                track.apply_rows(times[i], lr, lp)
            parts.append((i, rig.skin_pose(lr, lp, w[i])))
        if o.size:
            parts.append((o, rig.evaluate(ta[o], tb[o], np.where(u[o] <= 0.0, 0.0, 1.0))))
        if len(parts) == 1:
            return parts[0][1], w
        N = times.shape[0]

        def merge(get):
            first = np.asarray(get(parts[0][1]))
            res = np.empty((N,) + first.shape[1:], np.float64)
            for idx, r in parts:
                res[idx] = get(r)
            return res
        return RigOutput(merge(lambda r: r.world), merge(lambda r: r.length),
                         [merge(lambda r: r.skin[k]) for k in (0, 1)],
                         [merge(lambda r: r.sigma[k]) for k in (0, 1)]), w

    def _limit_batch(self, out, ta, tb, w, skip=None):
        """``out`` (a few characters' crossfade) with the rows where a joint limit
        holds a meta joint redrawn from the limited pose, as :meth:`evaluate` does
        (``skip (N,)``: rows already drawn limited, by the contacts' path)."""
        from ..core.morph import RigOutput
        from ..core.morph_limits import limit_poses
        keep = (w > 0.0) & (w < 1.0)
        if skip is not None:
            keep &= ~skip
        rows = np.nonzero(keep)[0]
        if rows.size == 0:
            return out
        rig = self.rig
        lr, _, lp = rig.pose(ta[rows], tb[rows], w[rows])
        lr, rep = limit_poses(self.joint_limits, self.meta.skeleton, lr)
        hit = rep.mask.any(axis=1)
        if not hit.any():
            return out
        sub = rig.skin_pose(lr[hit], lp[hit], w[rows][hit])
        r = rows[hit]

        def put(full, part):
            full = np.array(full, copy=True)
            full[r] = part
            return full
        return RigOutput(put(out.world, sub.world), put(out.length, sub.length),
                         [put(a, b) for a, b in zip(out.skin, sub.skin)],
                         [put(a, b) for a, b in zip(out.sigma, sub.sigma)])

    def _clip_time(self, s: int, t: float) -> float:
        m = (self.a, self.b)[s].motion
        d = m.duration
        if (self.a, self.b)[s].loop and d > 0:
            return t % d
        return min(max(t, 0.0), d)

    # ------------------------------------------------------------ building
    def _set_map(self, mapping: Mapping, fit: bool = False):
        ma, mb = self.a.motion, self.b.motion
        bound, a_side = bind_for_morph(mapping, ma.skeleton, mb.skeleton)
        # Alignment poses: each character's own setting, else the map's for
        # its role (source / target), else the rest pose.
        roles = ("source", "target") if a_side == "source" else ("target", "source")
        from_map = dict(getattr(mapping, "align_pose", None) or {})
        posed = {}  # applied once everything is built: a failure changes nothing
        for c, role in zip((self.a, self.b), roles):
            want = c.align_pose if c.align_pose is not None else from_map.get(role, "rest")
            if want != c.align_setting:
                posed[id(c)] = (c, c.posed(want))
        if posed:
            ma, mb = (posed[id(c)][1][0] if id(c) in posed else c.motion for c in (self.a, self.b))
            bound, a_side = bind_for_morph(mapping, ma.skeleton, mb.skeleton)
        # Pairs with an IK effector on one side only cannot nest in one tree
        # (core/morph_pairs.py): the morph leaves them unpaired, and says so.
        kept, dropped = morph_mapping(bound)
        if kept is not bound.mapping:
            bound = bind_mapping(kept, bound.source, bound.target)
        unnested = []
        while True:
            alignment = align(bound)
            try:
                meta = build_meta_skeleton(alignment, a_side)
                break
            except MetaSkeletonError as e:
                # fit: leave out the pair the error blames (the deeper of two
                # anchors that disagree first) and try again; else refuse
                pairs = bound.mapping.pairs
                cut = next((p for p in e.drop if p in pairs), None) if fit else None
                if cut is None or len(pairs) <= 1:
                    raise
                unnested.append(cut)
                bound = bind_mapping(without_pairs(bound.mapping, [cut]), bound.source, bound.target)
        skins = (self.a.skin_binding(self.path), self.b.skin_binding(self.path))
        rig = MorphRig(meta, (ma, mb), (self.a.loop, self.b.loop), skins)
        for c, p in posed.values():
            c.motion, c.align_setting, c.align_frame, c.align_note = p
        self.mapping, self.bound, self.a_side, self.alignment, self.meta, self.rig = \
            mapping, bound, a_side, alignment, meta, rig
        if dropped and dropped != getattr(self, "morph_dropped", None):
            import warnings
            where = f"{mapping.path}: " if mapping.path else ""
            shown = ", ".join(f"{a} -> {b}" for a, b in dropped[:4]) + (" ..." if len(dropped) > 4 else "")
            warnings.warn(f"{where}{len(dropped)} pairs join an IK effector (a foot outside its leg's chain) "
                          f"to a joint in a chain ({shown}); the morph leaves them unpaired, each figure keeps "
                          f"its own (retarget pairs them)")
        if unnested and unnested != getattr(self, "morph_unnested", None):
            import warnings
            where = f"{mapping.path}: " if mapping.path else ""
            shown = ", ".join(f"{a} -> {b}" for a, b in unnested[:4]) + (" ..." if len(unnested) > 4 else "")
            warnings.warn(f"{where}the meta-skeleton cannot nest {len(unnested)} pairs of the map the same way "
                          f"in both skeletons ({shown}); the morph leaves them unpaired")
        self.morph_dropped = dropped
        self.morph_unnested = unnested
        self._periods = None

    # ------------------------------------------------------------ intents: characters
    def set_align_pose(self, key: str, setting):
        """Character ``key``'s (``"a"``/``"b"``) alignment pose: ``"rest"``,
        ``"auto"``, a frame index, or None (the map's).  Rebuilds alignment
        onwards; a bad setting raises ValueError and changes nothing."""
        c = self.a if key == "a" else self.b
        from ..core.pose_choice import parse_align_pose
        if setting is not None:
            setting = parse_align_pose(setting)
            if isinstance(setting, int) and not setting < c.base_motion.num_frames:
                raise ValueError(f"frame {setting} is not a frame of {key.upper()} "
                                 f"(0..{c.base_motion.num_frames - 1})")
        old = (c.align_pose, c.align_setting, c.motion, c.align_frame, c.align_note)
        c.align_pose = setting
        try:
            self.set_map(self.mapping, keep_frames=True)
        except Exception:
            c.align_pose, c.align_setting, c.motion, c.align_frame, c.align_note = old
            self.set_map(self.mapping, keep_frames=True)
            raise

    def set_placement(self, key: str, units="auto", up="auto"):
        """Character ``key``'s units and up axis (:mod:`morphplayer.core.units`:
        ``"auto"``, a unit name or number; ``"auto"``, ``"Y"``, ``"Z"``): the
        clip and mesh are converted again from the file's frame and everything
        is rebuilt.  Bad values raise ValueError and change nothing."""
        from ..core.units import from_canonical, resolve, to_canonical, transform_mesh
        c = self.a if key == "a" else self.b
        p = c.placement
        file_motion = c.base_motion if p is None else from_canonical(c.base_motion, p)
        newp = resolve(file_motion, units, up, *(p.declared if p is not None else (None, None)))
        new = Character(to_canonical(file_motion, newp), transform_mesh(c.file_mesh, newp), c.loop, c.name,
                        newp, c.align_pose, c.file_mesh)
        old = self.a if key == "a" else self.b
        if key == "a":
            self.a = new
        else:
            self.b = new
        try:
            self.set_map(self.mapping)
        except Exception:
            if key == "a":
                self.a = old
            else:
                self.b = old
            self.set_map(self.mapping)
            raise

    def _set_plan(self, fixed_times=None):
        st = self.settings
        ma, mb = self.a.motion, self.b.motion
        for s, (c, m) in enumerate(((self.a, ma), (self.b, mb))):
            if not c.loop and st.length > m.duration + 1e-9:
                raise ValueError(f"the window ({st.length:g} s) is longer than {'AB'[s]} "
                                 f"({m.duration:g} s)")
        if fixed_times is not None:
            ta0, tb0 = fixed_times
        elif st.at == "auto":
            best = self.matches.best
            ta0, tb0 = best.a_time, best.b_time
        else:
            fa, fb = st.at
            for s, (f, m) in enumerate(((fa, ma), (fb, mb))):
                if not (0 <= f <= m.num_frames - 1):
                    raise ValueError(f"frame {f:g} is out of range for {'AB'[s]} (0..{m.num_frames - 1})")
            ta0, tb0 = fa / ma.fps, fb / mb.fps
        self.plan = TransitionPlan(ta0, tb0, st.length, st.curve, self._warp_periods())
        self.rig.realign(self.plan)
        self.inertial = Inertialization(self.rig, self.plan) if st.blend == "inertialize" else None
        self._contact_track = None

    # ------------------------------------------------------------ foot contacts
    def set_contacts(self, on: bool) -> None:
        """Plant the morph's feet through the window (on by default; as
        ``transition`` writes it) or show the blend as it is."""
        self.contacts = bool(on)

    def contact_track(self):
        """The :class:`~.contacts_track.ContactTrack` of the current settings
        (built on first use after a change), or None where there is nothing
        to plant (crossfade or inertialization, as ``transition`` plants them)."""
        if self._contact_track is None:
            from .contacts_track import ContactTrack
            self._contact_track = ContactTrack(self)
        return self._contact_track if self._contact_track.t0 is not None else None
