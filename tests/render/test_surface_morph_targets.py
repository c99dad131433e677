"""Morph targets on the surface meta-mesh (issue 15): each side keeps its own
blend shapes and their weight animation during the morph.

On copies of Khronos' Fox (2 targets, radial, no normals; its Walk animates
them) and CesiumMan (3 targets, dense and sparse, with NORMAL deltas): the
vertex shader (transform feedback) equals the numpy twin
(``skin_meta_mesh``) to 1e-5 of the size, at the ends and inside; at
``w = 0`` / ``1`` the twin is each character's own morphed skinning
(``morphed_points`` then linear blend skinning, the single-mesh path's
reference) to float32 rounding; a session's surface draw carries A's clip
weights then B's; instances keep their own weights.  And a crowd
(``Session.evaluate_batch`` of 12, the float32 path, drawn as instances by
``batch_frame``): each member its own clip's weights at its own clip time,
each instance's feedback that member's morphed skinning."""
from __future__ import annotations

import numpy as np
import pytest

from morphplayer.core.meta_mesh import skin_meta_mesh
from morphplayer.core.meta_morph import meta_weights
from morphplayer.core.morph_targets import morphed_points
from morphplayer.core.skinning import skin_points
from morphplayer.render.session_frames import META_KEY, session_frame, session_meta_mesh

from tests.conftest import data_file
from tests.io.morph_files import morph_copy

MAPS = __import__("pathlib").Path(__file__).resolve().parents[1] / "data"
TOL = 1e-5


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    from morphplayer.io.mapfile import read_mapfile
    from morphplayer.player.scene import load_character
    from morphplayer.player.session import Session
    d = tmp_path_factory.mktemp("surface_morph")
    fox, man = d / "fox_morph.glb", d / "cesium_morph.glb"
    morph_copy(data_file("gltf/Fox.glb"), fox, T=2, anim=1, prefix="fox")
    morph_copy(data_file("gltf/CesiumMan.glb"), man, T=3)
    s = Session(load_character(f"{fox}#Walk", units="cm"), load_character(str(man), key="b"),
                read_mapfile(MAPS / "map_fox_cesiumman.json"))
    assert s.a.mesh.morph.count == 2 and s.b.mesh.morph.count == 3
    return s, session_meta_mesh(s, use_cache=False).mesh


def _at(s, u):
    start, end = s.window
    return s.evaluate(start + u * (end - start))


def _clip(c):
    """The character's clip that carries the weights (the session may play a
    derived copy of it)."""
    return c.motion if c.motion.morph_weights is not None else c.base_motion


def _weights(s, f):
    wa = _clip(s.a).sample_morph(f.a_time) if f.a_time is not None else None
    wb = _clip(s.b).sample_morph(f.b_time) if f.b_time is not None else None
    return meta_weights(s.a.mesh, s.b.mesh, wa, wb)


def test_meta_mesh_holds_both_sides_targets(pair):
    s, mm = pair
    m = mm.morph
    assert m.count == 5 and mm.morph_split == 2
    assert m.positions.shape == (5, mm.num_vertices, 3)
    VA = mm.num_a
    # own vertices keep their own deltas exactly (float32 copies)
    np.testing.assert_array_equal(m.positions[:2, :VA], s.a.mesh.morph.positions.astype(np.float32))
    np.testing.assert_array_equal(m.positions[2:, VA:], s.b.mesh.morph.positions.astype(np.float32))
    # partner vertices take the other mesh's deltas at their partner point: not zero
    assert np.abs(m.positions[:2, VA:]).max() > 0 and np.abs(m.positions[2:, :VA]).max() > 0
    assert m.names == ("fox0", "fox1", "shape0", "shape1", "shape2")


@pytest.mark.parametrize("u", [0.0, 0.4, 1.0])
def test_shader_matches_numpy_twin_with_targets(renderer, pair, u):
    s, mm = pair
    f = _at(s, u)
    sa, sb = f.characters[0].skin, f.characters[1].skin
    mw = _weights(s, f)
    assert mw.shape == (5,)
    mw[[1, 3]] = 0.9      # both sides' targets well away from rest
    h = renderer.add_meta_mesh(mm)
    gpu = renderer.skin_on_gpu(h, np.concatenate([sa, sb]), w=f.w, morph_weights=mw)
    ref, _ = skin_meta_mesh(mm, sa, sb, f.w, mw)
    err = np.abs(gpu - ref).max()
    assert err <= TOL * mm.size, err / mm.size
    # the test can fail: without the targets the vertices are far off
    plain, _ = skin_meta_mesh(mm, sa, sb, f.w, np.zeros(5))
    assert np.abs(plain - ref).max() > 300 * TOL * mm.size


