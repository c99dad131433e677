"""``retarget -o OUT.fbx`` and ``transition -o OUT.fbx`` (Blender writes the
FBX from our GLB): read back by our FBX reader (Blender) and by assimp, the
joints are where our own FK puts them, in metres; without Blender, or when
Blender fails, one line, exit 2, nothing written.

Blender's FBX counts in centimetres (``UnitScaleFactor`` 1: one unit is one
cm), so lengths in the file are 100 times our metres; Blender's reader
gives metres back, assimp centimetres (scaled back here).  The floor:
float32 keys, about 7e-6 of the height for the retargeted clip (6.4e-6
through Blender, 7.0e-6 through assimp); a clip one frame off is 1e-2 of it,
a unit error a factor of 100.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from morphplayer.cli import main
from morphplayer.core.correspondence import bind_mapping, identity_mapping
from morphplayer.core.fk import fk, motion_fk
from morphplayer.core.retarget import retarget
from morphplayer.io import fbx
from morphplayer.io.bvh import read_bvh
from morphplayer.io.gltf import read_gltf
from morphplayer.io.load import load_motion_and_asset, load_placed
from morphplayer.io.mapfile import read_mapfile, write_mapfile
from tests.commands.transition_case import walk_run_args
from tests.conftest import data_file
from tests.interop.fbx_tools import assimp_glb, fbx_double, needs_blender

pytestmark = pytest.mark.filterwarnings("ignore")
MAPS = Path(__file__).resolve().parents[1] / "data"
TOL = 5e-5   # of the height: 7x the floor measured, 200x under a frame's shift


def _retarget(out, *extra):
    return main(["retarget", str(data_file("bvh/02_01.bvh")), "--onto", str(data_file("gltf/Fox.glb")),
                 "--map", str(MAPS / "map_cmu_fox.json"), "-o", str(out), "--name", "HumanWalk",
                 "--no-limits", "--no-contacts", "--quiet", *extra])


@pytest.fixture(scope="module")
def fox_fbx(tmp_path_factory):
    """The CMU walk retargeted onto the fox, written as FBX, and retarget()'s own result."""
    if fbx.blender() is None:
        pytest.skip("bpy not installed")
    out = tmp_path_factory.mktemp("fbx_out") / "fox_walks.fbx"
    assert _retarget(out) == 0
    src = load_placed(data_file("bvh/02_01.bvh"))[0]
    fox = read_gltf(data_file("gltf/Fox.glb"))
    ref = retarget(src, fox.skeleton, bind_mapping(read_mapfile(MAPS / "map_cmu_fox.json"),
                                                   src.skeleton, fox.skeleton))
    return out, src, fox, ref


@needs_blender
def test_retarget_fbx_reads_back_where_our_fk_puts_it(fox_fbx, tmp_path, monkeypatch):
    out, src, fox, ref = fox_fbx
    monkeypatch.setenv("MORPHPLAYER_CACHE_DIR", str(tmp_path))
    data = out.read_bytes()
    assert data.startswith(b"Kaydara FBX Binary") and fbx_double(data, b"UnitScaleFactor") == 1.0  # cm
    got, asset = load_motion_and_asset(f"{out}#HumanWalk", fps=round(src.fps))
    # The fox with every clip it had, plus the new one, under its own name.
    assert sorted(asset.animations) == ["HumanWalk", "Run", "Survey", "Walk"]
    assert got.skeleton.names == fox.skeleton.names and got.num_frames == src.num_frames
    h = fox.skeleton.height()
    assert np.abs(got.skeleton.offsets - fox.skeleton.offsets).max() <= 1e-5 * h
    assert asset.mesh.num_vertices == fox.mesh.num_vertices
    np.testing.assert_allclose(asset.mesh.positions, fox.mesh.positions, atol=1e-5 * h)  # metres, not cm
    assert np.abs(motion_fk(got)[1] - motion_fk(ref)[1]).max() <= TOL * h


@needs_blender
def test_retarget_fbx_as_assimp_reads_it(fox_fbx, tmp_path):
    out, src, fox, ref = fox_fbx
    # assimp names the take as the file does: Blender's "Object|Action".
    got = load_motion_and_asset(f"{assimp_glb(out, tmp_path / 'a.glb')}#root|HumanWalk", fps=round(src.fps))[0]
    assert got.num_frames == ref.num_frames
    assert np.abs(motion_fk(got)[1] * 0.01 - motion_fk(ref)[1]).max() <= TOL * fox.skeleton.height()


@needs_blender
def test_fbx_target_gives_the_same_clip(fox_fbx, tmp_path, monkeypatch):
    """An FBX target is its converted GLB: retargeting onto the FBX the fox
    became gives the clip retargeting onto the fox gives."""
    out, src, fox, ref = fox_fbx
    monkeypatch.setenv("MORPHPLAYER_CACHE_DIR", str(tmp_path / "cache"))
    fox_as_fbx = fbx.gltf_to_fbx(data_file("gltf/Fox.glb"), tmp_path / "fox.fbx")
    glb = tmp_path / "onto_fbx.glb"
    assert main(["retarget", str(data_file("bvh/02_01.bvh")), "--onto", str(fox_as_fbx), "--map",
                 str(MAPS / "map_cmu_fox.json"), "-o", str(glb), "--name", "HumanWalk", "--no-limits",
                 "--no-contacts", "--quiet"]) == 0
    got = read_gltf(glb, fps=src.fps).animations["HumanWalk"]
    assert np.abs(motion_fk(got)[1] - motion_fk(ref)[1]).max() <= TOL * fox.skeleton.height()
    # Rewriting the FBX target itself is refused (Blender would rewrite the whole file).
    assert main(["retarget", str(data_file("bvh/02_01.bvh")), "--onto", str(fox_as_fbx), "--map",
                 str(MAPS / "map_cmu_fox.json"), "-o", str(fox_as_fbx), "--quiet"]) == 2


