"""Static meshes through trimesh: formats, colours, refusals."""
from __future__ import annotations

import numpy as np
import pytest
import trimesh

from morphplayer.errors import InputError
from morphplayer.io.mesh import StaticMesh, read_static_mesh


def _box():
    b = trimesh.creation.box(extents=[1.0, 2.0, 3.0])
    b.apply_translation([1.0, 0.0, -1.0])
    return b


@pytest.mark.parametrize("ext", ["obj", "ply", "stl", "off", "glb"])
def test_formats_load_same_geometry(tmp_path, ext):
    p = tmp_path / f"box.{ext}"
    _box().export(p)
    m = read_static_mesh(p)
    assert isinstance(m, StaticMesh)
    assert m.triangles.shape == (12, 3) and m.triangles.dtype == np.int32
    np.testing.assert_allclose(m.positions.min(0), [0.5, -1.0, -2.5], atol=1e-6)
    np.testing.assert_allclose(m.positions.max(0), [1.5, 1.0, 0.5], atol=1e-6)
    assert m.size() == pytest.approx(3.0)
    np.testing.assert_allclose(np.linalg.norm(m.normals, axis=1), 1.0, atol=1e-5)
    # Triangles wind counter-clockwise seen from outside: normals point away from the centre.
    p0 = m.positions[m.triangles]
    fn = np.cross(p0[:, 1] - p0[:, 0], p0[:, 2] - p0[:, 0])
    assert np.all(np.sum(fn * (p0.mean(1) - [1.0, 0.0, -1.0]), axis=1) > 0)


def test_obj_material_colour_and_vertex_colours(tmp_path):
    (tmp_path / "red.mtl").write_text("newmtl red\nKd 1 0 0\n")
    (tmp_path / "t.obj").write_text("mtllib red.mtl\nusemtl red\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    m = read_static_mesh(tmp_path / "t.obj")
    np.testing.assert_allclose(m.color, [1, 0, 0, 1], atol=1e-6)
    b = _box()
    b.visual.vertex_colors = np.tile([0, 255, 0, 255], (8, 1))
    b.export(tmp_path / "c.ply")
    m = read_static_mesh(tmp_path / "c.ply")
    np.testing.assert_allclose(m.vertex_colors, np.tile([0, 1, 0, 1], (8, 1)), atol=1e-6)


def test_reference_outside_folder_is_refused(tmp_path):
    (tmp_path / "inner").mkdir()
    (tmp_path / "x.mtl").write_text("newmtl red\nKd 1 0 0\n")
    p = tmp_path / "inner" / "a.obj"
    p.write_text("mtllib ../x.mtl\nusemtl red\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(InputError, match="escapes"):
        read_static_mesh(p)


@pytest.mark.parametrize("name,content,msg", [
    ("e.obj", b"", "empty"),
    ("n.obj", b"v 0 0 0\nv 1 0 0\n", "no triangles"),
    ("bad.ply", b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n", "PLY"),
    ("nan.obj", b"v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "NaN"),
    ("x.fbx", b"whatever", "unknown mesh type"),
])
def test_bad_files(tmp_path, name, content, msg):
    p = tmp_path / name
    p.write_bytes(content)
    with pytest.raises(InputError, match=msg) as e:
        read_static_mesh(p)
    assert str(e.value).startswith(str(p))
    with pytest.raises(InputError, match="no such file"):
        read_static_mesh(tmp_path / "missing.obj")