def test_ends_are_each_characters_own_morphed_skinning(pair):
    """w = 0: A's vertices are A's own morph + skinning (the single-mesh
    reference); w = 1: B's vertices B's."""
    s, mm = pair
    f0, f1 = _at(s, 0.0), _at(s, 1.0)
    assert f0.w == 0.0 and f1.w == 1.0
    for f, side, c, sl in ((f0, 0, s.a, slice(0, mm.num_a)), (f1, 1, s.b, slice(mm.num_a, None))):
        mw = _weights(s, f)
        own_w = mw[:2] if side == 0 else mw[2:]
        p, _ = morphed_points(c.mesh, own_w)
        skin = f.characters[side].skin
        own = skin_points(p, c.mesh.joints, c.mesh.weights, skin)
        twin, _ = skin_meta_mesh(mm, f.characters[0].skin, f.characters[1].skin, f.w, mw)
        # float32 deltas and 4-influence float32 weights: float32 rounding
        assert np.abs(twin[sl] - own).max() <= 1e-6 * mm.size
        p0, _ = morphed_points(c.mesh, np.zeros_like(own_w))
        assert np.abs(skin_points(p0, c.mesh.joints, c.mesh.weights, skin) - own).max() > 1e-3 * mm.size


def test_session_surface_draw_carries_both_clips_weights(pair):
    s, mm = pair
    seen = []
    for u in (0.2, 0.5, 0.8):
        f = _at(s, u)
        start, end = s.window
        fr = session_frame(s, start + u * (end - start), morph="surface")
        d, = [c for c in fr.characters if c.handle == META_KEY]
        np.testing.assert_allclose(d.morph_weights, _weights(s, f), atol=1e-12)
        np.testing.assert_allclose(d.morph_weights[:2], _clip(s.a).sample_morph(f.a_time), atol=1e-12)
        np.testing.assert_allclose(d.morph_weights[2:], _clip(s.b).sample_morph(f.b_time), atol=1e-12)
        seen.append(d.morph_weights)
    assert np.abs(seen[0] - seen[2]).max() > 0.01      # animated on both sides


def test_meta_mesh_instances_keep_their_own_weights(renderer, pair):
    """Two instances at different morph and target weights: each feedback
    row is the twin at its own weights (per-instance weight rows)."""
    s, mm = pair
    f = _at(s, 0.5)
    skin = np.concatenate([f.characters[0].skin, f.characters[1].skin])
    mw = np.array([[1.0, 0.0, 0.0, 1.0, 0.5], [0.0, 1.0, 1.0, 0.0, 0.0]])
    h = renderer.add_meta_mesh(mm)
    gpu = renderer.skin_on_gpu(h, np.stack([skin, skin]), w=np.array([0.3, 0.7]), morph_weights=mw)
    assert gpu.shape == (2, mm.num_vertices, 3)
    ja = mm.num_joints[0]
    for k, w in enumerate((0.3, 0.7)):
        ref, _ = skin_meta_mesh(mm, skin[:ja], skin[ja:], w, mw[k])
        assert np.abs(gpu[k] - ref).max() <= TOL * mm.size
    assert np.abs(gpu[0] - gpu[1]).max() > 300 * TOL * mm.size


def test_vertex_bound_holds_the_morphed_surface(renderer, pair):
    s, mm = pair
    f = _at(s, 0.5)
    skin = np.concatenate([f.characters[0].skin, f.characters[1].skin])
    mw = np.ones(5)
    h = renderer.add_meta_mesh(mm)
    gpu = renderer.skin_on_gpu(h, skin, w=f.w, morph_weights=mw)
    b = renderer.character(h).bounds(skin)
    lo, hi = b.min(0), b.max(0)
    tol = TOL * mm.size
    assert np.all(gpu >= lo - tol) and np.all(gpu <= hi + tol)
    ja = mm.num_joints[0]
    ref = np.concatenate([skin_meta_mesh(mm, skin[:ja], skin[ja:], w, mw)[0] for w in (0.0, 1.0)])
    assert np.abs(b - ref).max() < 1e-9 * mm.size


