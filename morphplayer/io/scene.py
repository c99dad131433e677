"""Scene files: what a :class:`~morphplayer.player.session.Session` loads.

A scene file (``*.scene.json``, UTF-8 JSON), version 1::

    {"version": 1,
     "name": "dog to man", "description": "...",          # optional labels
     "a": {"motion": "dog.glb#Walk", "mesh": "dog.glb", "loop": true, "name": "dog"},
     "b": {"motion": "human.glb#Walk", "mesh": "human.glb"},
     "map": "dog_to_human.map.json",
     "transition": {"at": "auto", "length": 1.5, "curve": "smoothstep", "time_warp": false},
     "camera": {"follow": true, "yaw": 35, "pitch": 12, "fov": 35}}

- ``a`` (required) and ``b``: the two characters, A the one the morph starts
  from.  ``motion`` (required): a motion spec, a ``.bvh`` or a
  ``.glb``/``.gltf`` with an optional ``#Animation``; ``mesh``: a glTF file
  whose skinned mesh is drawn (default: the motion file's own mesh, if it is
  a glTF); ``loop``: play the clip looping (default: decided from the clip,
  :func:`~morphplayer.player.session.looks_like_loop`); ``name``: a label;
  ``units`` (``"auto"`` default, ``"m"``, ``"dm"``, ``"cm"``, ``"mm"``,
  ``"inch"``, ``"cmu"`` or a number, metres per file unit) and ``up``
  (``"auto"`` default, ``"Y"``, ``"Z"``): the file's convention, converted
  at load into Y up, metres (:mod:`morphplayer.core.units`);
  ``align_pose`` (``"rest"``, ``"auto"`` or a frame index; default: the
  map's, else ``"rest"``): the pose alignment uses
  (:mod:`morphplayer.core.pose_choice`).
- ``map``: the joint mapping file (either direction, A -> B or B -> A).
- ``transition``: ``at`` -- ``"auto"``, ``"FA:FB"`` or ``[FA, FB]`` (frame
  indices of A and B where the window opens); ``length`` seconds (> 0);
  ``curve`` -- ``smoothstep``, ``cosine`` or ``linear``; ``time_warp``;
  ``blend`` -- ``crossfade`` (default) or ``inertialize``
  (:mod:`morphplayer.core.inertialize`).
  Missing keys take :class:`~morphplayer.player.session.TransitionSettings`' defaults.
- ``camera``: ``follow`` (bool), ``yaw``/``pitch``/``fov`` degrees (read by
  the viewer and the renderer, not the session).
- ``a.retarget`` / ``b.retarget`` (a scene that is not a morph: no ``map``
  at the top): ``{"from": "dog.glb#Walk", "map": "dog_to_human.map.json"}``
  -- the character plays the ``from`` clip retargeted onto its own skeleton
  (that of its ``motion``, whose clip is then not played) through ``map``
  (either direction), as ``morphplayer retarget`` would
  (:mod:`morphplayer.io.scene_retarget`).  Both keys are required.  The
  paper's "dog on a man" is ``a`` the dog, ``b`` the man with a ``retarget``
  from the dog's walk, played side by side.
- ``morph``: ``"surface"`` (the meta-mesh, :mod:`morphplayer.core.meta_mesh`)
  or ``"dissolve"`` (both meshes dithered); default: surface where both
  characters have meshes (read by the viewer and the renderer).

Every path is relative to the scene file's folder and may not leave it
(:func:`morphplayer.errors.safe_child_path`); a scene inside the built-in
assets folder (:func:`morphplayer.resources.assets_dir`, e.g.
``assets/scenes/``) may name any file in that folder (``../dog.glb``), never
one outside it (:func:`scene_root`).  Unknown keys, wrong types and
missing files are :class:`~morphplayer.errors.InputError` s naming the scene
file, the key (``a.motion``) and, where it can be found, the line.

Both ways: :func:`parse_scene` / :func:`read_scene` read text into a
:class:`SceneSpec`, :func:`format_scene` writes one back (paths made relative
to the scene's folder); ``parse_scene(format_scene(spec), spec.path) == spec``.
:func:`is_morph` says whether a spec is a morph (A, B and a map) or clips
played side by side.

The keys are a table, :data:`SCENE_KEYS`: section -> key -> :class:`Key`.  A
key of kind ``"object"`` opens the section named by its dotted path (``"a"``,
``"transition"``); a section may hold the wildcard key ``"*"`` for free member
names (e.g. per-joint values).  Other parts of the program add their keys by
extending the table (:func:`add_keys`), so checking stays in one place.
"""
from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from ..core.inertialize import BLENDS
from ..core.morph.plan import CURVES
from .textfile import parse_json, read_small_text
from ..errors import InputError, safe_child_path

