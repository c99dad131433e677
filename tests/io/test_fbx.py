"""FBX through Blender (io/fbx.py): an FBX written by Blender itself from a
shared Khronos glTF (no downloads) reads back as the same character and
clip; the conversion is cached; without Blender the file is refused in one
line that says how to get it.  Tests that need Blender skip with the reason
where ``bpy`` is not reachable (MORPHPLAYER_BPY_PYTHON / MORPHPLAYER_BPY_PATH
or an importable ``bpy``)."""
from __future__ import annotations

import subprocess

import numpy as np
import pytest

from morphplayer.core.fk import fk
from morphplayer.errors import InputError
from morphplayer.io import fbx
from morphplayer.io.load import load_motion_and_asset
from tests.conftest import data_file

needs_blender = pytest.mark.skipif(fbx.blender() is None, reason="Blender's Python module (bpy) is not installed: "
                                   "pip install --target DIR bpy and set MORPHPLAYER_BPY_PATH=DIR")


@pytest.fixture(scope="module")
def cesium_fbx(tmp_path_factory):
    if fbx.blender() is None:
        pytest.skip("bpy not installed")
    out = tmp_path_factory.mktemp("fbx") / "cesium.fbx"
    return fbx.gltf_to_fbx(data_file("gltf/CesiumMan.glb"), out)


@needs_blender
def test_fbx_reads_back_as_the_gltf_it_came_from(cesium_fbx, tmp_path, monkeypatch):
    monkeypatch.setenv("MORPHPLAYER_CACHE_DIR", str(tmp_path))
    m, a = load_motion_and_asset(cesium_fbx)
    m0, a0 = load_motion_and_asset(data_file("gltf/CesiumMan.glb"))
    assert a.path == cesium_fbx and m.skeleton.num_joints == m0.skeleton.num_joints
    assert a.mesh.num_vertices == a0.mesh.num_vertices and len(a.mesh.triangles) == len(a0.mesh.triangles)
    h = m0.skeleton.height()
    np.testing.assert_allclose(a.mesh.positions, a0.mesh.positions, atol=1e-5 * h)
    # Blender re-bakes the clip at its 24 fps: the joints follow to 0.5% of the
    # height (0.17% measured), against 4% for a clip one frame off.
    for t in np.linspace(0.0, m0.duration, 11):
        p = fk(m.skeleton, *m.sample(np.array(t)))[1]
        p0 = fk(m0.skeleton, *m0.sample(np.array(t)))[1]
        assert np.abs(p - p0).max() <= 5e-3 * h, t
    assert abs(m.duration - m0.duration) <= 1.0 / 24 + 1e-6


@needs_blender
def test_conversion_is_cached(cesium_fbx, tmp_path, monkeypatch):
    monkeypatch.setenv("MORPHPLAYER_CACHE_DIR", str(tmp_path))
    first = fbx.fbx_to_glb(cesium_fbx)
    assert first.parent == tmp_path / "fbx" and [p.name for p in first.parent.iterdir()] == [first.name]

    def no_blender(*a, **k):
        raise AssertionError("Blender ran again")
    monkeypatch.setattr(subprocess, "run", no_blender)
    assert fbx.fbx_to_glb(cesium_fbx) == first
    m, _ = load_motion_and_asset(f"{cesium_fbx}#{next(iter(load_motion_and_asset(cesium_fbx)[1].animations))}")
    assert m.num_frames > 1


def test_without_blender_one_line_says_how(tmp_path, monkeypatch):
    f = tmp_path / "x.fbx"
    f.write_bytes(b"Kaydara FBX Binary  \x00")
    monkeypatch.setenv("MORPHPLAYER_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(fbx, "blender", lambda: None)
    with pytest.raises(InputError) as e:
        load_motion_and_asset(f)
    assert "bpy" in str(e.value) and "\n" not in str(e.value)


@needs_blender
def test_a_broken_fbx_is_one_line_and_leaves_no_cache_file(tmp_path, monkeypatch):
    f = tmp_path / "x.fbx"
    f.write_bytes(b"not an fbx at all")
    monkeypatch.setenv("MORPHPLAYER_CACHE_DIR", str(tmp_path / "cache"))
    with pytest.raises(InputError) as e:
        load_motion_and_asset(f)
    assert "Blender could not convert" in str(e.value) and "\n" not in str(e.value)
    assert list((tmp_path / "cache" / "fbx").iterdir()) == []


def test_bpy_in_the_readme_folder_is_found_without_a_variable(tmp_path, monkeypatch):
    """`pip install --target ~/.cache/morphplayer/bpy bpy` (the README) needs no
    variable: that folder goes first on the child's path when it holds bpy."""
    import sys
    from morphplayer.io import fbx
    for v in ("MORPHPLAYER_BPY_PYTHON", "MORPHPLAYER_BPY_PATH", "PYTHONPATH"):
        monkeypatch.delenv(v, raising=False)
    monkeypatch.setenv("MORPHPLAYER_CACHE_DIR", str(tmp_path))
    assert fbx.default_bpy_dir() == tmp_path / "bpy"
    (tmp_path / "bpy" / "bpy").mkdir(parents=True)
    exe, env = fbx.blender()
    assert exe == sys.executable and env["PYTHONPATH"] == str(tmp_path / "bpy")
    # an empty folder is not a Blender
    (tmp_path / "bpy" / "bpy").rmdir()
    got = fbx.blender()
    assert got is None or got[1].get("PYTHONPATH") != str(tmp_path / "bpy")
