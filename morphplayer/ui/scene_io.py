"""The one place the UI meets the player layer: load a scene into a session,
turn a session's frame into what the Renderer draws, save a scene.

Panels call the session's intent methods through these functions; what
needs knowledge of how the :class:`~morphplayer.player.session.Session` and
the :class:`~morphplayer.render.Renderer` fit (mesh handles, dissolve
weights, the meta-skeleton drawn, bounds for framing, the transition window
on the timeline, the map's orientation) lives here, so a change on either
side is one edit here.

A scene with two characters and a map opens as a Session (the morph).  A
scene with one character, or a plain motion file (``walk.bvh``,
``Fox.glb#Walk``), opens as a
:class:`~morphplayer.player.clip_session.ClipSession`: each character plays
its own motion (drawn through :func:`morphplayer.render.scene.frames_from_scene`),
with the same clock intents and the same protocol (there is nothing to morph).
"""
from __future__ import annotations

import weakref
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..player.clip_session import ClipSession
# The transition panel's queries (transition_query.py), re-exported: the panels reach them here.
from .transition_query import (  # noqa: F401 - re-exported
    DISTANCE_KINDS, blend_names, candidates, curve_names, distance_key, distance_matrix, has_transition,
    max_transition_length, set_transition, transition_file_settings, transition_settings, transition_window,
    weight_at, weight_curve, weights, window_position)


def _scene_specs(path):
    """``({"a": motion spec}, {"a": mesh path})`` as a scene file names them
    (absolute, read by :func:`morphplayer.io.scene.read_scene`); a motion file
    is its own character ``a``."""
    from ..errors import InputError
    from ..io.scene import read_scene
    p = Path(path)
    if not p.name.endswith(".json"):
        return {"a": str(p)}, {}
    try:
        spec = read_scene(p)
    except InputError:
        return {}, {}
    return ({k: c.motion_spec for k, c in spec.characters.items()},
            {k: str(c.mesh) for k, c in spec.characters.items() if c.mesh is not None})


# ------------------------------------------------------------------ sessions
@dataclass
class SessionInfo:
    """What the UI keeps beside a Session: the files its characters came from
    (for display and saving) and the ground height and figure size (for the
    ground grid, shadows and framing), measured once."""
    specs: dict = field(default_factory=dict)     # key -> motion spec (absolute path[#Anim])
    meshes: dict = field(default_factory=dict)    # key -> mesh file or None (the motion's own glTF mesh)
    ground: float = 0.0
    scale: float = 1.0
    morph: str | None = None                      # the scene file's "morph" key (None: not set)


_INFO: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def is_morph(session) -> bool:
    """Whether ``session`` morphs (a :class:`~morphplayer.player.session.Session`)
    rather than plays single clips (:class:`ClipSession`): the protocol's flag."""
    return bool(getattr(session, "is_morph", False))


def info(session) -> SessionInfo:
    i = _INFO.get(session)
    if i is None:
        i = _INFO[session] = SessionInfo()
        _measure(session, i)
    return i


def _measure(session, i: SessionInfo) -> None:
    """Ground height (lowest skinned vertex or joint over the clip) and size."""
    from ..render.session_frames import measure_session
    i.ground, i.scale = measure_session(session)


def load_session(path):
    """A session for the scene file (or motion file) at ``path``; InputError on
    bad input.  The scene's saved view options end up in ``session.view``."""
    session = _load_session(path)
    view = {}
    if str(path).endswith(".json"):
        from ..io.scene import read_scene
        view = dict(read_scene(path).sections.get("view") or {})
    session.view = view
    return session


def view_settings(session) -> dict:
    """The view options the scene file holds (``meshes``, ``skeletons``,
    ``speed``, ``loop``): what :func:`load_session` read, possibly empty."""
    return dict(getattr(session, "view", None) or {})


def _load_session(path):
    from ..io.load import split_spec
    p, _ = split_spec(str(path))
    if p.name.endswith(".json"):
        from ..io.scene import is_morph as scene_is_morph, read_scene
        spec = read_scene(p)
        if scene_is_morph(spec):
            from ..player.scene import load_session as load
            session = load(p)
            i = SessionInfo({k: c.motion_spec for k, c in spec.characters.items()},
                            {k: c.mesh for k, c in spec.characters.items()}, morph=spec.morph)
            _measure(session, i)
            _INFO[session] = i
            return session
    from ..render.scene import load_scene, place_characters
    scene = load_scene(path)
    specs, mesh_files = _scene_specs(scene.path)
    return ClipSession(scene, place_characters, specs, mesh_files)