__all__ = ["Key", "SCENE_KEYS", "add_keys", "SceneSpec", "CharacterSpec", "read_scene", "parse_scene",
           "format_scene", "is_morph", "scene_root", "SCENE_VERSION"]

SCENE_VERSION = 1
MAX_BYTES = 4 << 20


def parse_at(text: str):
    """``"auto"`` or ``"FA:FB"`` (frame indices) -> ``"auto"`` or ``(FA, FB)`` floats."""
    text = str(text).strip()
    if text == "auto":
        return "auto"
    parts = text.split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        fa, fb = float(parts[0]), float(parts[1])
    except ValueError:
        raise ValueError(f"--at must be 'auto' or FA:FB (two frame numbers), not {text!r}") from None
    if not (math.isfinite(fa) and math.isfinite(fb)):
        raise ValueError(f"--at frames must be finite, not {text!r}")
    return fa, fb


@dataclass(frozen=True)
class Key:
    """One scene key: ``kind`` is ``"int"``, ``"number"``, ``"bool"``, ``"str"``,
    ``"path"`` (a file inside the scene's folder), ``"motion"`` (a motion spec
    whose file is such a path), ``"at"``, ``"units"`` (a unit name or a
    positive number), ``"align_pose"`` (rest, auto or a frame), ``"choice"`` (one of ``choices``) or
    ``"object"`` (a section); ``low``/``high`` bound numbers (inclusive;
    ``positive`` excludes 0)."""
    kind: str
    required: bool = False
    choices: tuple = ()
    low: float | None = None
    high: float | None = None
    positive: bool = False
    doc: str = ""


_CHARACTER = {
    "motion": Key("motion", required=True, doc="motion spec: FILE.bvh or FILE.glb[#Animation]"),
    "mesh": Key("path", doc="glTF file with the skinned mesh to draw"),
    "loop": Key("bool", doc="play the clip looping"),
    "name": Key("str", doc="label"),
    "units": Key("units", doc='"auto", "m", "dm", "cm", "mm", "inch", "cmu" or metres per file unit'),
    "up": Key("choice", choices=("auto", "Y", "Z"), doc="the file's up axis"),
    "align_pose": Key("align_pose", doc='"rest", "auto" or a frame index: the pose alignment uses'),
    "retarget": Key("object", doc='{"from": MOTION, "map": MAP}: play MOTION retargeted onto this character'),
}
_RETARGET = {
    "from": Key("motion", required=True, doc="the clip to retarget: FILE.bvh or FILE.glb[#Animation]"),
    "map": Key("path", required=True, doc="joint mapping file between that clip's skeleton and this one"),
}

SCENE_KEYS: dict = {
    "": {
        "version": Key("int", choices=(SCENE_VERSION,), doc="scene format version"),
        "name": Key("str"), "description": Key("str"),
        "a": Key("object", required=True, doc="the character the morph starts from"),
        "b": Key("object", doc="the character it becomes"),
        "map": Key("path", doc="joint mapping file"),
        "transition": Key("object"),
        "camera": Key("object"),
        "view": Key("object", doc="view options the player saved"),
        "morph": Key("choice", choices=("surface", "dissolve"),
                     doc="how the meshes morph: the surface meta-mesh or a dither dissolve "
                         "(default: surface where both characters have meshes)"),
    },
    "a": dict(_CHARACTER),
    "b": dict(_CHARACTER),
    "a.retarget": dict(_RETARGET),
    "b.retarget": dict(_RETARGET),
    "transition": {
        "at": Key("at", doc='"auto", "FA:FB" or [FA, FB]'),
        "length": Key("number", positive=True, doc="window length, seconds"),
        "curve": Key("choice", choices=CURVES),
        "time_warp": Key("bool"),
        "blend": Key("choice", choices=BLENDS, doc="crossfade (default) or inertialize"),
    },
    "camera": {
        "follow": Key("bool"), "yaw": Key("number"), "pitch": Key("number"),
        "fov": Key("number", low=1.0, high=170.0),
    },
    "view": {
        "meshes": Key("bool", doc="draw the skinned meshes"),
        "skeletons": Key("bool", doc="draw the skeletons"),
        "speed": Key("number", positive=True, high=100.0, doc="playback speed"),
        "loop": Key("bool", doc="loop the timeline"),
    },
}


