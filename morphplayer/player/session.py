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
from dataclasses import replace

import numpy as np

from ..core.morph import MorphRig
from ..core.inertialize import Inertialization, shape_weight
from ..core.morph.plan import TransitionPlan
from ..core.correspondence import Mapping, bind_mapping
from ..core.meta_skeleton import MetaSkeletonError, bind_for_morph, build_meta_skeleton, morph_alignment
from ..core.morph_pairs import morph_mapping, without_pairs
from ..core.motion_match import estimate_period, find_matches
from ..io.scene import parse_at  # noqa: F401 - part of this module's API too
from .character import Character, looks_like_loop  # noqa: F401 - part of this module's API
from .clock import Clock
from .frames import CharacterFrame, Frame, FrameBatch  # noqa: F401 - part of this module's API
from .session_batch import SessionBatch
from .session_limits import SessionLimits
from .settings import TransitionSettings

__all__ = ["Character", "TransitionSettings", "Session", "Frame", "FrameBatch", "CharacterFrame",
           "looks_like_loop"]


# -------------------------------------------------------------------- session
class Session(SessionLimits, SessionBatch, Clock):
    """The player state (see module docstring).

    a, b: :class:`Character` s; mapping: the joint map (A -> B or B -> A);
    transition: :class:`TransitionSettings` (default: auto, 1.5 s, smoothstep);
    path: where it came from (messages); camera, view: the scene file's
    saved camera and view options (``meshes``, ``skeletons``, ``speed``,
    ``loop``); specs ``{key: motion spec}``, mesh_files ``{key: mesh path}``:
    the files the characters came from (display and saving); morph: the scene
    file's ``"morph"`` key (None: not set).
    """

    is_morph = True   # the player protocol's flag (a ClipSession plays single clips)

    def __init__(self, a: Character, b: Character, mapping: Mapping,
                 transition: TransitionSettings | None = None, path=None, camera: dict | None = None,
                 fit_map: bool = False, *, view: dict | None = None, specs: dict | None = None,
                 mesh_files: dict | None = None, morph: str | None = None):
        self.a, self.b = a, b
        # fit_map: pairs of a *suggested* map (it carries confidences) that
        # the meta-skeleton cannot nest are left unpaired with a warning
        # (files opened as they are: transition, a scene); a hand-written map
        # is the user's word and is refused, and so is a map set later (an
        # edit in the UI).
        self.fit_map = bool(fit_map) and getattr(mapping, "confidence", None) is not None
        self.path = path
        self.camera = dict(camera or {})
        self.view = dict(view or {})
        self.specs = dict(specs or {})
        self.mesh_files = {k: v for k, v in (mesh_files or {}).items() if v is not None}
        self.morph = morph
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
    # Joint limits (joint_limits, set_limits, the window's check): .session_limits.SessionLimits
    @property
    def characters(self) -> tuple:
        return (self.a, self.b)

    def character(self, key):
        """Character ``key`` (``"a"``/``"b"``), or None."""
        return {"a": self.a, "b": self.b}.get(key)

    @property
    def map_sides(self) -> tuple:
        """Which characters are the map's source and target: ``("a", "b")``, or
        ``("b", "a")`` for a map written B -> A (the session takes either)."""
        return ("b", "a") if self.a_side == "target" else ("a", "b")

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

    # Many characters at once (evaluate_batch): .session_batch.SessionBatch

    def bounds(self, times=None, samples: int = 9, relative: bool = False):
        """``(lo (3,), hi (3,))`` world box of what is drawn at ``times`` (default:
        ``samples`` times over the timeline): the meta-skeleton's joints and each
        visible character's skinned vertices; None if nothing is drawn.
        ``relative``: each time's points taken relative to the meta root on the
        ground plane (the box a camera that follows the root must fit)."""
        from ..core.skinning import skin_vertices
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        if times is None:
            times = np.linspace(0.0, self.duration, samples)
        for t in times:   # a handful of samples, each frame vectorised
            f = self.evaluate(float(t))
            o = f.world_pos[self.meta.top] * np.array([1.0, 0.0, 1.0]) if relative else 0.0
            p = f.world_pos - o
            lo, hi = np.minimum(lo, p.min(0)), np.maximum(hi, p.max(0))
            for c, cf in zip(self.characters, f.characters):
                if c.mesh is not None and cf.weight > 0.0:
                    v = skin_vertices(c.mesh, cf.skin) - o
                    lo, hi = np.minimum(lo, v.min(0)), np.maximum(hi, v.max(0))
        return (lo, hi) if np.all(np.isfinite(lo)) else None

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
            alignment = morph_alignment(bound)   # the plain fit: the meta-skeleton blends bone by bone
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
