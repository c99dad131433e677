"""Opening: a scene file (or a motion file) into a session, a character's
files into the session shown.  (Saving is :mod:`.scene_save`'s.)

A scene with two characters and a map opens as a morph
:class:`~morphplayer.player.session.Session` (:func:`morphplayer.player.scene.load_session`).
A scene with one character, or a plain motion file (``walk.bvh``,
``Fox.glb#Walk``), opens as a
:class:`~morphplayer.player.clip_session.ClipSession`: each character plays
its own motion, its figures stood on one floor by the renderer
(:func:`morphplayer.player.clip_session.load_clip_scene`), with the same clock intents
and the same protocol (:mod:`morphplayer.player.protocol`).  What the panels
ask of a session is the protocol's; what the UI keeps beside it for drawing
is :mod:`.state`'s.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..player.clip_session import ClipSession
from ..player.protocol import is_morph
from .state import remeasure


def load_session(path):
    """A session for the scene file (or motion file) at ``path``; InputError on
    bad input.  The scene's saved camera and view options come with it
    (``session.camera``, ``session.view``)."""
    from ..io.load import split_spec
    p, _ = split_spec(str(path))
    spec = None
    if p.name.endswith(".json"):
        from ..io.scene import is_morph as scene_is_morph, read_scene
        spec = read_scene(p)
        if scene_is_morph(spec):
            from ..player.scene import load_session as load
            session = load(p)
            remeasure(session)        # here (a worker thread), not on the first frame
            return session
    from ..player.clip_session import load_clip_scene
    from ..render.scene import place_characters
    scene = load_clip_scene(path, place_characters)
    if spec is None:        # a motion file: its own character "a"
        specs, mesh_files, view = {"a": str(p)}, {}, {}
    else:
        specs = {k: c.motion_spec for k, c in spec.characters.items()}
        mesh_files = {k: str(c.mesh) for k, c in spec.characters.items() if c.mesh is not None}
        view = spec.sections.get("view")
    return ClipSession(scene, place_characters, specs, mesh_files, view)


def set_placement(session, key: str, units="auto", up="auto") -> None:
    """Convert character ``key`` again with other units / up axis: a morph is
    rebuilt (its clips are kept in the file's frame), a single-clip figure is
    read again from its files."""
    if not is_morph(session):
        from ..io.clip_scene import load_scene_character
        spec = session.specs.get(key) or str(session.path)
        mesh_file = session.mesh_files.get(key)
        c = load_scene_character(key, spec, mesh_file, session.path, units=units, up=up)
        session.replace_character(key, c, spec, mesh_file)
        return
    session.set_placement(key, units, up)
    remeasure(session)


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
    """``session`` with character ``key`` replaced by ``loaded``; returns
    ``(session to use, suggested)``: a new one for a morph
    (:func:`morphplayer.player.scene.with_character`: the map, alignment and
    meta-skeleton rebuilt, a suggested map where the old one does not fit),
    the same one for single clips."""
    if not is_morph(session):
        session.replace_character(key, loaded.character, loaded.spec)
        return session, False
    from ..player.scene import with_character
    new, suggested = with_character(session, key, loaded.character, loaded.spec)
    remeasure(new)
    return new, suggested
