"""The single-clip session: figures that each play their own clip, no morph.

A scene with one character, or two without a morph, or a plain motion file
(``walk.bvh``, ``Fox.glb#Walk``), plays as a :class:`ClipSession`; a scene
with two characters and a morph plays as a :class:`~.session.Session`.  Both
speak the one player protocol the UI and the renderer use:

- ``duration``, ``fps`` (seconds, frames per second of the timeline) and the
  clock intents (:class:`~.clock.Clock`: play, pause, seek, step, speed, loop);
- ``evaluate(t)``: the poses at time ``t`` (here a :class:`ClipFrame`);
- ``characters`` (each with ``key``/``motion``/``mesh``), ``character(key)``
  and ``meshes`` (``{key: SkinnedMesh}`` the renderer uploads);
- ``bounds(times, samples, relative)``: the world box of what is drawn;
- ``is_morph`` (False here), ``mapping``, ``map_sides``, ``set_map``,
  ``set_twist``, ``camera``, ``view`` (the scene file's saved view options),
  ``specs``/``mesh_files``/``morph`` (the files it came from).

:mod:`.protocol` states the protocol as a :class:`typing.Protocol` and holds
the queries that read either session the same way.

The scene (:class:`morphplayer.io.clip_scene.Scene`) is read by ``io`` and
its figures stood on one floor by the renderer, which knows the drawn shapes;
the renderer's ``place`` is handed in (the player imports nothing from
``render``) and runs again when a character is replaced.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..core.clip_play import mesh_root, play_character
from .clock import Clock


@dataclass
class ClipCharacterFrame:
    """One figure at one time: ``world_rot (J, 4)``, ``world_pos (J, 3)`` of its
    motion's skeleton (offset included), ``skin (J_mesh, 4, 4)`` or None
    without a mesh, ``morph_weights (targets,)`` or None (the clip animates
    none for this mesh: its defaults show)."""
    key: str
    world_rot: np.ndarray
    world_pos: np.ndarray
    skin: np.ndarray | None
    morph_weights: np.ndarray | None = None


@dataclass
class ClipFrame:
    """What :meth:`ClipSession.evaluate` returns: ``time`` and one
    :class:`ClipCharacterFrame` per character, in key order."""
    time: float
    characters: tuple


class ClipSession(Clock):
    """Session over a single-clip scene (module doc).

    scene: the loaded, placed :class:`~morphplayer.io.clip_scene.Scene`;
    place: the renderer's ``place_characters(scene)``; specs ``{key: motion
    spec}`` and mesh_files ``{key: mesh path}``: the files the characters came
    from (display and saving); view: the scene file's saved view options."""

    is_morph = False
    morph = None          # the scene's "morph" key: nothing morphs here
    map_sides = ("a", "b")

    def __init__(self, scene, place, specs=None, mesh_files=None, view=None):
        self.scene = scene
        self.place = place
        self.duration = max(float(scene.duration), 0.0)
        self.fps = float(scene.fps)
        self._init_clock()
        self.path = scene.path
        self.mapping = None
        self.specs = dict(specs or {})
        self.mesh_files = dict(mesh_files or {})
        self.view = dict(view or {})
        if scene.map is not None and len(scene.characters) == 2:
            from ..io.mapfile import read_mapfile
            self.set_map(read_mapfile(scene.map))

    @property
    def characters(self) -> list:
        return self.scene.characters

    @property
    def meshes(self) -> dict:
        """``{character key: SkinnedMesh}`` the renderer must upload."""
        return {c.key: c.mesh for c in self.scene.characters if c.mesh is not None}

    @property
    def camera(self) -> dict:
        return dict(self.scene.camera or {})

    def character(self, key):
        """Character ``key`` (``"a"``/``"b"``), or None."""
        return {c.key: c for c in self.scene.characters}.get(key)

    def set_map(self, mapping):
        """Keep ``mapping`` (shown and saved; nothing morphs): MappingError if it
        does not bind A to B, and then nothing changes."""
        from ..core.correspondence import bind_mapping
        a, b = (c.motion.skeleton for c in self.scene.characters)
        bind_mapping(mapping, a, b)          # refuses a bad map before anything changes
        self.mapping = mapping

    def set_twist(self, joint: str, degrees: float):
        m = self.mapping
        tw = dict(m.twist)
        if degrees == 0.0:
            tw.pop(joint, None)
        else:
            tw[joint] = float(degrees)
        # replace() keeps the map's file path and pair lines (messages, saving).
        self.set_map(replace(m, twist=tw))

    def replace_character(self, key, character, spec=None, mesh_file=None):
        """Character ``key`` becomes ``character`` (a SceneCharacter; ``spec``:
        the motion file it came from, ``mesh_file`` the mesh file it was given,
        None: the motion's own glTF mesh, if any); the figures are placed
        again, the clock keeps its time, a map that no longer fits is dropped."""
        character.key = key
        chars = [c for c in self.scene.characters if c.key != key] + [character]
        self.scene.characters = sorted(chars, key=lambda c: c.key)
        for c in self.scene.characters:
            c.offset = np.zeros(3)
        self.place(self.scene)
        if spec is not None:
            self.specs[key] = spec
        self.mesh_files.pop(key, None)      # the glTF's own mesh, if any
        if mesh_file is not None:
            self.mesh_files[key] = mesh_file
        self.duration = self.scene.duration
        self.fps = self.scene.fps
        self.seek(self.time)
        if self.mapping is not None:
            try:
                self.set_map(self.mapping)
            except Exception:  # noqa: BLE001 - the old map does not fit the new skeleton
                self.mapping = None

    @property
    def ground_height(self) -> float:
        """The floor the figures stand on (the placement's, metres)."""
        return self.scene.ground_height

    @property
    def scale(self) -> float:
        """The largest figure's size (the placement's, metres)."""
        return self.scene.scale

    def evaluate(self, t: float | None = None) -> ClipFrame:
        """The figures at time ``t`` (default: the clock's), each playing its own
        clip (:func:`~morphplayer.core.clip_play.play_character`: looping, travelling on)."""
        return self.evaluate_times([self.time if t is None else float(t)])[0]

    def evaluate_times(self, times) -> list:
        """:meth:`evaluate` at each of ``times (T,)`` seconds, all at once (the
        capture's chunks: one :func:`~morphplayer.core.clip_play.play_character`
        per figure, not one per frame); the clock is not moved."""
        times = np.atleast_1d(np.asarray(times, np.float64))
        plays = [(c.key, play_character(c, times)) for c in self.scene.characters]
        return [ClipFrame(float(t), tuple(
                    ClipCharacterFrame(key, p.world_rot[k], p.world_pos[k],
                                       None if p.skin is None else p.skin[k],
                                       None if p.morph_weights is None else p.morph_weights[k])
                    for key, p in plays))
                for k, t in enumerate(times)]

    def bounds(self, times=None, samples: int = 9, relative: bool = False):
        """``(lo (3,), hi (3,))`` world box of what is drawn at ``times`` (default:
        ``samples`` times over the clip): skinned vertices of the figures with a
        mesh, joints of those without; None if nothing is drawn.  ``relative``:
        each time's points taken relative to the followed point (the figures'
        mean root) on the ground plane."""
        from ..core.skinning import skin_vertices
        times = np.linspace(0.0, self.duration, samples) if times is None else \
            np.asarray(times, np.float64).reshape(-1)
        if times.size == 0 or not self.scene.characters:
            return None
        pts, roots = [], []
        for c in self.scene.characters:          # a figure or two, all times at once
            p = play_character(c, times, morph=False)
            if c.mesh is not None:
                pts.append(skin_vertices(c.mesh, p.skin))
                roots.append(mesh_root(c.mesh, p.skin))
            else:
                pts.append(p.world_pos)
                roots.append(p.world_pos[:, 0])
        o = np.mean(roots, axis=0) * np.array([1.0, 0.0, 1.0]) if relative else np.zeros((times.size, 3))
        p = np.concatenate([q - o[:, None] for q in pts], axis=1)
        lo, hi = p.min(axis=(0, 1)), p.max(axis=(0, 1))
        return (lo, hi) if np.all(np.isfinite(lo)) else None


