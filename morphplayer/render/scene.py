"""Scenes for headless capture: what ``morphplayer render SCENE`` draws.

A SCENE argument is a scene file (``*.scene.json``) or a plain motion spec
(``Fox.glb#Walk``, ``walk.bvh``).  Scene file, version 1 (asset paths are
relative to the scene file and must stay inside its folder)::

    {"version": 1,
     "a": {"motion": "dog.glb#Walk", "mesh": "dog.glb"},
     "b": {"motion": "human.glb#Walk", "mesh": "human.glb"},
     "map": "dog_to_human.map.json",
     "transition": {...},                  # read by the player's Session
     "camera": {"yaw": 35, "pitch": 12, "fov": 35, "follow": true}}

``a`` is required, ``b``, ``map``, ``transition`` and ``camera`` are optional;
per character ``motion`` is required and ``mesh`` (a glTF file with a skinned
mesh) optional: without one the skeleton is drawn.  Unknown keys are errors
(a typo must not be ignored silently).

:func:`frames_from_scene` turns a scene and times into :class:`Frame` s.
Until the player's ``Session.evaluate(t)`` exists it plays each character's
own motion, side by side when there are two; the capture code only calls
``frames_from_scene``, so a Session-backed replacement plugs in there.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.fk import end_site_positions, fk, fk_affine
from ..core.skinning import affine_from_linear, skin_vertices, skinning_matrices, skinning_matrices_from_world
from ..errors import InputError
from ..io.load import GLTF_SUFFIXES, is_gltf, load_placed, split_spec, unnamed_choice_note
from .frame import CharacterDraw, Frame, SkeletonDraw
from .skeleton_draw import lowest_point

SKELETON_COLORS = {"a": (0.95, 0.62, 0.20, 1.0), "b": (0.25, 0.55, 0.95, 1.0)}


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

# ---------------------------------------------------------------- loading
def _mesh_of(path: Path, fps: float):
    if not is_gltf(path):
        raise InputError(path, f"a scene mesh must be a glTF file ({', '.join(GLTF_SUFFIXES)}) with a skinned mesh")
    if not path.exists():
        raise InputError(path, "no such file")
    from ..io.gltf import read_gltf
    asset = read_gltf(path, fps=fps)
    if asset.mesh is None:
        raise InputError(path, "holds no skinned mesh")
    return asset.mesh


def _bind(key, motion, mesh, where):
    """Mesh joint -> motion joint, by name."""
    names = motion.skeleton.index
    missing = [n for n in mesh.skeleton.names if n not in names]
    if missing:
        shown = ", ".join(repr(n) for n in missing[:4]) + (" ..." if len(missing) > 4 else "")
        raise InputError(where, f"{key}: the mesh has joints the motion lacks: {shown}")
    return np.array([names[n] for n in mesh.skeleton.names], np.int64)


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
    jm = _bind(key, motion, mesh, where) if mesh is not None else None
    return SceneCharacter(key, motion, mesh, jm, placement=placement)


def load_scene(spec, units="auto", up="auto") -> Scene:
    """A scene file or a motion spec -> :class:`Scene` (InputError on bad input).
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
    place_characters(scene)
    return scene


def _load_scene_file(path: Path) -> Scene:
    """Check the file with the one scene-format reader (:mod:`morphplayer.io.scene`:
    keys, values, paths inside the scene's folder), then load its characters."""
    from ..io.scene import read_scene
    spec = read_scene(path)
    chars = [load_scene_character(k, c.motion_spec, c.mesh, spec.path, units=c.units, up=c.up)
             for k, c in sorted(spec.characters.items())]
    for ch, (k, c) in zip(chars, sorted(spec.characters.items())):
        if c.retarget is not None:   # plays another clip retargeted onto its skeleton
            from ..io.scene_retarget import retarget_onto
            clip, anim, mp = c.retarget
            ch.motion = retarget_onto(ch.motion, f"{clip}#{anim}" if anim else str(clip), mp, spec.path,
                                      c.align_pose)
            ch.retarget = c.retarget
    return Scene(spec.path, chars, dict(spec.camera or {}), spec.transition or None, spec.map)


def scene_from_session(session, path) -> Scene:
    """The capture :class:`Scene` of a morph Session's two characters, reusing
    its loaded motions and meshes (duck-typed: ``characters`` with ``motion``
    and ``mesh``, ``camera``), so nothing is read from disk a second time."""
    chars = [SceneCharacter(k, c.motion, c.mesh,
                            _bind(k, c.motion, c.mesh, path) if c.mesh is not None else None)
             for k, c in zip("ab", session.characters)]
    scene = Scene(Path(path), chars, dict(session.camera or {}))
    place_characters(scene)
    return scene