def meshes(session) -> dict:
    """``{character key: SkinnedMesh}`` the renderer must upload."""
    return session.meshes


def render_frame(session, handles: dict):
    """The Renderer's :class:`Frame` at the session's current time."""
    return render_frame_at(session, handles, session.time)


def render_frame_at(session, handles: dict, t: float):
    """The Renderer's :class:`Frame` at time ``t`` (the session's clock is not moved).

    Morph: A's mesh drawn with visibility ``1 - w``, B's with ``w`` and the
    complementary dither (the renderer's dissolve); the skinning matrices
    already carry the session's shrink of one-side parts.  The meta-skeleton
    is added as a skeleton, coloured from A's colour to B's with ``w`` (shown
    when the view shows skeletons, or when a character has no mesh)."""
    if not is_morph(session):
        from ..render.scene import frames_from_scene
        f = frames_from_scene(session.scene, [float(t)])[0]
        return replace(f, characters=[replace(c, handle=handles[c.handle]) for c in f.characters
                                      if c.handle in handles])
    from ..render.session_frames import META_KEY, session_frame
    i = info(session)
    # Always hand the meta-skeleton over: the view decides whether to show it.
    # A meta-mesh among the handles means the surface morph (the viewport's choice).
    return session_frame(session, t, handles, i.ground, i.scale, skeleton=True,
                         morph="surface" if META_KEY in handles else "dissolve")


def bounds(session, times=None, samples: int = 9, relative: bool = False):
    """``(lo, hi)`` world box of what is drawn at ``times`` (default: over the
    clip), for frame-all; ``None`` if nothing is drawn.  ``relative``: each
    time's points taken relative to the root on the ground plane (the box a
    camera that follows the root must fit)."""
    from ..core.skinning import skin_vertices
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    meshes_ = meshes(session)
    if times is None:
        times = np.linspace(0.0, session.duration, samples)
    if is_morph(session):
        for t in times:
            f = session.evaluate(float(t))
            o = f.world_pos[session.meta.top] * np.array([1.0, 0.0, 1.0]) if relative else 0.0
            p = f.world_pos - o
            lo, hi = np.minimum(lo, p.min(0)), np.maximum(hi, p.max(0))
            for key, c, cf in zip("ab", session.characters, f.characters):
                if c.mesh is not None and cf.weight > 0.0:
                    v = skin_vertices(c.mesh, cf.skin) - o
                    lo, hi = np.minimum(lo, v.min(0)), np.maximum(hi, v.max(0))
        return (lo, hi) if np.all(np.isfinite(lo)) else None
    from ..render.scene import frames_from_scene
    for t in times:
        f = frames_from_scene(session.scene, [t])[0]
        o = np.asarray(f.follow) * np.array([1.0, 0.0, 1.0]) if relative and f.follow is not None else 0.0
        for c in f.characters:
            m = meshes_.get(c.handle)
            if m is None:
                continue
            p = skin_vertices(m, np.asarray(c.skin)) - o
            lo, hi = np.minimum(lo, p.reshape(-1, 3).min(0)), np.maximum(hi, p.reshape(-1, 3).max(0))
        for s in f.skeletons:
            p = np.asarray(s.positions).reshape(-1, 3) - o
            lo, hi = np.minimum(lo, p.min(0)), np.maximum(hi, p.max(0))
    if not np.all(np.isfinite(lo)):
        return None
    return lo, hi


def map_sides(session) -> tuple:
    """Which characters are the map's source and target: ``("a", "b")``, or
    ``("b", "a")`` for a map written B -> A (the session takes either)."""
    if is_morph(session) and session.a_side == "target":
        return ("b", "a")
    return ("a", "b")


def character(session, key):
    """Character ``key`` of either session kind (a player Character or a scene's), or None."""
    if not is_morph(session):
        return session.character(key)
    return session.a if key == "a" else session.b


def motions(session):
    """``(source motion, target motion or None)`` in the map's direction
    (the correspondence panel lists the map's source on the left)."""
    if not is_morph(session):
        cs = session.characters
        return cs[0].motion, (cs[1].motion if len(cs) > 1 else None)
    src, tgt = map_sides(session)
    return character(session, src).motion, character(session, tgt).motion


