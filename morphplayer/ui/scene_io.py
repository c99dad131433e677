"""The one place the UI meets the player layer: load a scene into a session,
turn a session's frame into what the Renderer draws, save a scene.

Panels call the session's intent methods directly; what needs knowledge of
how the session and the renderer fit (handles, bounds, the transition
window on the timeline) lives here, so a change of either side is one edit.

Until the player's :class:`~morphplayer.player.session.Session` exists in a
checkout, :class:`PreviewSession` stands in: it plays each character's own
motion side by side through :func:`morphplayer.render.scene.frames_from_scene`
(no morph), with the same clock intents, so the viewer still works.
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np


# ------------------------------------------------------------------ clock
class Clock:
    """Playback state: time, playing, speed, loop over ``[0, duration]``."""

    def __init__(self, duration: float, fps: float):
        self.duration = max(float(duration), 0.0)
        self.fps = float(fps)
        self.time = 0.0
        self.playing = False
        self.speed = 1.0
        self.loop = True

    def play(self):
        if not self.loop and self.time >= self.duration:
            self.time = 0.0
        self.playing = True

    def pause(self):
        self.playing = False

    def seek(self, t: float):
        self.time = float(min(max(t, 0.0), self.duration))

    def step(self, frames: int = 1):
        self.playing = False
        k = round(self.time * self.fps) + int(frames)
        self.seek(k / self.fps)

    def set_speed(self, speed: float):
        if not (np.isfinite(speed) and speed > 0):
            raise ValueError(f"speed must be a positive number, not {speed!r}")
        self.speed = float(speed)

    def set_loop(self, loop: bool):
        self.loop = bool(loop)

    def advance(self, dt: float):
        if not self.playing:
            return
        t = self.time + dt * self.speed
        if t > self.duration:
            if self.loop and self.duration > 0:
                t = t % self.duration
            else:
                t, self.playing = self.duration, False
        self.time = t


class PreviewSession(Clock):
    """Stand-in session over :mod:`morphplayer.render.scene` (see module doc)."""

    preview = True

    def __init__(self, scene):
        super().__init__(scene.duration, scene.fps)
        self.scene = scene
        self.path = scene.path
        self.mapping = None
        self.specs, self.meshes_files = _scene_specs(scene.path)
        if scene.map is not None and len(scene.characters) == 2:
            from ..io.mapfile import read_mapfile
            self.set_map(read_mapfile(scene.map))

    def set_map(self, mapping):
        from ..core.correspondence import bind_mapping
        a, b = (c.motion.skeleton for c in self.scene.characters)
        bind_mapping(mapping, a, b)          # refuses a bad map before anything changes
        self.mapping = mapping

    def replace_character(self, key, character):
        from ..render.scene import _place
        character.key = key
        chars = [c for c in self.scene.characters if c.key != key] + [character]
        self.scene.characters = sorted(chars, key=lambda c: c.key)
        for c in self.scene.characters:
            c.offset = np.zeros(3)
        _place(self.scene)
        self.specs[key] = character.spec
        self.meshes_files.pop(key, None)      # the glTF's own mesh, if any
        self.duration = self.scene.duration
        self.fps = self.scene.fps
        self.seek(self.time)
        if self.mapping is not None:
            try:
                self.set_map(self.mapping)
            except Exception:  # noqa: BLE001 - the old map does not fit the new skeleton
                self.mapping = None

    def set_twist(self, joint: str, degrees: float):
        from ..core.correspondence import Mapping
        m = self.mapping
        tw = dict(m.twist)
        if degrees == 0.0:
            tw.pop(joint, None)
        else:
            tw[joint] = float(degrees)
        self.set_map(Mapping(m.pairs, tw, m.source, m.target, m.confidence))

    def evaluate(self, t: float):
        from ..render.scene import frames_from_scene
        return frames_from_scene(self.scene, [t])[0]


def _scene_specs(path):
    """``({"a": motion spec}, {"a": absolute mesh path})`` as a scene file names them."""
    import json
    p = Path(path)
    if not p.name.endswith(".json"):
        return {"a": str(p)}, {}
    try:
        js = json.loads(p.read_text(encoding="utf-8"))
        specs = {k: js[k]["motion"] for k in ("a", "b") if isinstance(js.get(k), dict) and "motion" in js[k]}
        meshes_ = {k: str(p.parent / js[k]["mesh"]) for k in ("a", "b")
                   if isinstance(js.get(k), dict) and isinstance(js[k].get("mesh"), str)}
        return specs, meshes_
    except (OSError, ValueError, KeyError, TypeError):
        return {}, {}


# ------------------------------------------------------------------ loading
def load_session(path):
    """A session for the scene file (or motion file) at ``path``; InputError on bad input."""
    from ..render.scene import load_scene
    return PreviewSession(load_scene(path))


def meshes(session) -> dict:
    """``{character key: SkinnedMesh}`` the renderer must upload."""
    if isinstance(session, PreviewSession):
        return {c.key: c.mesh for c in session.scene.characters if c.mesh is not None}
    return {}


def render_frame(session, handles: dict):
    """The Renderer's :class:`Frame` at the session's current time."""
    return render_frame_at(session, handles, session.time)


def render_frame_at(session, handles: dict, t: float):
    """The Renderer's :class:`Frame` at time ``t`` (the session's clock is not moved)."""
    f = session.evaluate(float(t))
    return replace(f, characters=[replace(c, handle=handles[c.handle]) for c in f.characters
                                  if c.handle in handles])


def bounds(session, times=None, samples: int = 9):
    """``(lo, hi)`` world box of what is drawn at ``times`` (default: over the
    clip), for frame-all; ``None`` if nothing is drawn."""
    from ..core.skinning import skin_vertices
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    meshes_ = meshes(session)
    if times is None:
        times = np.linspace(0.0, session.duration, samples)
    for t in times:
        f = session.evaluate(t)
        for c in f.characters:
            m = meshes_.get(c.handle)
            if m is None:
                continue
            p = skin_vertices(m, np.asarray(c.skin))
            lo, hi = np.minimum(lo, p.reshape(-1, 3).min(0)), np.maximum(hi, p.reshape(-1, 3).max(0))
        for s in f.skeletons:
            p = np.asarray(s.positions).reshape(-1, 3)
            lo, hi = np.minimum(lo, p.min(0)), np.maximum(hi, p.max(0))
    if not np.all(np.isfinite(lo)):
        return None
    return lo, hi


def skeletons(session):
    """``(A's skeleton, B's skeleton or None)``."""
    if isinstance(session, PreviewSession):
        cs = session.scene.characters
        return cs[0].motion.skeleton, (cs[1].motion.skeleton if len(cs) > 1 else None)
    return None, None


def character_names(session) -> tuple:
    """Display names of A and B (their motion files)."""
    if isinstance(session, PreviewSession):
        cs = session.scene.characters
        return tuple(Path(session.specs.get(c.key, c.key).split("#")[0]).stem for c in cs) + ("",) * (2 - len(cs))
    return ("A", "B")


def mapping(session):
    """The session's current (valid) :class:`Mapping`, or None."""
    return getattr(session, "mapping", None)


