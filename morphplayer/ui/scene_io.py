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


def _character(session, key):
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
    return _character(session, src).motion, _character(session, tgt).motion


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
    c = _character(session, key)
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
    c = _character(session, key)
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
    c = _character(session, key)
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
    c = _character(session, key)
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


# -------------------------------------------------------------- transition
def has_transition(session) -> bool:
    """Whether the session morphs (two characters and a valid map)."""
    return is_morph(session)


def curve_names() -> list:
    from ..core.morph.plan import CURVES
    return list(CURVES)


def blend_names() -> list:
    from ..core.inertialize import BLENDS
    return list(BLENDS)


def transition_settings(session) -> dict:
    """``{"at": (a frame, b frame), "auto": bool, "length": s, "curve": name,
    "time_warp": bool, "blend": name}``; ``at`` is where the window opens now (the best
    match's frames when automatic)."""
    st, plan = session.settings, session.plan
    fa, fb = session.a.motion.fps, session.b.motion.fps
    at = (int(round(plan.a_start * fa)), int(round(plan.b_start * fb)))
    return {"at": at, "auto": st.at == "auto", "length": st.length, "curve": st.curve,
            "time_warp": st.time_warp, "blend": st.blend}


def set_transition(session, **changes) -> None:
    """``at=(i, j) | "auto"``, ``length=``, ``curve=``, ``time_warp=``, ``blend=``; bad
    values raise (ValueError) and change nothing."""
    at = changes.get("at")
    if at is not None and at != "auto":
        changes["at"] = (float(at[0]), float(at[1]))
    session.set_transition(**changes)


def max_transition_length(session) -> float:
    """The longest window the clips allow (a clamped clip bounds it)."""
    lims = [c.motion.duration for c in session.characters if not c.loop]
    if lims:
        return float(min(lims))
    return float(max(c.motion.duration for c in session.characters))


DISTANCE_KINDS = ("over the window", "per frame")


def distance_key(session, kind: str = DISTANCE_KINDS[0]):
    """Changes whenever the matrix would: the meta-skeleton (map, twists) and the window length."""
    return (id(session.meta), session.settings.length, kind)


def distance_matrix(session, kind: str = DISTANCE_KINDS[0]):
    """``(D, (a frames per cell, b frames per cell))``: the pose distance of the
    session's frame matching (:mod:`morphplayer.core.motion_match`), summed
    over the window from each pair of start frames ("over the window", what
    the candidates minimise; ``inf`` where a window does not fit) or between
    single frames ("per frame"), at its analysis rate."""
    m = session.matches
    D = m.costs if kind == DISTANCE_KINDS[0] else m.distances
    return np.asarray(D), (session.a.motion.fps / m.rate, session.b.motion.fps / m.rate)


def candidates(session) -> list:
    """Ranked ``[(a frame, b frame, cost)]``, best first."""
    fa, fb = session.a.motion.fps, session.b.motion.fps
    return [(m.a_time * fa, m.b_time * fb, m.cost) for m in session.matches.matches]


def weights(session, u):
    """``w(u)`` of the session's curve for ``u`` in 0..1 (inertialization: the
    figure's shape weight)."""
    from ..core.inertialize import shape_weight
    from ..core.morph.plan import weight
    if getattr(session.settings, "blend", "crossfade") == "inertialize":
        return np.asarray(shape_weight(np.asarray(u, np.float64), 1.0))
    return np.asarray(weight(np.asarray(u, np.float64), session.settings.curve))


def window_position(session, t):
    """``u`` in 0..1 of time ``t`` inside the window, or None outside it."""
    win = transition_window(session)
    if win is None or not win[0] <= t <= win[1] or win[1] <= win[0]:
        return None
    return (t - win[0]) / (win[1] - win[0])


def weight_at(session, t):
    """The morph weight at time ``t``, or None without a transition."""
    if not has_transition(session):
        return None
    return float(session.weight_at(t))


def transition_window(session):
    """``(start, end)`` seconds of the morph window on the timeline, or None."""
    if not has_transition(session):
        return None
    return tuple(float(x) for x in session.window)


def weight_curve(session, n: int):
    """``[(u, w(u))]`` over the window, for drawing, or None."""
    if not has_transition(session):
        return None
    return session.weight_curve(n)