def add_keys(section: str, keys: dict) -> None:
    """Add (or replace) keys of a section; a new section also needs an
    ``"object"`` key naming it in its parent section."""
    SCENE_KEYS.setdefault(section, {}).update(keys)


@dataclass
class CharacterSpec:
    """One character as the scene names it (paths resolved, files not read)."""
    key: str
    motion: Path
    animation: str | None
    mesh: Path | None = None
    loop: bool | None = None
    name: str = ""
    units: object = "auto"
    up: str = "auto"
    align_pose: object = None
    retarget: tuple | None = None   # (clip Path, animation or None, map Path): plays that clip retargeted

    @property
    def motion_spec(self) -> str:
        return f"{self.motion}#{self.animation}" if self.animation is not None else str(self.motion)


@dataclass
class SceneSpec:
    """A checked scene file.  ``sections``: every section's checked values by
    dotted name (``""`` the top level), including keys other parts added."""
    path: Path
    characters: dict
    map: Path | None
    transition: dict
    camera: dict
    name: str = ""
    description: str = ""
    sections: dict = field(default_factory=dict)
    morph: str | None = None


def is_morph(spec: SceneSpec) -> bool:
    """True when the scene is a morph -- characters ``a`` and ``b`` and a
    ``map`` (what a :class:`~morphplayer.player.session.Session` needs) --,
    False for clips that play their own motions."""
    return "b" in spec.characters and spec.map is not None


def scene_root(path) -> Path:
    """The folder a scene file's paths must stay in: the built-in assets
    folder for a scene inside it (``assets/scenes/x.scene.json`` may name
    ``../dog.glb``), else the scene's own folder."""
    from ..resources import assets_dir
    folder = Path(path).resolve().parent
    assets = assets_dir().resolve()
    return assets if folder == assets or assets in folder.parents else folder


# ------------------------------------------------------------------- reading
def read_scene(path) -> SceneSpec:
    """Read and check a scene file (module docstring); InputError if bad."""
    path = Path(path)
    text = read_small_text(path, MAX_BYTES, "scene file")
    return parse_scene(text, path)


def line_of(text: str, key: str, after: int = 0) -> tuple[int | None, int]:
    """Where ``"key":`` first occurs in a scene's JSON ``text`` at or after
    offset ``after``: ``(1-based line, offset just past the colon)``, or
    ``(None, after)`` where it does not (error messages point at the line).
    """
    m = re.compile(r'"' + re.escape(key) + r'"\s*:').search(text, after)
    return (text.count("\n", 0, m.start()) + 1, m.end()) if m else (None, after)