def apply_mapping(session, m) -> None:
    """Make ``m`` the session's map (MappingError if refused; nothing changes then)."""
    session.set_map(m)


def twists(session) -> dict:
    m = mapping(session)
    return dict(m.twist) if m is not None else {}


def set_twist(session, joint: str, degrees: float) -> None:
    session.set_twist(joint, float(degrees))


def character_spec(session, key: str) -> str | None:
    """The motion file (``file.glb#Anim``) character ``key`` came from."""
    if isinstance(session, PreviewSession):
        return session.specs.get(key)
    return None


def character_info(session, key: str) -> dict | None:
    """``{"name", "joints", "frames", "fps", "duration", "mesh", "skeleton"}`` or None."""
    if isinstance(session, PreviewSession):
        cs = {c.key: c for c in session.scene.characters}
        c = cs.get(key)
        if c is None:
            return None
        m = c.motion
        name = Path(session.specs.get(key, c.key)).name
        return {"name": name, "joints": m.skeleton.num_joints, "frames": m.num_frames, "fps": m.fps,
                "duration": m.duration, "mesh": c.mesh is not None, "skeleton": m.skeleton}
    return None


def load_character(spec: str):
    """Read a character's files (worker thread): motion, and the glTF's mesh if any."""
    from ..render.scene import _character
    c = _character("?", str(spec), None, str(spec))
    c.spec = str(spec)
    return c


def set_character(session, key: str, character) -> None:
    """Make ``character`` (from :func:`load_character`) character ``key``."""
    if isinstance(session, PreviewSession):
        session.replace_character(key, character)
        return
    raise NotImplementedError


def camera_settings(session) -> dict | None:
    if isinstance(session, PreviewSession):
        return dict(session.scene.camera or {})
    return None


def overlay_lines(session) -> list:
    lines = [f"t = {session.time:.2f} s"]
    w = weight_at(session, session.time)
    if w is not None:
        lines.append(f"morph w = {w:.2f}")
    if getattr(session, "preview", False):
        lines.append("preview: each character plays its own motion")
    return lines


def frame_rate(session) -> float:
    return float(getattr(session, "fps", 30.0))


# -------------------------------------------------------------- transition
CURVES = ["smoothstep", "cosine", "linear"]


def has_transition(session) -> bool:
    """Whether the session can morph (two characters, a valid map)."""
    return hasattr(session, "set_transition") and skeletons(session)[1] is not None


def curve_names() -> list:
    return list(CURVES)


def transition_settings(session) -> dict:
    """``{"at": (i, j), "auto": bool, "length": s, "curve": name, "time_warp": bool}``."""
    return dict(session.transition_settings())


def set_transition(session, **changes) -> None:
    """``at=(i, j) | "auto"``, ``length=``, ``curve=``, ``time_warp=``."""
    session.set_transition(**changes)


def max_transition_length(session) -> float:
    return float(getattr(session, "max_transition_length", session.duration))


