"""Surface correspondence through the skeleton (core/surface_map.py), its
disk cache (core/surface_cache.py) and the meta-mesh it builds
(core/meta_mesh.py): exact invariants on made-up shapes, then the built-in
dog -> man pair."""
from __future__ import annotations

import numpy as np
import pytest
import trimesh

from morphplayer.core import surface_cache
from morphplayer.core.meta_mesh import influences4, skin_meta_mesh, triangle_health
from morphplayer.core.surface_map import (SideInput, build_surface_map, joint_regions, ray_triangles,
                                          region_segments, vertex_regions)


def test_ray_triangles_first_crossing_and_barycentrics():
    v0 = np.array([[0.0, 0, 1], [0, 0, 2]])
    v1 = np.array([[1.0, 0, 1], [1, 0, 2]])
    v2 = np.array([[0.0, 1, 1], [0, 1, 2]])
    orig = np.array([[0.2, 0.3, 0.0], [0.2, 0.3, 5.0], [2.0, 2.0, 0.0]])
    dirs = np.array([[0.0, 0, 1], [0, 0, 1], [0, 0, 1]])
    k, t, u, v = ray_triangles(orig, dirs, v0, v1, v2)
    assert list(k) == [0, -1, -1]            # nearest of two; behind; outside
    assert t[0] == pytest.approx(1.0) and (u[0], v[0]) == pytest.approx((0.2, 0.3))


def test_regions_lift_one_side_joints_to_the_paired_parent():
    parents = np.array([-1, 0, 1, 2, 0])          # 0 root, 1-2-3 a chain, 4 a branch
    paired = np.array([True, True, False, False, True])   # 2, 3: one side only (a tail)
    assert list(joint_regions(np.arange(5), parents, paired)) == [0, 1, 1, 1, 4]
    joints = np.array([[3, 0], [4, 1], [0, 2]])
    weights = np.array([[0.9, 0.1], [0.2, 0.8], [0.3, 0.7]])
    assert list(vertex_regions(joints, weights, np.arange(5), parents, paired)) == [1, 1, 1]
    s0, s1 = region_segments(np.eye(5, 3), parents, paired)
    assert np.allclose(s1[0], 0.5 * (np.eye(5, 3)[1] + np.eye(5, 3)[4]))   # mean of paired children
    assert np.allclose(s1[1], s0[1])                                      # no paired child: a point


def _sphere_side(mesh, radius):
    p = np.asarray(mesh.vertices) * radius
    return SideInput(p, np.asarray(mesh.vertex_normals), np.asarray(mesh.faces), np.zeros(len(p), np.int64))


def test_partners_are_radial_projections_onto_the_other_surface():
    """One bone reduced to a point (a leaf): every vertex's partner lies on the
    ray from the joint through it, on the other mesh (icosphere vs UV sphere:
    different topology)."""
    a = _sphere_side(trimesh.creation.icosphere(3), 0.5)
    b = _sphere_side(trimesh.creation.uv_sphere(1.0, count=[24, 24]), 1.0)
    m = build_surface_map(a, b, np.zeros((1, 3)), np.array([-1]), np.array([True]))
    assert m.hit_ab.all() and m.hit_ba.all()
    for src, dst, tri, bary in ((a, b, m.tri_ab, m.bary_ab), (b, a, m.tri_ba, m.bary_ba)):
        q = np.einsum("vk,vkc->vc", bary, dst.posed[dst.triangles[tri]])
        d = src.posed / np.linalg.norm(src.posed, axis=1, keepdims=True)
        assert np.abs(np.cross(q, d)).max() < 1e-9                        # on the ray
        assert np.all(np.einsum("vc,vc->v", q, d) > 0)                    # outward
        r = np.linalg.norm(q, axis=1)
        R = np.linalg.norm(dst.posed, axis=1).max()
        assert r.max() <= R + 1e-9 and r.min() > 0.95 * R                # on dst's surface
        assert np.all(bary >= -1e-12) and np.allclose(bary.sum(1), 1.0)


def test_a_ray_that_misses_takes_the_nearest_vertex():
    a = _sphere_side(trimesh.creation.icosphere(1), 1.0)
    tiny = trimesh.creation.box((0.2, 0.2, 0.2))
    tiny.apply_translation((3.0, 0, 0))          # off to the side: most rays miss
    b = SideInput(np.asarray(tiny.vertices), np.asarray(tiny.vertex_normals), np.asarray(tiny.faces),
                  np.zeros(8, np.int64))
    m = build_surface_map(a, b, np.zeros((1, 3)), np.array([-1]), np.array([True]))
    miss = ~m.hit_ab
    assert miss.sum() > 0
    corner = m.bary_ab[miss].max(1)
    assert np.all(corner == 1.0)                 # a triangle corner = a vertex of b


