"""The single-clip session (player/clip_session.py) and the one player protocol
it shares with the morph Session; the one mesh binding and colour table."""
from __future__ import annotations

import numpy as np
import pytest

from morphplayer.errors import InputError
from morphplayer.io.clip_scene import SceneCharacter, read_clip_scene
from morphplayer.player.clip_session import ClipFrame, ClipSession
from morphplayer.render.scene import place_characters
from tests.render.scenes import frames_from_scene
from tests.render.scenes import load_scene
from morphplayer.resources import assets_dir
from tests.conftest import data_file

A = assets_dir()


def _asset(name):
    p = A / name
    if not p.exists():
        pytest.skip(f"built-in asset {p} not generated yet")
    return p


def _two_bvh_scene():
    """Two skeleton-only figures (no meshes), side by side."""
    a, b = data_file("bvh/02_01.bvh"), data_file("bvh/07_01.bvh")
    sa, sb = read_clip_scene(str(a)), read_clip_scene(str(b))
    ca, cb = sa.characters[0], sb.characters[0]
    cb.key = "b"
    sa.characters = [ca, cb]
    place_characters(sa)
    return sa


@pytest.mark.parametrize("t", [0.0, 0.37, 5.3])
def test_evaluate_is_what_the_renderer_draws(t):
    """ClipSession.evaluate(t) gives the skinning matrices that capture draws
    (render.scene.clip_frames over the session), bit for bit: one evaluation
    path (core.clip_play.play_character), kept through the Frame conversion."""
    scene = load_scene(str(_asset("demo.scene.json")))
    s = ClipSession(scene, place_characters)
    f = s.evaluate(t)
    drawn = frames_from_scene(scene, [t])[0]
    assert isinstance(f, ClipFrame) and f.time == t
    by_key = {c.handle: c.skin for c in drawn.characters}
    meshed = [c for c in f.characters if c.skin is not None]
    assert meshed and {c.key for c in meshed} == set(by_key)
    for c in meshed:
        np.testing.assert_array_equal(c.skin, by_key[c.key])


def test_evaluate_skeletons_match_the_drawn_joints():
    scene = _two_bvh_scene()
    s = ClipSession(scene, place_characters)
    f = s.evaluate(1.25)
    drawn = frames_from_scene(scene, [1.25])[0]
    assert [c.skin for c in f.characters] == [None, None] and len(drawn.skeletons) == 2
    for c, sk in zip(f.characters, drawn.skeletons):
        np.testing.assert_array_equal(c.world_pos, sk.positions)


def test_skeleton_colours_are_the_one_table():
    """A's and B's skeletons have the colours the morph's frames and the UI use."""
    from morphplayer.render.frame import CHARACTER_COLORS
    from morphplayer.render.session_frames import A_COLOR, B_COLOR
    from morphplayer.ui.style import A_COLOR as UI_A, B_COLOR as UI_B
    drawn = frames_from_scene(_two_bvh_scene(), [0.0])[0]
    assert [tuple(s.color) for s in drawn.skeletons] == [A_COLOR, B_COLOR] == [UI_A, UI_B]
    assert CHARACTER_COLORS == {"a": A_COLOR, "b": B_COLOR}


def test_protocol_is_shared_by_both_sessions():
    from morphplayer.player import session_from_files
    clip = ClipSession(load_scene(str(_asset("demo.scene.json"))), place_characters)
    d = A
    morph = session_from_files(str(_asset("dog.glb")) + "#Walk", str(d / "human.glb#Walk"), d / "dog_to_human.map.json")
    for s in (clip, morph):
        assert s.duration > 0 and s.fps > 0 and callable(s.evaluate)
        assert set(s.meshes) <= {"a", "b"} and s.meshes
        assert all(m is c.mesh for m, c in zip(s.meshes.values(), [c for c in s.characters if c.mesh is not None]))
    assert (clip.is_morph, morph.is_morph) == (False, True)
    assert set(morph.meshes) == {"a", "b"}


def test_replace_character_places_again_and_keeps_time():
    scene = _two_bvh_scene()
    s = ClipSession(scene, place_characters, {"a": "x.bvh", "b": "y.bvh"})
    s.seek(0.5)
    before = [c.offset.copy() for c in s.characters]
    new = read_clip_scene(str(data_file("bvh/09_01.bvh"))).characters[0]
    s.replace_character("b", new, "z.bvh")
    assert [c.key for c in s.characters] == ["a", "b"] and s.characters[1] is new
    assert s.specs["b"] == "z.bvh" and s.time == pytest.approx(0.5)
    assert s.duration == pytest.approx(max(c.motion.duration for c in s.characters))
    # placed again (the new figure's own floor and width), not left where its file put it
    assert not np.array_equal(new.offset, np.zeros(3))
    assert not all(np.array_equal(o, c.offset) for o, c in zip(before, s.characters))


def test_mesh_binding_is_one_function():
    """The player's Character and the single-clip scene bind a mesh the same way,
    and both refuse a mesh joint the motion lacks with one message."""
    from morphplayer.core.skinning import mesh_joint_map
    from morphplayer.player.session import Character
    c = read_clip_scene(f"{_asset('dog.glb')}#Walk").characters[0]
    assert c.mesh is not None
    ch = Character(c.motion, c.mesh, name="dog")
    joints, inv = ch.skin_binding()
    np.testing.assert_array_equal(joints, c.joint_map)
    np.testing.assert_array_equal(joints, mesh_joint_map(c.mesh, c.motion.skeleton, "a"))
    other = read_clip_scene(str(data_file("bvh/02_01.bvh"))).characters[0]
    with pytest.raises(InputError, match="dog: the mesh has joints the motion lacks"):
        Character(other.motion, c.mesh, name="dog").skin_binding("here")
    with pytest.raises(InputError, match="b: the mesh has joints the motion lacks"):
        mesh_joint_map(c.mesh, other.motion.skeleton, "b", "here")


def test_scene_character_is_the_io_class():
    """One definition of the scene classes: io's; render/ reads no file and
    neither defines nor re-exports them."""
    import morphplayer.render.scene as rs
    assert SceneCharacter.__module__ == "morphplayer.io.clip_scene"
    assert not any(hasattr(rs, n) for n in ("Scene", "SceneCharacter", "load_scene_character", "load_scene"))