def skeletons(session):
    """``(source skeleton, target skeleton or None)`` in the map's direction."""
    ms, mt = motions(session)
    return ms.skeleton, (mt.skeleton if mt is not None else None)


def character_names(session) -> tuple:
    """Display names of the map's source and target characters."""
    if not is_morph(session):
        cs = session.characters
        return tuple(Path(session.specs.get(c.key, c.key).split("#")[0]).stem for c in cs) + ("",) * (2 - len(cs))
    return tuple(display_name(session, k) for k in map_sides(session))


def display_name(session, key: str) -> str:
    """A character's label: its scene name, else its motion file's stem."""
    c = character(session, key)
    if c is None:
        return ""
    if is_morph(session):
        if c.name and c.name not in ("a", "b"):
            return c.name
        spec = info(session).specs.get(key)
        if spec:
            return Path(str(spec).split("#")[0]).stem
        return c.motion.name or key.upper()
    return Path(session.specs.get(key, key).split("#")[0]).stem


def mapping(session):
    """The session's current (valid) :class:`Mapping`, or None."""
    return getattr(session, "mapping", None)


def check_mapping(session, m) -> None:
    """Raise the core's MappingError if ``m`` cannot be the session's map:
    binding (names, many-to-many, crossed ancestry) and, for a morph, the
    meta-skeleton (pairs that nest differently) -- what ``set_map`` checks,
    without building the rig."""
    src, tgt = skeletons(session)
    if is_morph(session):
        from ..core.alignment import align
        from ..core.meta_skeleton import bind_for_morph, build_meta_skeleton
        bound, side = bind_for_morph(m, session.a.motion.skeleton, session.b.motion.skeleton)
        build_meta_skeleton(align(bound), side)
    else:
        from ..core.correspondence import bind_mapping
        bind_mapping(m, src, tgt)


def apply_mapping(session, m) -> None:
    """Make ``m`` the session's map (MappingError if refused; nothing changes then)."""
    session.set_map(m)


def twists(session) -> dict:
    m = mapping(session)
    return dict(m.twist) if m is not None else {}


def set_twist(session, joint: str, degrees: float) -> None:
    session.set_twist(joint, float(degrees))


def character_spec(session, key: str) -> str | None:
    """The motion file (``file.glb#Anim``) character ``key`` came from, shown
    relative to the working folder."""
    from .panels.files import display_path
    spec = session.specs.get(key) if not is_morph(session) else info(session).specs.get(key)
    if spec is None:
        return None
    file, _, anim = str(spec).partition("#")
    shown = display_path(file) if Path(file).is_absolute() else file
    return f"{shown}#{anim}" if anim else shown


def character_info(session, key: str) -> dict | None:
    """``{"name", "joints", "frames", "fps", "duration", "mesh", "loop", "skeleton"}`` or None."""
    c = character(session, key)
    if c is None:
        return None
    m = c.motion
    return {"name": display_name(session, key), "joints": m.skeleton.num_joints, "frames": m.num_frames,
            "fps": m.fps, "duration": m.duration, "mesh": c.mesh is not None,
            "loop": bool(getattr(c, "loop", False)), "skeleton": m.skeleton}


UNIT_CHOICES = ("auto", "m", "dm", "cm", "mm", "inch", "cmu")
UP_CHOICES = ("auto", "Y", "Z")


def placement_info(session, key: str) -> dict | None:
    """Character ``key``'s units and up axis: ``{"units", "up"}`` the settings
    (``"auto"`` or a value), ``"unit"``, ``"up_axis"``, ``"scale"`` what they
    resolved to, ``"summary"`` how they were chosen; None when not recorded."""
    c = character(session, key)
    p = getattr(c, "placement", None)
    if p is None:
        return None
    return {"units": p.asked[0], "up": p.asked[1], "unit": p.unit, "up_axis": p.up, "scale": p.scale,
            "summary": p.summary()}


def set_placement(session, key: str, units="auto", up="auto") -> None:
    """Convert character ``key`` again with other units / up axis (the morph is
    rebuilt; a preview character is read again)."""
    if not is_morph(session):
        from ..io.clip_scene import load_scene_character
        spec = session.specs.get(key) or str(session.path)
        mesh_file = session.mesh_files.get(key)
        c = load_scene_character(key, spec, mesh_file, session.path, units=units, up=up)
        session.replace_character(key, c, spec)
        if mesh_file is not None:
            session.mesh_files[key] = mesh_file
        return
    session.set_placement(key, units, up)
    _measure(session, info(session))