def test_influences4_merges_repeats_and_keeps_the_strongest():
    j, w = influences4(np.array([[2, 2, 5, 1, 7]]), np.array([[0.1, 0.2, 0.25, 0.05, 0.4]]), 8)
    assert list(j[0]) == [7, 2, 5, 1] and np.allclose(w[0], np.array([0.4, 0.3, 0.25, 0.05]) / 1.0)
    j, w = influences4(np.array([[3, 0]]), np.array([[1.0, 0.0]]), 4)
    assert list(j[0]) == [3, 0, 0, 0] and list(w[0]) == [1.0, 0.0, 0.0, 0.0]


# ------------------------------------------------------------------ cache
def test_cache_round_trip_key_and_env_override(tmp_path, monkeypatch):
    monkeypatch.setenv("MORPHPLAYER_CACHE_DIR", str(tmp_path))
    assert surface_cache.cache_dir() == tmp_path / "surface"
    a = np.arange(6.0).reshape(2, 3)
    k = surface_cache.cache_key(a, np.array([1, 2]))
    assert k != surface_cache.cache_key(a + 1e-12, np.array([1, 2]))       # any change, new key
    assert k != surface_cache.cache_key(a.astype(np.float32), np.array([1, 2]))
    assert surface_cache.load(k) is None
    assert surface_cache.store(k, {"x": a})
    assert np.array_equal(surface_cache.load(k)["x"], a)
    assert [p.name for p in (tmp_path / "surface").iterdir()] == [f"{k}.npz"]   # no temporary left
    (tmp_path / "surface" / f"{k}.npz").write_bytes(b"broken")
    assert surface_cache.load(k) is None                                  # unreadable: recomputed


