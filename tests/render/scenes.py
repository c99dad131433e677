"""Helpers shared by the render tests: scenes drawn to images."""
from __future__ import annotations

from pathlib import Path

import pytest

from morphplayer.player.clip_session import ClipSession, load_clip_scene
from morphplayer.render.scene import bind_handles, clip_frames, place_characters, scene_camera
from morphplayer.resources import assets_dir

ASSETS = assets_dir()
SIZE = (320, 180)


def asset(name: str) -> Path:
    p = ASSETS / name
    if not p.exists():
        pytest.skip(f"built-in asset {p} not generated yet")
    return p


def load_scene(spec, units="auto", up="auto"):
    """A scene file or motion spec, read and placed as ``morphplayer render`` does."""
    return load_clip_scene(spec, place_characters, units, up)


def frames_from_scene(scene, times):
    """The frames a placed single-clip ``scene`` draws at ``times``, through
    the player's session (what ``morphplayer render`` captures)."""
    return clip_frames(ClipSession(scene, place_characters), times)


def clip_camera(scene, aspect, frames=None):
    """``scene_camera`` of a placed single-clip ``scene``, as capture frames it."""
    return scene_camera(ClipSession(scene, place_characters), aspect, frames)


def scene_image(renderer, snapshot, scene, t: float, size=SIZE, camera=None, edit=None):
    """Draw ``scene`` at time ``t``; ``edit(frame) -> frame`` may change the frame."""
    handles = {c.key: renderer.add_character(c.mesh) for c in scene.characters if c.mesh is not None}
    rig = clip_camera(scene, size[0] / size[1]) if camera is None else None
    frame = bind_handles(frames_from_scene(scene, [t])[0], handles)
    if edit is not None:
        frame = edit(frame)
    return snapshot(renderer, frame, rig.at(frame.follow) if rig else camera, size)