class _Checker:
    def __init__(self, text: str, path: Path):
        self.text, self.path, self.base = text, path, path.parent.resolve()
        self.root = scene_root(path)
        self.sections: dict = {}

    def resolve(self, rel: str) -> Path:
        """``rel`` (relative to the scene's folder) as a path inside :func:`scene_root`."""
        import os
        if self.root == self.base or os.path.isabs(rel) or rel.startswith(("/", "\\")) or rel[1:2] == ":":
            return safe_child_path(self.base, rel, self.path)   # refuses absolute paths
        inner = os.path.relpath((self.base / rel).resolve(), self.root)
        return safe_child_path(self.root, Path(inner).as_posix(), self.path)

    def fail(self, where: str, msg: str, pos: int = 0, key: str | None = None):
        line = None
        if key is not None:
            line, _ = line_of(self.text, key, pos)
        raise InputError(self.path, f"{where}: {msg}" if where else msg, line)

    def section(self, name: str, value, pos: int = 0) -> dict:
        spec = SCENE_KEYS.get(name)
        label = name or "scene"
        if not isinstance(value, dict):
            what = "a JSON object" if name else 'a JSON object {"version": 1, "a": {...}, ...}'
            self.fail("" if not name else name, f"must be {what}, found {type(value).__name__}", pos,
                      name.rsplit(".", 1)[-1] if name else None)
        out = {}
        for k, v in value.items():
            key = spec.get(k) or spec.get("*")
            where = f"{name}.{k}" if name else k
            line, kpos = line_of(self.text, k, pos)
            if key is None:
                known = ", ".join(sorted(x for x in spec if x != "*"))
                raise InputError(self.path, f"{label}: unknown key {k!r} (known: {known})", line)
            out[k] = self.value(where, key, v, kpos, line)
        for k, key in spec.items():
            if key.required and k not in value:
                where = name or "scene"
                what = f" ({key.doc})" if key.doc else ""
                raise InputError(self.path, f"{where}: missing {k!r}{what}", None)
        self.sections[name] = out
        return out

    def value(self, where, key: Key, v, pos, line):
        def bad(msg):
            raise InputError(self.path, f"{where}: {msg}", line)
        kind = key.kind
        if kind == "object":
            return self.section(where, v, pos)
        if kind == "bool":
            if not isinstance(v, bool):
                bad(f"must be true or false, found {json.dumps(v)[:40]}")
            return v
        if kind in ("int", "number"):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                bad(f"must be a number, found {json.dumps(v)[:40]}")
            if kind == "int" and (not isinstance(v, int) and not float(v).is_integer()):
                bad(f"must be a whole number, found {v!r}")
            if key.choices and v not in key.choices:
                bad(f"{v!r} is not supported (only {', '.join(map(str, key.choices))})")
            if key.positive and not v > 0:
                bad(f"must be positive, found {v!r}")
            if key.low is not None and v < key.low or key.high is not None and v > key.high:
                bad(f"must be between {key.low:g} and {key.high:g}, found {v!r}")
            return int(v) if kind == "int" else float(v)
        if kind == "str":
            if not isinstance(v, str):
                bad(f"must be a string, found {json.dumps(v)[:40]}")
            return v
        if kind == "choice":
            if v not in key.choices:
                bad(f"{json.dumps(v)[:40]} is not one of {', '.join(map(str, key.choices))}")
            return v
        if kind == "units":
            from ..core.units import parse_units
            try:
                u = parse_units(v) if not isinstance(v, bool) and isinstance(v, (str, int, float)) else None
            except ValueError as e:
                bad(str(e))
            if u is None:
                bad(f"must be a unit name or a number, found {json.dumps(v)[:40]}")
            return "auto" if u == "auto" else (float(v) if isinstance(v, (int, float)) else v)
        if kind == "align_pose":
            from ..core.pose_choice import parse_align_pose
            if isinstance(v, float) and not v.is_integer() or not isinstance(v, (str, int, float)) or isinstance(v, bool):
                bad(f'must be "rest", "auto" or a frame index, found {json.dumps(v)[:40]}')
            try:
                return parse_align_pose(v)
            except ValueError as e:
                bad(str(e))
        if kind == "at":
            if isinstance(v, list) and len(v) == 2 and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                           for x in v):
                if not all(math.isfinite(x) and x >= 0 for x in v):
                    bad(f"frames must be finite and not negative, found {v!r}")
                return (float(v[0]), float(v[1]))
            if isinstance(v, str):
                try:
                    return parse_at(v)
                except ValueError:
                    pass
            bad(f'must be "auto", "FA:FB" or [FA, FB] (frame indices), found {json.dumps(v)[:40]}')
        if kind in ("path", "motion"):
            if not isinstance(v, str) or not v:
                bad(f"must name a file, found {json.dumps(v)[:40]}")
            anim = None
            rel = v
            if kind == "motion":
                from ..io.load import split_spec
                p, anim = split_spec(v)
                rel = str(p) if anim is not None else v
            try:
                full = self.resolve(rel)
            except InputError as e:
                bad(e.message)
            if not full.exists():
                bad(f"file {rel!r} not found (looked in {self.base})")
            if full.is_dir():
                bad(f"{rel!r} is a folder, not a file")
            return (full, anim) if kind == "motion" else full
        raise ValueError(f"scene key kind {kind!r} unknown")  # a table error, not bad input


def parse_scene(text: str, path="<scene>") -> SceneSpec:
    """Check scene-file text; ``path`` names it in messages and anchors its paths."""
    path = Path(path)
    doc = parse_json(text, path)
    ck = _Checker(text, path)
    top = ck.section("", doc)
    if "version" not in top:
        raise InputError(path, f'missing "version" (this reader knows version {SCENE_VERSION})', 1)
    chars = {}
    for k in ("a", "b"):
        if k in top:
            c = top[k]
            motion, anim = c["motion"]
            rt = c.get("retarget")
            chars[k] = CharacterSpec(k, motion, anim, c.get("mesh"), c.get("loop"), c.get("name", ""),
                                     c.get("units", "auto"), c.get("up", "auto"), c.get("align_pose"),
                                     None if rt is None else rt["from"] + (rt["map"],))
    if "map" in top and any(c.retarget is not None for c in chars.values()):
        line, _ = line_of(text, "retarget")
        raise InputError(path, "retarget: a character plays a retargeted clip only in a scene without a "
                               "morph (leave out the top-level 'map')", line)
    return SceneSpec(path, chars, top.get("map"), dict(top.get("transition", {})), dict(top.get("camera", {})),
                     top.get("name", ""), top.get("description", ""), ck.sections, top.get("morph"))