def test_cache_that_cannot_be_written_is_skipped(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    monkeypatch.setenv("MORPHPLAYER_CACHE_DIR", str(blocker))
    assert surface_cache.store("k", {"x": np.zeros(1)}) is False


# ------------------------------------------------------- the built-in pair
@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    from morphplayer.core.surface_morph import surface_morph
    from morphplayer.player.scene import load_session
    from morphplayer.resources import assets_dir
    s = load_session(assets_dir() / "demo.scene.json")
    args = (s.rig, [c.mesh for c in s.characters], [c.skin_binding() for c in s.characters])
    return s, args, surface_morph(*args, use_cache=False)


def test_demo_pair_cached_build_is_the_same(demo, tmp_path, monkeypatch):
    from morphplayer.core.surface_morph import surface_morph
    monkeypatch.setenv("MORPHPLAYER_CACHE_DIR", str(tmp_path))
    s, args, built = demo
    first = surface_morph(*args)
    again = surface_morph(*args)
    assert not first.cached and again.cached
    for k, v in built.map.arrays().items():
        assert np.array_equal(v, again.map.arrays()[k])
    for k in ("positions", "normals", "joints", "weights", "triangles", "other_color"):
        assert np.array_equal(getattr(built.mesh, k), getattr(again.mesh, k)), k     # untangled data too
    assert len(list((tmp_path / "surface").glob("*.npz"))) == 1


def test_demo_ends_are_each_mesh_alone(demo):
    """w = 0: A's vertices where A's own skinning puts them; w = 1: B's."""
    from morphplayer.core.skinning import skin_vertices
    s, _, sm = demo
    mm = sm.mesh
    for t, side in ((0.0, 0), (s.duration, 1)):
        f = s.evaluate(t)
        assert f.w == side
        p, _ = skin_meta_mesh(mm, f.characters[0].skin, f.characters[1].skin, f.w)
        own = skin_vertices(s.characters[side].mesh, f.characters[side].skin)
        sel = mm.side == side
        # float32 weights, as the GPU reads them
        assert np.abs(p[sel] - own).max() < 1e-6 * mm.size
    assert np.allclose(mm.weights.sum(-1), 1.0, atol=1e-6)


def test_demo_partners_land_near_the_other_surface(demo):
    """Most rays hit; unsmoothed, a partner of A's vertex at w = 1 lies on
    the plane of its posed triangle of B (within LBS's departure from it:
    the corners' weights are blended with the positions); smoothed, it stays
    close to it."""
    from morphplayer.core.meta_mesh import build_meta_mesh
    from morphplayer.core.skinning import skin_vertices
    s, _, sm = demo
    assert sm.map.hit_ab.mean() > 0.85 and sm.map.hit_ba.mean() > 0.85
    f = s.evaluate(s.duration)
    mb = s.characters[1].mesh
    pb = skin_vertices(mb, f.characters[1].skin)
    tri = np.asarray(mb.triangles).reshape(-1, 3)
    for smoothing, med, p99 in ((0, 1e-3, 1e-2), (None, 5e-3, 3e-2)):
        mm = sm.mesh if smoothing is None else build_meta_mesh(*[c.mesh for c in s.characters], sm.map, smoothing)
        p, _ = skin_meta_mesh(mm, f.characters[0].skin, f.characters[1].skin, 1.0)
        d = _plane_distance(p[:mm.num_a], pb, tri, sm.map)
        assert np.median(d) < med * mm.size and np.percentile(d, 99) < p99 * mm.size, (smoothing, np.median(d))


def _plane_distance(q, pb, tri, smap):
    """Distance of each partner from the plane of its own posed triangle."""
    t = pb[tri[smap.tri_ab]]
    n = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
    return np.abs(np.einsum("vc,vc->v", q - t[:, 0], n))


def _worst_flips(s, mm, samples=10, per_pose=False):
    """Largest share of visible triangles (A's weighted 1 - w, B's w) that are
    inverted against their blended vertex normals beyond the mesh's own share
    at its end of the window (``per_pose``: beyond its own share skinned
    alone at the same pose, which takes the mesh's own skinning out), over
    ``samples`` times inside it; asserts that no visible triangle collapses
    (min area above 0)."""
    start, end = s.window
    own = {}
    for t, side in ((start, 0), (end, 1)):
        f = s.evaluate(t)
        p, n = skin_meta_mesh(mm, f.characters[0].skin, f.characters[1].skin, f.w)
        own[side] = triangle_health(mm, p, n, side)[0]
    worst = 0.0
    for u in np.linspace(0.05, 0.95, samples):
        f = s.evaluate(start + u * (end - start))
        sa, sb = f.characters[0].skin, f.characters[1].skin
        p, n = skin_meta_mesh(mm, sa, sb, f.w)
        (ia, aa), (ib, ab) = triangle_health(mm, p, n, 0), triangle_health(mm, p, n, 1)
        if per_pose:
            own = {side: triangle_health(mm, *skin_meta_mesh(mm, sa, sb, float(side)), side)[0] for side in (0, 1)}
        visible = (1 - f.w) * max(ia - own[0], 0) + f.w * max(ib - own[1], 0)
        worst = max(worst, visible)
        assert aa > 0 and ab > 0
    return worst


def test_demo_no_collapse_and_few_flips_along_the_morph(demo):
    """Dog -> man: at most 0.6% of the visible triangles flip beyond the
    meshes' own (shares against each end of the window: measured 0.28%;
    1.25% with the partner smoothing alone, 2.8% with the raw projections;
    triangle by triangle at the same pose: tests/core/test_surface_flips.py)."""
    from morphplayer.core.meta_mesh import build_meta_mesh
    s, _, sm = demo
    worst = _worst_flips(s, sm.mesh)
    assert worst < 0.006
    meshes = [c.mesh for c in s.characters]
    smoothed = _worst_flips(s, build_meta_mesh(*meshes, sm.map))
    assert smoothed > 2 * worst
    assert _worst_flips(s, build_meta_mesh(*meshes, sm.map, smoothing=0)) > smoothed
    # against each mesh skinned alone at the same pose: none left
    assert _worst_flips(s, sm.mesh, per_pose=True) < 0.002


def test_fox_to_cesium_man_no_collapse_and_few_flips():
    """A pair of different topology and texturing: 1.2% measured (1.6%
    with the partner smoothing alone), nearly all of it at the start of the
    window where the picture is the Fox's own skinning (0.25% beyond the
    meshes skinned alone at the same poses)."""
    from morphplayer.core.surface_morph import surface_morph
    from morphplayer.io.mapfile import read_mapfile
    from morphplayer.player.scene import load_character
    from morphplayer.player.session import Session
    from tests.conftest import data_file
    from pathlib import Path
    fox, man = data_file("gltf/Fox.glb"), data_file("gltf/CesiumMan.glb")
    s = Session(load_character(f"{fox}#Walk", units="cm"), load_character(str(man), key="b"),
                read_mapfile(Path(__file__).resolve().parents[1] / "data" / "map_fox_cesiumman.json"))
    sm = surface_morph(s.rig, [c.mesh for c in s.characters], [c.skin_binding() for c in s.characters],
                       use_cache=False)
    assert sm.map.hit_ab.mean() > 0.9 and sm.map.hit_ba.mean() > 0.9
    assert _worst_flips(s, sm.mesh) < 0.016
    assert _worst_flips(s, sm.mesh, per_pose=True) < 0.008
    # Fox is flat-shaded: a vertex per facet corner.  Copies at one position
    # share their partner (else the facets part on the way: cracks)
    mm = sm.mesh
    own = mm.positions[0][:mm.num_a]
    _, weld, counts = np.unique(own, axis=0, return_inverse=True, return_counts=True)
    assert counts.max() > 1
    part = mm.positions[1][:mm.num_a]
    for g in np.nonzero(counts > 1)[0][:200]:
        copies = part[weld.reshape(-1) == g]
        assert np.abs(copies - copies[0]).max() < 1e-12


def test_cache_key_follows_the_map(tmp_path, monkeypatch):
    """Another twist (so another alignment and common pose) is another key: the
    correspondence is built again, not read stale."""
    from morphplayer.core.surface_morph import surface_morph
    from morphplayer.player.scene import load_session
    from morphplayer.resources import assets_dir
    monkeypatch.setenv("MORPHPLAYER_CACHE_DIR", str(tmp_path))
    s = load_session(assets_dir() / "demo.scene.json")

    def build():
        return surface_morph(s.rig, [c.mesh for c in s.characters], [c.skin_binding() for c in s.characters])
    assert not build().cached and build().cached
    s.set_twist("Hips", 30.0)
    assert not build().cached
    assert len(list((tmp_path / "surface").glob("*.npz"))) == 2
