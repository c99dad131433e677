"""The surface meta-mesh on the GPU: its vertex shader agrees with the numpy
twin (transform feedback) to 1e-5 of the figure's size, at the ends and in
between, on the built-in dog -> man pair."""
from __future__ import annotations

import numpy as np
import pytest

from morphplayer.core.meta_mesh import skin_meta_mesh
from morphplayer.core.surface_morph import surface_morph
from morphplayer.player.scene import load_session
from morphplayer.resources import assets_dir


@pytest.fixture(scope="module")
def demo():
    s = load_session(assets_dir() / "demo.scene.json")
    sm = surface_morph(s.rig, [c.mesh for c in s.characters], [c.skin_binding() for c in s.characters],
                       use_cache=False)
    return s, sm.mesh


@pytest.mark.parametrize("u", [0.0, 0.3, 0.5, 0.8, 1.0])
def test_shader_matches_numpy_twin(renderer, demo, u):
    s, mm = demo
    start, end = s.window
    f = s.evaluate(start + u * (end - start))
    sa, sb = f.characters[0].skin, f.characters[1].skin
    h = renderer.add_meta_mesh(mm)
    gpu = renderer.skin_on_gpu(h, np.concatenate([sa, sb]), w=f.w)
    ref, _ = skin_meta_mesh(mm, sa, sb, f.w)
    err = np.abs(gpu - ref).max()
    assert err <= 1e-5 * mm.size, err
    # and the twin is each side's own skinning at the ends
    if f.w == 0.0:
        from morphplayer.core.skinning import skin_vertices
        own = skin_vertices(s.characters[0].mesh, sa)
        # float32 weights (as the GPU gets them): float32 rounding, 1e-7 relative
        assert np.abs(ref[:mm.num_a] - own).max() <= 1e-6 * mm.size


def test_wrong_weight_is_caught(renderer, demo):
    """The comparison sees a morph weight off by 0.01."""
    s, mm = demo
    start, end = s.window
    f = s.evaluate(0.5 * (start + end))
    sa, sb = f.characters[0].skin, f.characters[1].skin
    h = renderer.add_meta_mesh(mm)
    gpu = renderer.skin_on_gpu(h, np.concatenate([sa, sb]), w=f.w + 0.01)
    ref, _ = skin_meta_mesh(mm, sa, sb, f.w)
    assert np.abs(gpu - ref).max() > 1e-5 * mm.size


def test_two_draws_of_the_meta_mesh_are_instances_with_their_own_weights(renderer, snapshot, demo):
    """Two CharacterDraws of one meta-mesh in a frame become two instances,
    each at its own w: the picture equals the two drawn in separate frames'
    union (checked as: each alone differs from both together)."""
    from morphplayer.render import Camera, CharacterDraw, Frame
    s, mm = demo
    start, end = s.window
    f = s.evaluate(0.5 * (start + end))
    skin = np.concatenate([f.characters[0].skin, f.characters[1].skin])
    h = renderer.add_meta_mesh(mm)
    far = skin.copy()
    far[:, :3, 3] += np.array([1.5, 0.0, 0.0])
    root = f.world_pos[s.meta.top]
    cam = Camera.framing(root - np.array([1.2, 1.2, 1.2]), root + np.array([2.7, 1.2, 1.2]), 16 / 9)
    both = snapshot(renderer, Frame([CharacterDraw(h, skin, morph=0.0), CharacterDraw(h, far, morph=1.0)]), cam)
    gpu = renderer.character(h)
    assert list(gpu.w) == [0.0, 1.0]
    one = snapshot(renderer, Frame([CharacterDraw(h, skin, morph=0.0)]), cam)
    two = snapshot(renderer, Frame([CharacterDraw(h, far, morph=1.0)]), cam)
    assert not np.array_equal(both, one) and not np.array_equal(both, two)
    # instances at different ends need the dithered program, which discards
    # the side at visibility 0 (the solid one would draw B's side of the w = 0
    # instance, squashed onto A's shape)
    renderer.upload(Frame([CharacterDraw(h, skin, morph=0.0), CharacterDraw(h, far, morph=1.0)]))
    assert gpu.dissolving
    renderer.upload(Frame([CharacterDraw(h, skin, morph=1.0), CharacterDraw(h, far, morph=1.0)]))
    assert not gpu.dissolving


@pytest.mark.parametrize("u", [0.0, 0.4, 1.0])
def test_vertex_bound_holds_every_shaded_vertex(renderer, demo, u):
    """The bound the renderer limits FXAA to (``SurfaceMeshGPU.bounds``) holds
    every vertex the shader places, at any morph weight: its box contains the
    transform-feedback positions."""
    s, mm = demo
    start, end = s.window
    f = s.evaluate(start + u * (end - start))
    skin = np.concatenate([f.characters[0].skin, f.characters[1].skin])
    h = renderer.add_meta_mesh(mm)
    gpu = renderer.skin_on_gpu(h, skin, w=f.w)
    b = renderer.character(h).bounds(skin)
    lo, hi = b.min(axis=0), b.max(axis=0)
    tol = 1e-5 * mm.size   # float32 on the GPU
    assert np.all(gpu >= lo - tol) and np.all(gpu <= hi + tol)
    assert renderer.character(h).bounds(np.repeat(skin[None], 5, axis=0)) is None   # too many instances


def test_vertex_bound_is_each_side_skinned_alone(renderer, demo):
    """``bounds`` (sparse products, positions only) is the numpy reference
    ``skin_meta_mesh`` at w = 0 and w = 1, to rounding."""
    from morphplayer.core.meta_mesh import skin_meta_mesh
    s, mm = demo
    start, end = s.window
    f = s.evaluate(0.5 * (start + end))
    a, b = f.characters[0].skin, f.characters[1].skin
    h = renderer.add_meta_mesh(mm)
    got = renderer.character(h).bounds(np.concatenate([a, b]))
    ref = np.concatenate([skin_meta_mesh(mm, a, b, 0.0)[0], skin_meta_mesh(mm, a, b, 1.0)[0]])
    assert got.shape == ref.shape
    assert np.abs(got - ref).max() < 1e-12 * mm.size