# --------------------------------------------------------------- loading
def load_clip_scene(spec, place, units="auto", up="auto"):
    """A scene file or a motion spec -> a :class:`~morphplayer.io.clip_scene.Scene`,
    its figures placed: :func:`~morphplayer.io.clip_scene.read_clip_scene`, then
    ``place(scene)`` (the renderer's ``place_characters``, handed in: standing
    figures on the floor needs the drawn shapes, and the player imports nothing
    from ``render``).  InputError on bad input.  ``units``/``up``: a motion
    spec's convention (a scene file says its own per character)."""
    from ..io.clip_scene import read_clip_scene
    scene = read_clip_scene(spec, units, up)
    place(scene)
    return scene


def scene_from_session(session, path, place):
    """The capture :class:`~morphplayer.io.clip_scene.Scene` of a morph
    Session's two characters, reusing its loaded motions and meshes (duck-typed:
    ``characters`` with ``motion`` and ``mesh``, ``camera``), so nothing is read
    from disk a second time; placed by ``place`` (as :func:`load_clip_scene`)."""
    from pathlib import Path
    from ..core.skinning import mesh_joint_map
    from ..io.clip_scene import Scene, SceneCharacter
    chars = [SceneCharacter(k, c.motion, c.mesh,
                            mesh_joint_map(c.mesh, c.motion.skeleton, k, path) if c.mesh is not None else None)
             for k, c in zip("ab", session.characters)]
    scene = Scene(Path(path), chars, dict(session.camera or {}))
    place(scene)
    return scene
