"""A scene of figures that each play their own clip (no morph): loading.

What ``morphplayer render SCENE`` and the player's single-clip session
(:class:`morphplayer.player.clip_session.ClipSession`) start from.  A SCENE
is a scene file (``*.scene.json``, read by the one scene-format reader,
:mod:`morphplayer.io.scene`) or a plain motion spec (``Fox.glb#Walk``,
``walk.bvh``).  Each character's motion is converted to Y up, metres, its
mesh (the scene's ``mesh``, else the glTF's own, else none: the skeleton is
drawn) bound to the motion's joints by name
(:func:`morphplayer.core.skinning.mesh_joint_map`); a character with a
``retarget`` key plays that clip retargeted onto its skeleton.

:func:`read_clip_scene` leaves the figures where their files put them;
standing them on one floor, side by side, needs the drawn shapes and is the
renderer's (:func:`morphplayer.render.scene.place_characters`;
:func:`morphplayer.player.clip_session.load_clip_scene` does both).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.skinning import mesh_joint_map
from ..errors import InputError
from .load import GLTF_SUFFIXES, is_gltf, load_placed, split_spec, unnamed_choice_note


@dataclass(eq=False)
class SceneCharacter:
    """One figure: its motion, optional skinned mesh, and where it stands.

    joint_map ``(J_mesh,)``: motion joint index for each mesh joint (by name);
    offset ``(3,)``: added to the root so two figures stand side by side;
    retarget: the scene's ``retarget`` (clip path, animation, map path) when
    ``motion`` is that clip retargeted onto this figure (kept for saving);
    placement: how its file's units and axes became Y up, metres
    (:class:`~morphplayer.core.units.Placement`), None if not recorded.
    """
    key: str
    motion: object
    mesh: object = None
    joint_map: np.ndarray | None = None
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    placement: object = None
    retarget: tuple | None = None   # the scene's (clip, animation, map) this figure plays retargeted


@dataclass(eq=False)
class Scene:
    path: Path
    characters: list
    camera: dict = field(default_factory=dict)
    transition: dict | None = None
    map: Path | None = None
    ground_height: float = 0.0
    scale: float = 1.0

    @property
    def fps(self) -> float:
        return max(c.motion.fps for c in self.characters)

    @property
    def duration(self) -> float:
        return max(c.motion.duration for c in self.characters)

def _mesh_of(path: Path, fps: float):
    if not is_gltf(path):
        raise InputError(path, f"a scene mesh must be a glTF file ({', '.join(GLTF_SUFFIXES)}) with a skinned mesh")
    if not path.exists():
        raise InputError(path, "no such file")
    from .gltf import read_gltf
    asset = read_gltf(path, fps=fps)
    if asset.mesh is None:
        raise InputError(path, "holds no skinned mesh")
    return asset.mesh


def load_scene_character(key, motion_spec, mesh_path, where, note_choice=False, units="auto",
                         up="auto") -> SceneCharacter:
    """One character of a scene: the motion of ``motion_spec`` (``walk.bvh``,
    ``fox.glb#Walk``) converted to Y up, metres (``units``/``up``, "auto":
    detected) and its mesh (``mesh_path``, else the glTF's own, else none),
    bound to the motion's joints; ``key`` and ``where`` name it in errors.
    ``note_choice``: warn when a file with several clips had none named."""
    from ..core.units import transform_mesh
    motion, asset, placement = load_placed(motion_spec, units, up)  # Y up, metres
    if note_choice:
        note = unnamed_choice_note(motion_spec, asset)
        if note:
            warnings.warn(note, stacklevel=2)
    mesh = None
    if mesh_path is None and asset is not None:
        mesh = asset.mesh   # the file's own mesh, if any
    elif mesh_path is not None:
        mesh = _mesh_of(Path(mesh_path), motion.fps)
    mesh = transform_mesh(mesh, placement)
    jm = mesh_joint_map(mesh, motion.skeleton, key, where) if mesh is not None else None
    return SceneCharacter(key, motion, mesh, jm, placement=placement)


def _load_scene_file(path: Path) -> Scene:
    """Check the file with the one scene-format reader (:mod:`morphplayer.io.scene`:
    keys, values, paths inside the scene's folder), then load its characters."""
    from .scene import read_scene
    spec = read_scene(path)
    chars = [load_scene_character(k, c.motion_spec, c.mesh, spec.path, units=c.units, up=c.up)
             for k, c in sorted(spec.characters.items())]
    for ch, (k, c) in zip(chars, sorted(spec.characters.items())):
        if c.retarget is not None:   # plays another clip retargeted onto its skeleton
            from .scene_retarget import retarget_onto
            clip, anim, mp = c.retarget
            ch.motion = retarget_onto(ch.motion, f"{clip}#{anim}" if anim else str(clip), mp, spec.path,
                                      c.align_pose, target_mesh=ch.mesh)
            ch.retarget = c.retarget
    return Scene(spec.path, chars, dict(spec.camera or {}), spec.transition or None, spec.map)


def read_clip_scene(spec, units="auto", up="auto") -> Scene:
    """A scene file or a motion spec -> :class:`Scene` (InputError on bad input),
    its figures not placed yet (module doc).
    ``units``/``up``: a motion spec's convention (a scene file says its own per
    character), converted into Y up, metres (:mod:`morphplayer.core.units`)."""
    s = str(spec)
    path, _ = split_spec(s)
    if path.name.endswith(".json"):
        scene = _load_scene_file(path)
    else:
        if not path.exists():
            raise InputError(path, "no such file")
        scene = Scene(path, [load_scene_character("a", s, None, path, note_choice=True, units=units, up=up)])
    return scene