def distance_key(session):
    """Changes whenever the distance matrix would (map, twists, settings)."""
    return getattr(session, "distance_version", None)


def distance_matrix(session):
    """``(frames of A, frames of B)`` pose distances, or None."""
    return session.distance_matrix()


def candidates(session) -> list:
    """Ranked ``[(i, j, cost)]``, best first."""
    return list(session.candidates()) if hasattr(session, "candidates") else []


def weights(session, u):
    """``w(u)`` of the current curve for ``u`` in 0..1."""
    return session.weights(u)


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
    win = transition_window(session)
    if win is None:
        return None
    if t <= win[0]:
        return 0.0
    if t >= win[1]:
        return 1.0
    return float(np.asarray(weights(session, np.array([window_position(session, t)])))[0])


def transition_window(session):
    """``(start, end)`` seconds of the morph window on the timeline, or None."""
    if not has_transition(session):
        return None
    return tuple(float(x) for x in session.transition_window())


def weight_curve(session, n: int):
    """``[(u, w(u))]`` over the window, for drawing, or None."""
    if not has_transition(session):
        return None
    u = np.linspace(0.0, 1.0, n)
    return list(zip(u.tolist(), np.asarray(weights(session, u), np.float64).tolist()))


# ------------------------------------------------------------------ saving
def _rel(asset, folder: Path, what: str) -> str:
    """``asset`` (path, maybe with ``#Anim``) relative to ``folder``; refused
    outside it, since scene files may only name files inside their folder."""
    import os
    from ..errors import InputError
    file, _, anim = str(asset).partition("#")
    p = Path(file).resolve()
    rel = os.path.relpath(p, folder.resolve())
    if rel.startswith(".."):
        raise InputError(folder, f"{what} {p} is outside {folder}; save the scene in a folder that holds "
                                 f"its files (scene files may only name files inside their folder)")
    rel = Path(rel).as_posix()
    return f"{rel}#{anim}" if anim else rel


def scene_files(app, path) -> list:
    """``[(path, text)]`` to write for the scene at ``path``: the scene file,
    and the map beside it when the map was edited (UI thread; cheap)."""
    import json
    s = app.session
    path = Path(path)
    folder = path.parent
    stem = path.name[:-len(".json")] if path.name.endswith(".json") else path.name
    if stem.endswith(".scene"):
        stem = stem[:-len(".scene")]
    out = {"version": 1}
    files = []
    for key in ("a", "b"):
        info = character_info(s, key)
        if info is None:
            continue
        spec, mesh = character_files(s, key)
        c = {"motion": _rel(spec, folder, f"{key}'s motion")}
        if mesh is not None:
            c["mesh"] = _rel(mesh, folder, f"{key}'s mesh")
        out[key] = c
    m = mapping(s)
    if m is not None:
        from ..io.mapfile import format_mapfile, read_mapfile
        src = map_file(s)
        same = False
        if src is not None and Path(src).exists():
            try:
                old = read_mapfile(src)
                same = old.pairs == m.pairs and old.twist == m.twist
            except Exception:  # noqa: BLE001 - an unreadable file is not the same map
                same = False
        if same:
            out["map"] = _rel(src, folder, "the map")
        else:
            mp = folder / f"{stem}.map.json"
            files.append((mp, format_mapfile(m)))
            out["map"] = mp.name
    tr = transition_file_settings(s)
    if tr is not None:
        out["transition"] = tr
    cam = app.camera.to_dict()
    out["camera"] = {"yaw": round(cam["yaw"], 3), "pitch": round(cam["pitch"], 3),
                     "fov": round(cam["fov"], 3), "follow": cam["follow"]}
    files.append((path, json.dumps(out, indent=2) + "\n"))
    return files


def write_files(files) -> list:
    """Write each ``(path, text)`` atomically, in order (the map before the
    scene that names it); worker thread."""
    from ..errors import atomic_write
    for p, text in files:
        with atomic_write(p, "w") as f:
            f.write(text)
    return [p for p, _ in files]


def save_scene(app, path) -> list:
    """Save the scene (and its edited map) to ``path`` now."""
    return write_files(scene_files(app, path))


def character_files(session, key):
    """``(motion spec, mesh path or None)`` of character ``key``, absolute."""
    if isinstance(session, PreviewSession):
        spec = session.specs[key]
        base = Path(session.scene.path).parent
        file, _, anim = spec.partition("#")
        p = Path(file) if Path(file).is_absolute() else base / file
        mesh = session.meshes_files.get(key)
        return (f"{p}#{anim}" if anim else str(p)), mesh
    raise NotImplementedError


def map_file(session):
    m = mapping(session)
    return getattr(m, "path", None) if m is not None else None


def transition_file_settings(session):
    """The scene file's ``transition`` object for the session's settings."""
    if isinstance(session, PreviewSession):
        return session.scene.transition
    tr = transition_settings(session)
    out = {"at": "auto" if tr.get("auto") else [int(tr["at"][0]), int(tr["at"][1])],
           "length": float(tr["length"]), "curve": tr["curve"]}
    if tr.get("time_warp"):
        out["time_warp"] = True
    return out
