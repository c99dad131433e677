"""Scene files into live sessions: the player side of the scene format.

The format itself (keys, checking, paths confined to the scene's folder) is
:mod:`morphplayer.io.scene`, shared with the renderer's capture; this module
loads the characters and builds the :class:`~morphplayer.player.session.Session`
(and a new one when a character is replaced: :func:`with_character`).
"""
from __future__ import annotations

from pathlib import Path

from ..errors import InputError
from ..io.load import GLTF_SUFFIXES, is_gltf
from ..io.scene import (SCENE_KEYS, SCENE_VERSION, CharacterSpec, Key, SceneSpec, line_of,  # noqa: F401
                        add_keys, is_morph, parse_scene, read_scene)
from .session import Character, Session, TransitionSettings

__all__ = ["Key", "SCENE_KEYS", "add_keys", "SceneSpec", "CharacterSpec", "read_scene", "parse_scene",
           "load_session", "load_character", "session_from_files", "with_character", "SCENE_VERSION"]


def load_character(spec, mesh=None, loop=None, key: str = "a", where=None, *, units="auto", up="auto",
                   align_pose=None, notes=None):
    """A :class:`~morphplayer.player.session.Character` from a motion spec and an
    optional mesh file (default: the motion's own glTF mesh), converted into
    the canonical frame (Y up, metres) by ``units``/``up`` (``"auto"``:
    detected, :mod:`morphplayer.core.units`); ``align_pose``: ``"rest"``,
    ``"auto"``, a frame, or None for the map's.  ``notes``: a list that gets
    one line per conversion ``auto`` chose (for stderr)."""
    from ..core.motion import MotionError
    from ..core.skeleton import SkeletonError
    from ..core.units import transform_mesh
    from ..io.load import load_placed, split_spec
    mpath, _ = split_spec(spec)
    try:
        motion, asset, placement = load_placed(spec, units, up)  # one read of a glTF gives motion and mesh
        m = None
        if mesh is not None:
            mesh = Path(mesh)
            if not is_gltf(mesh):
                raise InputError(mesh, f"a mesh must be a glTF file ({', '.join(GLTF_SUFFIXES)}) "
                                       "with a skinned mesh")
            from ..io.gltf import read_gltf
            m = read_gltf(mesh, fps=motion.fps).mesh
            if m is None:
                raise InputError(mesh, "holds no skinned mesh")
        elif asset is not None:
            m = asset.mesh
        c = Character(motion, transform_mesh(m, placement), loop, key, placement, align_pose, m)
    except (MotionError, SkeletonError) as e:
        raise InputError(mpath, str(e)) from None
    except ValueError as e:  # an align pose frame outside the clip
        raise InputError(where or mpath, f"{key}.align_pose: {e}") from None
    if notes is not None and placement.note and not placement.identity:
        notes.append(f"{key} ({mpath.name}): {placement.summary()}")
    return c


def load_session(path):
    """A :class:`~morphplayer.player.session.Session` for the scene file at ``path``."""
    from ..core.correspondence import MappingError
    from ..io.mapfile import read_mapfile
    spec = read_scene(path)
    path = spec.path
    if not is_morph(spec):
        missing = [k for k, absent in (("b", "b" not in spec.characters), ("map", spec.map is None)) if absent]
        raise InputError(path, f"a morph needs {' and '.join(repr(k) for k in missing)} "
                               f"(characters 'a' and 'b' and a 'map')")
    chars = []
    for k in ("a", "b"):
        c = spec.characters[k]
        try:
            chars.append(load_character(c.motion_spec, c.mesh, c.loop, c.name or k, path, units=c.units,
                                        up=c.up, align_pose=c.align_pose))
        except InputError as e:
            if e.path == str(path):  # about the scene file itself (its align_pose): say where in it
                text = path.read_text(encoding="utf-8-sig")
                line, _ = line_of(text, "align_pose", line_of(text, k)[1])
                raise InputError(path, e.message, line) from None
            raise InputError(path, f"{k}: {e}") from None
    mapping = read_mapfile(spec.map)
    tr = spec.transition
    try:
        settings = TransitionSettings(**{k: v for k, v in tr.items()})
        return Session(chars[0], chars[1], mapping, settings, path=path, camera=spec.camera, fit_map=True,
                       view=spec.sections.get("view"), morph=spec.morph,
                       specs={k: c.motion_spec for k, c in spec.characters.items()},
                       mesh_files={k: c.mesh for k, c in spec.characters.items()})
    except MappingError:
        raise
    except ValueError as e:
        line, _ = line_of(spec.path.read_text(encoding="utf-8-sig"), "transition")
        raise InputError(path, f"transition: {e}", line) from None


def session_from_files(a_spec, b_spec, map_path, *, a_mesh=None, b_mesh=None, transition=None,
                       loops=(None, None)) -> Session:
    """A :class:`~morphplayer.player.session.Session` from motion specs
    (``walk.bvh``, ``dog.glb#Walk``) and a map file, without a scene file; a
    glTF motion brings its own mesh unless one is given."""
    from ..io.mapfile import read_mapfile
    a = load_character(a_spec, a_mesh, loops[0], "a")
    b = load_character(b_spec, b_mesh, loops[1], "b")
    return Session(a, b, read_mapfile(map_path), transition, path=map_path)


def with_character(session: Session, key: str, character: Character, spec: str):
    """``(new Session, suggested)``: ``session`` with character ``key`` replaced
    by ``character`` (read from the motion ``spec``), its settings, clock and
    the other character kept.  If the map does not fit the new skeleton, a
    suggested map replaces it (``suggested`` True; the default transition
    where the old window no longer fits); InputError naming ``spec`` when no
    joint of A has a confident partner in B."""
    from ..core.correspondence import Mapping, MappingError
    a, b = session.a, session.b
    if key == "a":
        a = character
    else:
        b = character
    specs = dict(session.specs)
    specs[key] = spec
    mesh_files = {k: v for k, v in session.mesh_files.items() if k != key}   # the glTF's own mesh, if any
    kw = dict(path=session.path, camera=session.camera, specs=specs, mesh_files=mesh_files)
    suggested = False
    try:
        new = Session(a, b, session.mapping, session.settings, **kw)
    except (MappingError, ValueError):
        from ..core.suggest import suggest_mapping
        sug = suggest_mapping(a.motion.skeleton, b.motion.skeleton, source_motion=a.motion, target_motion=b.motion,
                              for_morph=True)
        if not sug:
            raise InputError(spec, "the map does not fit this character and no joint of A has a "
                                   "confident partner in B") from None
        m = Mapping(tuple((p.source, p.target) for p in sug), {}, confidence=tuple(p.confidence for p in sug))
        try:
            new = Session(a, b, m, session.settings, **kw)
        except ValueError:          # e.g. the window no longer fits: start from the defaults
            new = Session(a, b, m, TransitionSettings(), **kw)
        suggested = True
    new.speed, new.loop = session.speed, session.loop
    new.seek(session.time)
    return new, suggested
