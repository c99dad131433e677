"""Goldens of the surface morph (EGL / llvmpipe, 320x180, 4x MSAA): the
built-in dog -> man at w = 0, 0.25, 0.5, 0.75, 1, framed as ``morphplayer
render`` frames it, and Khronos' Fox -> CesiumMan (different topology and
units).  At the ends the picture is the character alone: the w = 0 / 1
images match the dissolve's goldens of the same frames (the dog alone, the
man alone) within the golden tolerance."""
from __future__ import annotations

import numpy as np
import pytest

from morphplayer.player.scene import load_session
from morphplayer.render.golden import compare_images, load_png
from morphplayer.player.clip_session import scene_from_session
from morphplayer.render.scene import bind_handles, place_characters, scene_camera
from tests.render.scenes import load_scene
from morphplayer.render.session_frames import META_KEY, measure_session, session_frame, session_meta_mesh

from tests.conftest import data_file
from .golden import GOLDEN_DIR
from .scenes import asset

MAPS = __import__("pathlib").Path(__file__).resolve().parents[1] / "data"


@pytest.fixture(scope="module")
def demo():
    s = load_session(asset("demo.scene.json"))
    return s, session_meta_mesh(s, use_cache=False).mesh


def _time_at(s, w):
    """A timeline time with weight ``w``: inside the window by the curve's
    inverse (bisection on the monotone weight), before / after it at the ends."""
    start, end = s.window
    if w <= 0.0:
        return 0.5 * start
    if w >= 1.0:
        return min(end + 0.5, s.duration)
    lo, hi = start, end
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if s.weight_at(mid) < w else (lo, mid)
    return 0.5 * (lo + hi)


def _shoot(renderer, snapshot, s, mm, t, morph, path=None):
    ground, scale = measure_session(s)
    handles = {k: renderer.add_character(c.mesh) for k, c in zip("ab", s.characters)}
    handles[META_KEY] = renderer.add_meta_mesh(mm)
    cam_frames = [session_frame(s, u, None, ground, scale) for u in np.linspace(0.0, s.duration, 13)]
    scene = load_scene(path) if path is not None else scene_from_session(s, "<session>", place_characters)
    rig = scene_camera(scene, 16 / 9, cam_frames)
    f = bind_handles(session_frame(s, t, None, ground, scale, morph=morph), handles)
    return snapshot(renderer, f, rig.at(f.follow))


@pytest.mark.parametrize("w", [0.0, 0.25, 0.5, 0.75, 1.0])
def test_surface_morph_dog_to_human(renderer, snapshot, golden, demo, w):
    s, mm = demo
    t = _time_at(s, w)
    assert s.weight_at(t) == pytest.approx(w, abs=1e-6)
    img = _shoot(renderer, snapshot, s, mm, t, "surface", asset("demo.scene.json"))
    golden.check(img)
    if w in (0.0, 1.0):
        # the same frame as the dissolve's golden: the character alone
        c = compare_images(img, load_png(GOLDEN_DIR / f"test_morph_dog_to_human_{w}.png"))
        assert c.ok, c.message


def test_surface_differs_from_dissolve_inside(renderer, snapshot, demo):
    """Half-way the surface morph is not the dissolve (the test would pass
    vacuously if the surface path drew the two meshes)."""
    s, mm = demo
    t = _time_at(s, 0.5)
    a = _shoot(renderer, snapshot, s, mm, t, "surface", asset("demo.scene.json"))
    b = _shoot(renderer, snapshot, s, mm, t, "dissolve", asset("demo.scene.json"))
    assert not compare_images(a, b).ok


@pytest.fixture(scope="module")
def fox_man():
    from morphplayer.io.mapfile import read_mapfile
    from morphplayer.player.scene import load_character
    from morphplayer.player.session import Session
    fox, man = data_file("gltf/Fox.glb"), data_file("gltf/CesiumMan.glb")
    # Fox's file says metres but holds centimetres (a 112 m fox): read as cm,
    # so the two figures are of a size
    s = Session(load_character(f"{fox}#Walk", units="cm"), load_character(str(man), key="b"),
                read_mapfile(MAPS / "map_fox_cesiumman.json"))
    return s, session_meta_mesh(s, use_cache=False).mesh


@pytest.mark.parametrize("w", [0.0, 0.5, 1.0])
def test_surface_morph_fox_to_cesium_man(renderer, snapshot, golden, fox_man, w):
    s, mm = fox_man
    golden.check(_shoot(renderer, snapshot, s, mm, _time_at(s, w), "surface"))
