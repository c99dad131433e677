"""End sites survive BVH -> GLB -> our reader (leaf nodes that are no joints)."""
import numpy as np

from morphplayer.io.bvh import read_bvh
from morphplayer.io.gltf import read_gltf
from morphplayer.io.gltf_write import write_glb
from morphplayer.resources import assets_dir
from tests.conftest import data_file


def test_end_sites_round_trip(tmp_path):
    m = read_bvh(data_file("bvh/02_03.bvh"))
    out = tmp_path / "x.glb"
    write_glb(out, m.skeleton, {"clip": m})
    a = read_gltf(out, fps=m.fps)
    s = a.skeleton
    assert s.names == m.skeleton.names
    np.testing.assert_array_equal(s.end_parents, m.skeleton.end_parents)
    np.testing.assert_allclose(s.end_offsets, m.skeleton.end_offsets, atol=1e-6)
    np.testing.assert_allclose(s.height(), m.skeleton.height(), rtol=1e-6)


def test_builtin_glbs_have_their_end_sites():
    for name in ("human", "dog"):
        g = read_gltf(assets_dir() / f"{name}.glb").skeleton
        b = read_bvh(assets_dir() / f"{name}.bvh").skeleton
        np.testing.assert_allclose(g.rest_end_positions(), b.rest_end_positions(), atol=1e-6)
