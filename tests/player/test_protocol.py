"""The one player protocol (player/protocol.py): both sessions implement it,
``bounds`` is the box of what is drawn, and the files a session came from
travel with it (not in a side table of the UI)."""
from __future__ import annotations

import numpy as np
import pytest

from morphplayer.core.skinning import skin_vertices
from morphplayer.player import protocol
from morphplayer.player.clip_session import ClipSession
from morphplayer.player.protocol import PlayerSession
from morphplayer.render.scene import place_characters
from tests.render.scenes import frames_from_scene
from tests.render.scenes import load_scene
from tests.player.test_clip_session import _asset, _two_bvh_scene


@pytest.fixture(scope="module")
def morph():
    from morphplayer.player.scene import load_session
    return load_session(_asset("demo.scene.json"))


def _box(points):
    p = np.concatenate([np.asarray(q).reshape(-1, 3) for q in points])
    return p.min(0), p.max(0)


def test_both_sessions_are_player_sessions(morph):
    clip = ClipSession(load_scene(str(_asset("demo.scene.json"))), place_characters)
    for s in (clip, morph):
        assert isinstance(s, PlayerSession)
        assert s.character("a") is s.characters[0] and s.character("z") is None
    assert clip.map_sides == morph.map_sides == ("a", "b")
    assert protocol.character_names(morph) == ("dog", "human")
    assert protocol.character_names(ClipSession(_two_bvh_scene(), place_characters, {"a": "x/02_01.bvh"})) \
        == ("02_01", "b")
    assert not isinstance(object(), PlayerSession)


def test_the_files_travel_with_the_morph_session(morph):
    """specs / mesh_files / morph / view: what the scene file named, on the session."""
    from morphplayer.io.scene import read_scene
    spec = read_scene(_asset("demo.scene.json"))
    assert morph.specs == {k: c.motion_spec for k, c in spec.characters.items()}
    assert morph.mesh_files == {k: c.mesh for k, c in spec.characters.items()}
    assert morph.view == dict(spec.sections.get("view") or {}) and morph.morph == spec.morph


@pytest.mark.parametrize("relative", [False, True])
@pytest.mark.parametrize("which", ["meshes", "skeletons"])
def test_clip_bounds_are_the_drawn_points(which, relative):
    """ClipSession.bounds: the box of what frames_from_scene draws (skinned
    vertices, joints of figures without a mesh), relative to the followed
    point on the ground when asked."""
    scene = load_scene(str(_asset("demo.scene.json"))) if which == "meshes" else _two_bvh_scene()
    s = ClipSession(scene, place_characters)
    times = np.linspace(0.0, s.duration, 7)
    pts = []
    for t in times:
        f = frames_from_scene(scene, [t])[0]
        o = np.asarray(f.follow) * [1.0, 0.0, 1.0] if relative else 0.0
        by_key = {c.key: c for c in scene.characters}
        pts += [skin_vertices(by_key[c.handle].mesh, c.skin) - o for c in f.characters]
        pts += [sk.positions - o for sk in f.skeletons]
    lo, hi = _box(pts)
    got = s.bounds(times, relative=relative)
    size = float(np.max(hi - lo))
    np.testing.assert_allclose(got[0], lo, rtol=0, atol=1e-9 * size)
    np.testing.assert_allclose(got[1], hi, rtol=0, atol=1e-9 * size)
    assert (which == "meshes") == bool(s.meshes)


@pytest.mark.parametrize("relative", [False, True])
def test_morph_bounds_match_the_batch_path(morph, relative):
    """Session.bounds (per-time evaluate) holds the meta joints and the visible
    characters' skinned vertices; evaluated again by evaluate_batch (the rig's
    batch path) the box is the same, to the float64 kernel's rounding."""
    times = np.linspace(0.0, morph.duration, 7)
    got = morph.bounds(times, relative=relative)
    b = morph.evaluate_batch(times)
    pts = []
    for k in range(times.size):
        wp = np.asarray(b.world[k])[:, :3, 3]
        o = wp[morph.meta.top] * [1.0, 0.0, 1.0] if relative else 0.0
        pts.append(wp - o)
        for c, cf in zip(morph.characters, b.characters):
            if cf.weight[k] > 0.0:
                pts.append(skin_vertices(c.mesh, np.asarray(cf.skin[k])) - o)
    lo, hi = _box(pts)
    size = float(np.max(hi - lo))
    np.testing.assert_allclose(got[0], lo, rtol=0, atol=1e-6 * size)
    np.testing.assert_allclose(got[1], hi, rtol=0, atol=1e-6 * size)


def test_no_time_no_box():
    s = ClipSession(_two_bvh_scene(), place_characters)
    assert s.bounds([]) is None