# ------------------------------------------------------------------ saving
def scene_files(app, path) -> list:
    """``[(path, text)]`` to write for the scene at ``path``: the scene file
    (:func:`morphplayer.io.scene.format_scene`), and the map beside it when the
    map was edited (UI thread; cheap)."""
    from ..io.scene import CharacterSpec, SceneSpec, format_scene
    s = app.session
    path = Path(path)
    folder = path.parent
    stem = path.name[:-len(".json")] if path.name.endswith(".json") else path.name
    if stem.endswith(".scene"):
        stem = stem[:-len(".scene")]
    chars = {}
    files = []
    for key in ("a", "b"):
        if character_info(s, key) is None:
            continue
        spec, mesh = character_files(s, key)
        file, _, anim = str(spec).partition("#")
        c = CharacterSpec(key, Path(file), anim or None, None if mesh is None else Path(mesh))
        ch = _character(s, key)
        if is_morph(s) and ch.name and ch.name not in ("a", "b", Path(file).stem):
            c.name = ch.name
        pl = placement_info(s, key)
        if pl is not None:
            c.units, c.up = pl["units"], pl["up"]
        al = align_info(s, key)
        if al is not None:
            c.align_pose = al["setting"]
        c.retarget = getattr(ch, "retarget", None)   # a preview figure playing a retargeted clip
        chars[key] = c
    map_path = None
    m = mapping(s)
    if m is not None:
        from ..io.mapfile import format_mapfile
        src = map_file(s)
        old = _map_on_disk(src) if src is not None else None
        same = old is not None and old.pairs == m.pairs and old.twist == m.twist
        if same:
            map_path = Path(src)
        else:
            map_path = folder / f"{stem}.map.json"
            files.append((map_path, format_mapfile(m)))
    cam = app.camera.to_dict()
    st = app.renderer.settings
    view = {"meshes": bool(st.show_meshes), "skeletons": bool(st.show_skeletons),
            "speed": _num(s.speed), "loop": bool(s.loop)}
    scene = SceneSpec(path, chars, map_path, transition_file_settings(s) or {},
                      {"yaw": round(cam["yaw"], 3), "pitch": round(cam["pitch"], 3),
                       "fov": round(cam["fov"], 3), "follow": cam["follow"]},
                      sections={"view": view},
                      morph=getattr(app.panels.get("viewport"), "morph", None))   # the View > Morph choice
    files.append((path, format_scene(scene)))
    return files


_MAP_CACHE: dict = {}


def _map_on_disk(path):
    """The map file at ``path`` as read (cached by size and mtime: autosave asks
    every few seconds and must not reread it), or None if unreadable."""
    from ..io.mapfile import read_mapfile
    try:
        st = Path(path).stat()
    except OSError:
        return None
    key = (str(path), st.st_size, st.st_mtime_ns)
    if key not in _MAP_CACHE:
        try:
            _MAP_CACHE.clear()
            _MAP_CACHE[key] = read_mapfile(path)
        except Exception:  # noqa: BLE001 - an unreadable file is not the same map
            return None
    return _MAP_CACHE[key]


def write_files(files) -> list:
    """Write each ``(path, text)`` atomically, in order (the map before the
    scene that names it); worker thread."""
    from ..errors import atomic_write
    for p, text in files:
        with atomic_write(p, "w") as f:
            f.write(text)
    return [p for p, _ in files]


def character_files(session, key):
    """``(motion spec, mesh path or None)`` of character ``key``, absolute."""
    if not is_morph(session):
        spec = session.specs[key]
        base = Path(session.path).parent
        file, _, anim = spec.partition("#")
        p = Path(file) if Path(file).is_absolute() else base / file
        mesh = session.mesh_files.get(key)
        return (f"{p}#{anim}" if anim else str(p)), mesh
    i = info(session)
    return str(i.specs[key]), i.meshes.get(key)


def map_file(session):
    m = mapping(session)
    return getattr(m, "path", None) if m is not None else None


def transition_file_settings(session):
    """The scene file's ``transition`` object for the session's settings."""
    if not is_morph(session):
        return session.scene.transition
    st = session.settings
    at = "auto" if st.at == "auto" else [_num(st.at[0]), _num(st.at[1])]
    out = {"at": at, "length": _num(st.length), "curve": st.curve}
    if st.time_warp:
        out["time_warp"] = True
    if st.blend != "crossfade":
        out["blend"] = st.blend
    return out


def _num(x):
    x = float(x)
    return int(x) if x.is_integer() else round(x, 6)