def test_unit_conversion_keeps_clip_weights(tmp_path):
    """A clip read in centimetres (or Z up) keeps its weights channel: the
    conversion into Y up, metres has nothing to do to weights, and once lost
    them (the Fox above, read as cm, showed its defaults)."""
    from morphplayer.core.units import from_canonical
    from morphplayer.io.load import load_placed
    path = tmp_path / "fox_morph.glb"
    morph_copy(data_file("gltf/Fox.glb"), path, T=2, anim=1)
    raw, _, _ = load_placed(f"{path}#Walk", "m", "Y")
    for units, up in (("cm", "Y"), ("m", "Z")):
        m, _, place = load_placed(f"{path}#Walk", units, up)
        assert not place.identity
        np.testing.assert_array_equal(m.morph_weights, raw.morph_weights)
        np.testing.assert_array_equal(from_canonical(m, place).morph_weights, raw.morph_weights)


# ------------------------------------------------------------------ crowds
CROWD = 12     # more than MorphRig.SMALL: the float32 crowd path


def _crowd(s):
    times = np.linspace(0.0, s.duration, CROWD)
    b = s.evaluate_batch(times)
    assert CROWD > s.rig.SMALL
    return times, b


def _row_weights(c, t):
    """One crowd member's clip weights at clip time ``t`` (NaN: unused, the defaults)."""
    return np.asarray(c.mesh.morph.default) if np.isnan(t) else _clip(c).sample_morph(float(t))


@pytest.mark.parametrize("morph", ["dissolve", "surface"])
def test_crowd_instances_carry_their_own_clip_weights(pair, morph):
    from morphplayer.render.session_frames import batch_frame
    s, _ = pair
    times, b = _crowd(s)
    fr = batch_frame(s, b, morph=morph)
    draws = {d.handle: d for d in fr.characters}
    wa = np.stack([_row_weights(s.a, t) for t in b.a_time])
    wb = np.stack([_row_weights(s.b, t) for t in b.b_time])
    if morph == "surface":
        d = draws[META_KEY]
        assert d.skin.shape[0] == CROWD and np.shape(d.morph) == (CROWD,)
        np.testing.assert_allclose(d.morph_weights, np.concatenate([wa, wb], 1), atol=1e-12)
    else:
        np.testing.assert_allclose(draws["a"].morph_weights, wa, atol=1e-12)
        np.testing.assert_allclose(draws["b"].morph_weights, wb, atol=1e-12)
    # the crowd spans the clip: its members' weights differ
    assert np.abs(wb - wb[:1]).max() > 0.05 and np.abs(wa[:4] - wa[:1]).max() > 0.05


def test_crowd_on_gpu_matches_each_members_morph(renderer, pair):
    """The crowd's skinned meshes drawn as instances: each instance's
    transform feedback is that member's morphed skinning (its own weights,
    its own pose) to 1e-5 of the size; likewise the meta-mesh's instances."""
    from morphplayer.render.session_frames import batch_frame
    s, mm = pair
    times, b = _crowd(s)
    fr = batch_frame(s, b, morph="dissolve")
    for d in fr.characters:
        c = s.a if d.handle == "a" else s.b
        h = renderer.add_character(c.mesh)
        gpu = renderer.skin_on_gpu(h, d.skin, morph_weights=d.morph_weights)
        assert gpu.shape == (CROWD, c.mesh.num_vertices, 3)
        size = c.mesh.size()
        for k in range(CROWD):
            p, _ = morphed_points(c.mesh, d.morph_weights[k])
            ref = skin_points(p, c.mesh.joints, c.mesh.weights, np.asarray(d.skin[k], np.float64))
            assert np.abs(gpu[k] - ref).max() <= TOL * size, (d.handle, k)
    # drawn through the renderer: one draw per mesh, the weight rows uploaded
    from morphplayer.render.scene import bind_handles
    handles = {k: renderer.add_character(c.mesh) for k, c in zip("ab", s.characters)}
    drawn = renderer.upload(bind_handles(fr, handles))
    for gpu, n, _, d, _ in drawn:
        assert n == CROWD
        np.testing.assert_allclose(gpu.morph.weights, d.morph_weights)
    d, = batch_frame(s, b, morph="surface").characters
    h = renderer.add_meta_mesh(mm)
    gpu = renderer.skin_on_gpu(h, d.skin, w=d.morph, morph_weights=d.morph_weights)
    ja = mm.num_joints[0]
    for k in range(CROWD):
        sk = np.asarray(d.skin[k], np.float64)
        ref, _ = skin_meta_mesh(mm, sk[:ja], sk[ja:], float(d.morph[k]), d.morph_weights[k])
        assert np.abs(gpu[k] - ref).max() <= TOL * mm.size, k