@needs_blender
def test_transition_fbx_holds_the_bvh_morph(tmp_path, monkeypatch):
    monkeypatch.setenv("MORPHPLAYER_CACHE_DIR", str(tmp_path / "cache"))
    args = walk_run_args(tmp_path)
    assert main(args + ["-o", str(tmp_path / "m.bvh")]) == 0
    assert main(args + ["-o", str(tmp_path / "m.fbx")]) == 0
    assert (tmp_path / "m.report.json").is_file()
    b = read_bvh(tmp_path / "m.bvh")
    pb = fk(b.skeleton, b.local_rot, b.root_pos, b.local_pos)[1]
    height = float(np.ptp(pb[0, :, 1]))
    # Blender's reading: the root's translation comes back scaled by about
    # 1 + 7e-5 (measured; the rest exact to 1e-5 of the height), so the error
    # grows with the distance travelled: 2.1e-4 of the height after 70 m.
    g, _ = load_motion_and_asset(tmp_path / "m.fbx", fps=round(b.fps))
    assert g.skeleton.names == b.skeleton.names and g.num_frames == b.num_frames
    pg = fk(g.skeleton, g.local_rot, g.root_pos, g.local_pos)[1]
    travel = np.linalg.norm(b.root_pos - b.root_pos[0], axis=-1)
    assert np.all(np.abs(pg - pb).max(axis=(1, 2)) <= TOL * height + 2e-4 * travel)
    # The file itself holds the morph to float32: assimp reads it so (7e-7 measured).
    ga = load_motion_and_asset(assimp_glb(tmp_path / "m.fbx", tmp_path / "ma.glb"), fps=round(b.fps))[0]
    pa = fk(ga.skeleton, ga.local_rot, ga.root_pos, ga.local_pos)[1]
    pa = pa[:, [ga.skeleton.index[n] for n in b.skeleton.names]] * 0.01   # assimp: cm
    assert ga.num_frames == b.num_frames and np.abs(pa - pb).max() <= TOL * height


@needs_blender
def test_transition_fbx_carries_both_meshes_in_one_take(tmp_path, monkeypatch):
    monkeypatch.setenv("MORPHPLAYER_CACHE_DIR", str(tmp_path / "cache"))
    out = tmp_path / "t.fbx"
    assert main(["transition", f"{data_file('gltf/Fox.glb')}#Walk", str(data_file("gltf/CesiumMan.glb")),
                 "--map", str(MAPS / "map_fox_cesiumman.json"), "-o", str(out), "--quiet"]) == 0
    data = out.read_bytes()
    assert b"A:fox" in data and b"B:mesh0" in data           # both sides' meshes
    _, asset = load_motion_and_asset(out)
    assert list(asset.animations) == ["Walk -> animation0"]   # one take: every rig plays in it


@pytest.mark.parametrize("cmd", ["retarget", "transition"])
def test_without_blender_one_line_and_nothing_written(cmd, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(fbx, "blender", lambda: None)

    def no_work(*a, **k):
        raise AssertionError("computed although nothing could be written")
    import morphplayer.io.retarget_run as rr
    import morphplayer.player.session as ps
    monkeypatch.setattr(rr, "retarget_loaded", no_work)
    monkeypatch.setattr(ps, "Session", no_work)
    out = tmp_path / "out" / "x.fbx"
    out.parent.mkdir()
    walk = data_file("bvh/02_01.bvh")
    mp = tmp_path / "id.json"
    write_mapfile(mp, identity_mapping(read_bvh(walk).skeleton))
    argv = (["retarget", str(walk), "--onto", str(data_file("gltf/Fox.glb"))] if cmd == "retarget"
            else ["transition", str(walk), str(walk)]) + ["--map", str(mp), "-o", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and str(out) in err and "writing FBX needs Blender" in err and "bpy" in err
    assert list(out.parent.iterdir()) == []


def test_a_failing_blender_leaves_nothing(tmp_path, capsys, monkeypatch):
    """Blender that runs and fails (here: a Python that exits 1) is one line
    naming the output; no file, temporary or final, stays."""
    monkeypatch.setenv("MORPHPLAYER_BPY_PYTHON", "/bin/false")
    out = tmp_path / "out" / "x.fbx"
    out.parent.mkdir()
    walk = data_file("bvh/02_01.bvh")
    mp = tmp_path / "id.json"
    write_mapfile(mp, identity_mapping(read_bvh(walk).skeleton))
    assert main(["transition", str(walk), str(walk), "--map", str(mp), "-o", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith(f"morphplayer: {out}: Blender could not convert")
    assert list(out.parent.iterdir()) == []