# --------------------------------------------------------------- evaluate
def _poses(c: SceneCharacter, times: np.ndarray):
    """``(world_rot, world_pos, world_lin | None)`` ``(T, J, ...)`` of a
    character's own motion (``world_lin`` only where the clip animates scale).

    The clip loops; a clip that travels (a walk) keeps travelling: each loop
    adds the clip's horizontal root displacement, so the figure walks on
    instead of jumping back."""
    m = c.motion
    D = m.duration
    if D > 0:
        n = np.floor(times / D)
        local_t = times - n * D
    else:
        n, local_t = np.zeros_like(times), np.zeros_like(times)
    lr, rp, lp = m.sample(local_t)
    step = m.root_pos[-1] - m.root_pos[0]
    step[1] = 0.0
    rp = rp + n[:, None] * step + c.offset
    ls = m.sample_scale(local_t)
    if ls is None:
        return fk(m.skeleton, lr, rp, lp) + (None,)
    return fk_affine(m.skeleton, lr, rp, lp, ls)


def _morph_weights(c: SceneCharacter, times: np.ndarray):
    """``(T, targets)`` morph weights of ``c``'s clip at ``times`` (looped as
    :func:`_poses`), or None: the clip animates none (the mesh's defaults
    show), or its weights are not for this mesh's targets."""
    m, morph = c.motion, getattr(c.mesh, "morph", None)
    if m.morph_weights is None or morph is None or m.morph_weights.shape[1] != morph.count:
        return None
    D = m.duration
    return m.sample_morph(times - np.floor(times / D) * D if D > 0 else np.zeros_like(times))


def _skin(c: SceneCharacter, wr, wp, lin):
    """Skinning matrices of ``c.mesh`` from a :func:`_poses` result (affine
    where the clip animates scale, so the mesh scales as the file says)."""
    j = c.joint_map
    if lin is None:
        return skinning_matrices(wr[:, j], wp[:, j], c.mesh.inverse_bind)
    return skinning_matrices_from_world(affine_from_linear(lin[:, j], wp[:, j]), c.mesh.inverse_bind)


def place_characters(scene: Scene) -> None:
    """Ground height, scale, and side-by-side offsets (needs poses, so done once):
    the ground under the lowest figure, the others lowered onto it."""
    times = np.linspace(0.0, scene.duration, 9)
    sizes, lows, dirs = [], [], []
    for c in scene.characters:
        wr, wp, lin = _poses(c, times)
        if c.mesh is not None:
            pts = skin_vertices(c.mesh, _skin(c, wr, wp, lin))
            sizes.append(c.mesh.size())
            low = float(pts[..., 1].min())
        else:
            # drawn as a skeleton: the ground under its lowest drawn vertex (End
            # Site bones included), so its feet touch the ground
            low = lowest_point([_skeleton_draw(c, wr[k], wp[k]) for k in range(len(times))])
            sizes.append(c.motion.skeleton.height())
        lows.append(low)
        d = c.motion.root_pos[-1] - c.motion.root_pos[0]
        d[1] = 0
        dirs.append(d)
    scene.scale = float(max(sizes))
    scene.ground_height = float(min(lows))
    if len(scene.characters) == 2:
        d = dirs[0] if np.linalg.norm(dirs[0]) > 0.05 * sizes[0] else np.array([0.0, 0.0, 1.0])
        side = np.cross([0.0, 1.0, 0.0], d / np.linalg.norm(d))
        gap = 0.45 * (sizes[0] + sizes[1])
        a, b = scene.characters
        a.offset = -0.5 * gap * side
        b.offset = +0.5 * gap * side
        # Start both from the same spot along the walk so they stay abreast.
        b.offset = b.offset + (a.motion.root_pos[0] - b.motion.root_pos[0]) * np.array([1.0, 0.0, 1.0])
    # Each on the one floor: files keep theirs at different heights (MakeHuman's
    # feet 0.9 m below its root at the origin, CMU's at 0).
    for c, low in zip(scene.characters, lows):
        c.offset = c.offset + np.array([0.0, scene.ground_height - low, 0.0])