def align_info(session, key: str) -> dict | None:
    """Character ``key``'s alignment pose: ``{"setting"}`` (``"rest"``,
    ``"auto"``, a frame, or None for the map's), ``"frame"`` (the frame used,
    None for the rest pose), ``"note"``, ``"frames"``; None for a preview."""
    if not is_morph(session):
        return None
    c = character(session, key)
    return {"setting": c.align_pose, "frame": c.align_frame, "note": c.align_note,
            "frames": c.base_motion.num_frames}


def set_align_pose(session, key: str, setting) -> None:
    session.set_align_pose(key, setting)
    _measure(session, info(session))


@dataclass
class LoadedCharacter:
    """A character read in the background, not yet part of any session."""
    spec: str
    character: object      # player Character (morph) or io SceneCharacter (single clips)
    name: str


def load_character(spec: str, for_preview: bool = False) -> LoadedCharacter:
    """Read a character's files (worker thread): motion, and the glTF's mesh if any."""
    spec = str(spec)
    name = Path(spec.split("#")[0]).stem
    if for_preview:
        from ..io.clip_scene import load_scene_character
        return LoadedCharacter(spec, load_scene_character("?", spec, None, spec), name)
    from ..player.scene import load_character as load
    return LoadedCharacter(spec, load(spec, None, None, name), name)


def set_character(session, key: str, loaded: LoadedCharacter):
    """``session`` with character ``key`` replaced; returns the session to use
    (a new one for a morph: the map, alignment and meta-skeleton are rebuilt).
    If the map does not fit the new skeleton, a suggested map replaces it
    (reported by the caller from the returned flag).  Returns ``(session, suggested)``."""
    if not is_morph(session):
        session.replace_character(key, loaded.character, loaded.spec)
        return session, False
    from ..core.correspondence import Mapping, MappingError
    from ..player.session import Session
    a, b = session.a, session.b
    if key == "a":
        a = loaded.character
    else:
        b = loaded.character
    suggested = False
    try:
        new = Session(a, b, session.mapping, session.settings, path=session.path, camera=session.camera)
    except (MappingError, ValueError):
        from ..core.suggest import suggest_mapping
        sug = suggest_mapping(a.motion.skeleton, b.motion.skeleton, source_motion=a.motion, target_motion=b.motion,
                              for_morph=True)
        if not sug:
            raise InputError(loaded.spec, "the map does not fit this character and no joint of A has a "
                                          "confident partner in B") from None
        m = Mapping(tuple((p.source, p.target) for p in sug), {}, confidence=tuple(p.confidence for p in sug))
        from ..player.session import TransitionSettings
        settings = session.settings
        try:
            new = Session(a, b, m, settings, path=session.path, camera=session.camera)
        except ValueError:          # e.g. the window no longer fits: start from the defaults
            new = Session(a, b, m, TransitionSettings(), path=session.path, camera=session.camera)
        suggested = True
    old = info(session)
    i = SessionInfo(dict(old.specs), dict(old.meshes))
    i.specs[key], i.meshes[key] = loaded.spec, None
    _measure(new, i)
    _INFO[new] = i
    new.speed, new.loop = session.speed, session.loop
    new.seek(session.time)
    return new, suggested


def camera_settings(session) -> dict | None:
    return dict(session.camera or {})


def overlay_lines(session) -> list:
    lines = [f"t = {session.time:.2f} s"]
    if is_morph(session):
        f_w = session.weight_at(session.time)
        names = [display_name(session, "a"), display_name(session, "b")]
        what = names[0] if f_w <= 0 else names[1] if f_w >= 1 else f"{names[0]} -> {names[1]}"
        lines.append(f"{what}   w = {f_w:.2f}")
    else:
        moved = [f"{display_name(session, c.key)} plays {Path(c.retarget[0]).name}"
                 f"{'#' + c.retarget[1] if c.retarget[1] else ''} retargeted"
                 for c in session.characters if getattr(c, "retarget", None) is not None]
        lines.append(f"preview: {'; '.join(moved)}" if moved else "preview: each character plays its own motion")
    return lines


def frame_rate(session) -> float:
    return float(getattr(session, "fps", 30.0))

