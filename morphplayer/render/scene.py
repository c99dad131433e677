"""Scenes for headless capture: what ``morphplayer render SCENE`` draws.

A SCENE (a scene file or a plain motion spec) is read by
:mod:`morphplayer.io.clip_scene` into a :class:`~morphplayer.io.clip_scene.Scene`
and loaded by the player (:func:`morphplayer.player.clip_session.load_clip_scene`,
which hands in :func:`place_characters`); render/ reads no file and takes the
scene by duck typing (``characters`` with ``key``/``motion``/``mesh``/
``joint_map``/``offset``, ``duration``, ``camera``).  This module stands
its figures on one floor, side by side (:func:`place_characters`: the ground
under the lowest *drawn* point, which needs the drawn shapes), and turns a
single-clip session's evaluation into :class:`Frame` s (:func:`clip_frames`:
each character playing its own clip, as ``ClipSession.evaluate_times`` says).  A morph
Session's frames come from :mod:`.session_frames` instead.
"""
from __future__ import annotations

import numpy as np

from ..core.clip_play import clip_poses, mesh_root, play_character
from ..core.fk import end_site_positions
from ..core.skinning import skin_vertices
from .frame import CHARACTER_COLORS, CharacterDraw, Frame, SkeletonDraw
from .skeleton_draw import lowest_point


# --------------------------------------------------------------- evaluate
def _poses(c, times: np.ndarray):
    """:func:`~morphplayer.core.clip_play.clip_poses` of a character (its offset on the root)."""
    return clip_poses(c.motion, times, c.offset)


def place_characters(scene) -> None:
    """Ground height, scale, and side-by-side offsets (needs poses, so done once):
    the ground under the lowest figure, the others lowered onto it."""
    times = np.linspace(0.0, scene.duration, 9)
    sizes, lows, dirs = [], [], []
    for c in scene.characters:
        p = play_character(c, times, morph=False)
        wr, wp = p.world_rot, p.world_pos
        if c.mesh is not None:
            pts = skin_vertices(c.mesh, p.skin)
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


def clip_frames(session, times) -> list:
    """Frames at ``times (T,)`` seconds of a single-clip session (duck-typed on
    the player's ``ClipSession``: ``evaluate_times``, ``character(key)``,
    ``ground_height``, ``scale``): each character playing its own motion, as
    the session evaluates it (one evaluation path for the window and capture).

    ``CharacterDraw.handle`` holds the character's key (``"a"``/``"b"``);
    the caller maps keys to its Renderer's handles (:func:`bind_handles`).
    A morph Session's frames come from :mod:`.session_frames`.
    """
    frames = []
    for cf in session.evaluate_times(times):
        chars, skels, roots = [], [], []
        for f in cf.characters:
            c = session.character(f.key)
            if f.skin is not None:
                chars.append(CharacterDraw(f.key, f.skin, morph_weights=f.morph_weights))
                roots.append(mesh_root(c.mesh, f.skin[None])[0])
            else:
                skels.append(_skeleton_draw(c, f.world_rot, f.world_pos))
                roots.append(f.world_pos[0])
        frames.append(Frame(chars, skels, ground_height=session.ground_height, scale=session.scale,
                            follow=np.mean(roots, axis=0), time=cf.time))
    return frames


def _skeleton_draw(c, wr: np.ndarray, wp: np.ndarray) -> SkeletonDraw:
    """Character ``c`` drawn as its skeleton at one pose ``(J, 4)``, ``(J, 3)``,
    its End Sites included."""
    skel = c.motion.skeleton
    return SkeletonDraw(wp, skel.parents, color=CHARACTER_COLORS.get(c.key, CHARACTER_COLORS["a"]),
                        end_positions=end_site_positions(skel, wr, wp), end_parents=skel.end_parents)


def bind_handles(frame: Frame, handles: dict) -> Frame:
    """Replace scene keys in ``frame.characters`` by renderer handles."""
    from dataclasses import replace
    return replace(frame, characters=[replace(c, handle=handles[c.handle]) for c in frame.characters])


def scene_camera(scene, aspect: float, frames: list | None = None):
    """A camera framing the scene's figures as seen from ``scene.camera``'s
    direction (default: a three-quarter view from slightly above).
    ``scene``: a single-clip session (its :func:`clip_frames` framed where
    ``frames`` is None) or a placed scene with the ``frames`` to frame
    (duck-typed: ``camera``, ``characters``, ``ground_height``, ``duration``).

    The box framed is the figures' extent *relative to the followed point*
    over the clip, so a following camera keeps them in view all along; a
    fixed camera (``"follow": false``) frames the whole path instead.
    Returns a :class:`~morphplayer.render.camera.FollowCamera`: ``rig.at(frame.follow)``.
    """
    from .camera import Camera, FollowCamera
    cam = scene.camera or {}
    follow = bool(cam.get("follow", True))
    if frames is None:
        frames = clip_frames(scene, np.linspace(0.0, scene.duration, 13))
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


def _frame_points(scene, f: Frame) -> np.ndarray:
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