# ------------------------------------------------------------------- loading


# ------------------------------------------------------------------- writing
_OWN_SECTIONS = ("", "a", "b", "transition", "camera")  # written from SceneSpec's own fields


def _rel(path, folder: Path, what: str, anim: str | None = None) -> str:
    """``path`` (``#anim`` appended) relative to ``folder``, POSIX separators;
    InputError outside the folder's :func:`scene_root`, since scene files may
    only name files inside it."""
    import os
    p = Path(path).resolve()
    rel = os.path.relpath(p, folder.resolve())
    root = scene_root(Path(folder) / "x.scene.json")
    if os.path.relpath(p, root).startswith(".."):
        raise InputError(folder, f"{what} {p} is outside {folder}; save the scene in a folder that holds "
                                 f"its files (scene files may only name files inside their folder)")
    rel = Path(rel).as_posix()
    return f"{rel}#{anim}" if anim else rel


def _json_value(where: str, key: Key | None, v, folder: Path):
    """A checked value back into its JSON form (the inverse of ``_Checker.value``)."""
    kind = key.kind if key is not None else None
    if kind == "object":
        return _json_section(where, v, folder)
    if kind == "path":
        return _rel(v, folder, where)
    if kind == "motion":
        p, anim = v
        return _rel(p, folder, where, anim)
    if kind == "at" and v != "auto":
        return list(v)
    return v


def _json_section(name: str, values: dict, folder: Path) -> dict:
    spec = SCENE_KEYS.get(name, {})
    return {k: _json_value(f"{name}.{k}", spec.get(k) or spec.get("*"), v, folder) for k, v in values.items()}


def _json_character(c: CharacterSpec, folder: Path) -> dict:
    out = {"motion": _rel(c.motion, folder, f"{c.key}'s motion", c.animation)}
    if c.name:
        out["name"] = c.name
    if c.mesh is not None:
        out["mesh"] = _rel(c.mesh, folder, f"{c.key}'s mesh")
    if c.loop is not None:
        out["loop"] = bool(c.loop)
    for k in ("units", "up"):
        if getattr(c, k) != "auto":
            out[k] = getattr(c, k)
    if c.align_pose is not None:
        out["align_pose"] = c.align_pose
    if c.retarget is not None:
        clip, anim, mp = c.retarget
        out["retarget"] = {"from": _rel(clip, folder, f"{c.key}.retarget.from", anim),
                           "map": _rel(mp, folder, f"{c.key}.retarget.map")}
    return out


def format_scene(spec: SceneSpec) -> str:
    """The scene file's text for ``spec`` (the inverse of :func:`parse_scene`).

    Paths are written relative to ``spec.path``'s folder (InputError for one
    outside it); keys left at their defaults (``units``/``up`` ``"auto"``, no
    ``name``, ``mesh``, ``loop`` or ``align_pose``) and empty sections are left
    out; numbers are written as held (the caller rounds); sections other parts
    added (:func:`add_keys`: ``view``, ...) follow ``camera`` in
    ``spec.sections``' order.  JSON with a two-space indent and a final newline.
    """
    folder = Path(spec.path).parent
    out = {"version": SCENE_VERSION}
    if spec.name:
        out["name"] = spec.name
    if spec.description:
        out["description"] = spec.description
    for k in ("a", "b"):
        if k in spec.characters:
            out[k] = _json_character(spec.characters[k], folder)
    if spec.map is not None:
        out["map"] = _rel(spec.map, folder, "the map")
    if spec.morph is not None:
        out["morph"] = spec.morph
    for k, v in (("transition", spec.transition), ("camera", spec.camera)):
        if v:
            out[k] = _json_section(k, v, folder)
    for k, v in (spec.sections or {}).items():
        if "." not in k and k not in _OWN_SECTIONS and v is not None:
            out[k] = _json_section(k, v, folder)
    return json.dumps(out, indent=2) + "\n"