def frames_from_scene(scene: Scene, times) -> list:
    """Frames at ``times (T,)`` seconds: each character playing its own motion.

    ``CharacterDraw.handle`` holds the character's key (``"a"``/``"b"``);
    the caller maps keys to its Renderer's handles (:func:`bind_handles`).
    Replaced by the player's ``Session.evaluate`` for the morph.
    """
    times = np.atleast_1d(np.asarray(times, np.float64))
    per_char = []
    for c in scene.characters:
        wr, wp, lin = _poses(c, times)
        if c.mesh is not None:
            per_char.append((c, _skin(c, wr, wp, lin), None, _morph_weights(c, times)))
        else:
            per_char.append((c, None, (wr, wp), None))
    frames = []
    for k, t in enumerate(times):
        chars, skels = [], []
        for c, skin, pose, mw in per_char:
            if skin is not None:
                chars.append(CharacterDraw(c.key, skin[k], morph_weights=None if mw is None else mw[k]))
            else:
                skels.append(_skeleton_draw(c, pose[0][k], pose[1][k]))
        follow = np.mean([_root(c, skin, None if pose is None else pose[1], k) for c, skin, pose, _ in per_char],
                         axis=0)
        frames.append(Frame(chars, skels, ground_height=scene.ground_height, scale=scene.scale,
                            follow=follow, time=float(t)))
    return frames


def _skeleton_draw(c: SceneCharacter, wr: np.ndarray, wp: np.ndarray) -> SkeletonDraw:
    """Character ``c`` drawn as its skeleton at one pose ``(J, 4)``, ``(J, 3)``,
    its End Sites included."""
    skel = c.motion.skeleton
    return SkeletonDraw(wp, skel.parents, color=SKELETON_COLORS.get(c.key, SKELETON_COLORS["a"]),
                        end_positions=end_site_positions(skel, wr, wp), end_parents=skel.end_parents)


def _root(c, skin, wp, k):
    if wp is not None:
        return wp[k, 0]
    # Root joint of the mesh = joint 0 of its skeleton; its posed position is
    # the skinning matrix applied to its bind position.
    bind0 = np.linalg.inv(c.mesh.inverse_bind[0])[:3, 3]
    return skin[k, 0, :3, :3] @ bind0 + skin[k, 0, :3, 3]


def bind_handles(frame: Frame, handles: dict) -> Frame:
    """Replace scene keys in ``frame.characters`` by renderer handles."""
    from dataclasses import replace
    return replace(frame, characters=[replace(c, handle=handles[c.handle]) for c in frame.characters])


def scene_camera(scene: Scene, aspect: float, frames: list | None = None):
    """A camera framing the scene's figures as seen from ``scene.camera``'s
    direction (default: a three-quarter view from slightly above).

    The box framed is the figures' extent *relative to the followed point*
    over the clip, so a following camera keeps them in view all along; a
    fixed camera (``"follow": false``) frames the whole path instead.
    Returns a :class:`~morphplayer.render.camera.FollowCamera`: ``rig.at(frame.follow)``.
    """
    from .camera import Camera, FollowCamera
    cam = scene.camera or {}
    follow = bool(cam.get("follow", True))
    if frames is None:
        frames = frames_from_scene(scene, np.linspace(0.0, scene.duration, 13))
    pts = []
    for f in frames:
        p = [_frame_points(scene, f)]
        ref = np.array([f.follow[0], 0.0, f.follow[2]]) if follow else np.zeros(3)
        pts.append(np.concatenate(p) - ref)
    pts = np.concatenate(pts)
    lo, hi = pts.min(0), pts.max(0)
    lo[1] = min(lo[1], scene.ground_height)
    c = Camera.framing(lo, hi, aspect, yaw_deg=float(cam.get("yaw", 35.0)),
                       pitch_deg=float(cam.get("pitch", 12.0)), fov_y_deg=float(cam.get("fov", 35.0)))
    return FollowCamera(c, "xz" if follow else "")


def _frame_points(scene: Scene, f: Frame) -> np.ndarray:
    """Points that bound a frame's figures: skinned vertices (subsampled) or joints."""
    by_key = {c.key: c for c in scene.characters}
    pts = [s.positions.reshape(-1, 3) for s in f.skeletons]
    pts += [s.end_positions.reshape(-1, 3) for s in f.skeletons if s.end_positions is not None]
    from ..core.skinning import skin_points
    for cd in f.characters:
        if cd.handle == "ab" and len(scene.characters) == 2:
            # the surface meta-mesh: A's skinning matrices then B's; framed by
            # the meshes of the sides still (or already) visible, as the
            # dissolve's two characters are
            ja = scene.characters[0].mesh.inverse_bind.shape[0]
            w = 0.0 if cd.morph is None else float(np.max(cd.morph))
            draws = [(c, sk) for c, sk, seen in ((scene.characters[0], cd.skin[:ja], w < 1.0),
                                                 (scene.characters[1], cd.skin[ja:], w > 0.0)) if seen]
        else:
            c = by_key.get(cd.handle) if isinstance(cd.handle, str) else None
            draws = [] if c is None else [(c, cd.skin)]
        for c, skin in draws:
            m = c.mesh
            step = max(1, m.num_vertices // 2000)
            pts.append(skin_points(m.positions[::step], m.joints[::step], m.weights[::step], skin))
    return np.concatenate(pts)
