"""``morphplayer retarget``: outputs that reload and match, and one-line refusals."""
import json
import struct
from pathlib import Path

import numpy as np
import pytest

from morphplayer.cli import main
from morphplayer.core.correspondence import bind_mapping, identity_mapping
from morphplayer.core.fk import motion_fk
from morphplayer.core.retarget import retarget
from morphplayer.io.bvh import read_bvh
from morphplayer.io.load import load_placed
from morphplayer.io.mapfile import read_mapfile, write_mapfile
from tests.conftest import data_file

MAPS = Path(__file__).resolve().parents[1] / "data"


@pytest.fixture
def identity_map(tmp_path):
    s = read_bvh(data_file("bvh/02_01.bvh")).skeleton
    p = tmp_path / "id.json"
    write_mapfile(p, identity_mapping(s))
    return p


def cli(capsys, *argv):
    # These tests check the pure transfer (retarget() itself); contacts have tests/commands/test_cli_contacts.py.
    if argv and argv[0] == "retarget":
        argv = argv + ("--no-contacts",)
    rc = main([str(a) for a in argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_bvh_to_bvh_reloads_with_target_skeleton_and_source_timing(tmp_path, capsys, identity_map):
    src_p, tgt_p = data_file("bvh/02_01.bvh"), data_file("bvh/07_01.bvh")
    out = tmp_path / "out.bvh"
    # --no-limits: the pure transfer, which retarget() computes
    rc, _, err = cli(capsys, "retarget", src_p, "--onto", tgt_p, "--map", identity_map, "-o", out, "--no-limits")
    assert rc == 0, err
    m = read_bvh(out)
    src, tgt = read_bvh(src_p), read_bvh(tgt_p).skeleton
    assert m.skeleton.names == tgt.names and np.array_equal(m.skeleton.parents, tgt.parents)
    assert np.allclose(m.skeleton.offsets, tgt.offsets, atol=1e-6)
    assert m.skeleton.channels == tgt.channels
    assert m.num_frames == src.num_frames and m.frame_time == pytest.approx(src.frame_time, rel=1e-6)
    # what the file holds is what retarget() computes (to the 6 decimals written)
    ref = retarget(src, tgt, bind_mapping(identity_mapping(src.skeleton, tgt), src.skeleton, tgt))
    assert np.abs(motion_fk(m)[1] - motion_fk(ref)[1]).max() < 1e-4 * tgt.height()
    assert "wrote" in err and err.count("\n") == 1


# ------------------------------------------------------------------ glTF output
def glb_json_and_bin(path):
    raw = Path(path).read_bytes()
    magic, version, length = struct.unpack_from("<4sII", raw)
    assert magic == b"glTF" and version == 2 and length == len(raw)
    jl, jt = struct.unpack_from("<I4s", raw, 12)
    assert jt == b"JSON" and jl % 4 == 0
    doc = json.loads(raw[20:20 + jl])
    bl, bt = struct.unpack_from("<I4s", raw, 20 + jl)
    assert bt == b"BIN\x00"
    return doc, raw[28 + jl:28 + jl + bl]


def validate_glb(path):
    """Structural glTF 2.0 checks: every view/accessor in bounds, aligned, and
    every animation sampler input strictly increasing with exact min/max."""
    doc, binary = glb_json_and_bin(path)
    size = {5120: 1, 5121: 1, 5122: 2, 5123: 2, 5125: 4, 5126: 4}
    ncomp = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
    assert len(doc["buffers"]) == 1 and doc["buffers"][0]["byteLength"] <= len(binary)
    for v in doc["bufferViews"]:
        assert v.get("byteOffset", 0) + v["byteLength"] <= doc["buffers"][v["buffer"]]["byteLength"]
    def read(ai):
        a = doc["accessors"][ai]
        v = doc["bufferViews"][a["bufferView"]]
        es = size[a["componentType"]] * ncomp[a["type"]]
        stride = v.get("byteStride", es)
        off = v.get("byteOffset", 0) + a.get("byteOffset", 0)
        assert off % size[a["componentType"]] == 0
        assert a.get("byteOffset", 0) + stride * (a["count"] - 1) + es <= v["byteLength"]
        if a["componentType"] != 5126:
            return None
        rows = [np.frombuffer(binary, "<f4", ncomp[a["type"]], off + i * stride) for i in range(a["count"])]
        return np.array(rows)
    for ai in range(len(doc["accessors"])):
        read(ai)
    for an in doc.get("animations", []):
        for s in an["samplers"]:
            t = read(s["input"])[:, 0]
            a = doc["accessors"][s["input"]]
            assert np.all(np.diff(t) > 0)
            assert a["min"] == [float(t.min())] and a["max"] == [float(t.max())]
            out = read(s["output"])
            assert out.shape[0] == t.shape[0] and np.all(np.isfinite(out))
        for c in an["channels"]:
            assert 0 <= c["sampler"] < len(an["samplers"]) and 0 <= c["target"]["node"] < len(doc["nodes"])
    return doc


def test_bvh_onto_fox_glb_adds_animation_that_reloads(tmp_path, capsys):
    gltf = pytest.importorskip("morphplayer.io.gltf")
    src_p, fox_p = data_file("bvh/02_01.bvh"), data_file("gltf/Fox.glb")
    out = tmp_path / "fox_walks.glb"
    rc, _, err = cli(capsys, "retarget", src_p, "--onto", fox_p, "--map", MAPS / "map_cmu_fox.json",
                     "-o", out, "--name", "HumanWalk", "--no-limits")
    assert rc == 0, err
    # the new clip comes after the fox's own, so the message says how to play it
    assert err.rstrip().endswith(f"; play it: morphplayer view {out}#HumanWalk"), err
    doc = validate_glb(out)
    before, _ = glb_json_and_bin(fox_p)
    # everything the fox had is still there, plus one animation
    assert [a["name"] for a in doc["animations"]] == ["Survey", "Walk", "Run", "HumanWalk"]
    for key in ("meshes", "skins", "nodes", "materials", "images"):
        assert len(doc[key]) == len(before[key])
    # The source is retargeted in metres (CMU units detected), the fox as its
    # glTF declares (metres): compare with retarget() of the same inputs.
    src = load_placed(src_p)[0]
    asset = gltf.read_gltf(out, fps=src.fps)
    got = asset.animations["HumanWalk"]
    assert got.num_frames == src.num_frames
    fox = gltf.read_gltf(fox_p)
    ref = retarget(src, fox.skeleton, bind_mapping(read_mapfile(MAPS / "map_cmu_fox.json"),
                                                   src.skeleton, fox.skeleton))
    # the file plays what retarget() computed (float32 keys)
    assert np.abs(motion_fk(got)[1] - motion_fk(ref)[1]).max() < 1e-4 * fox.skeleton.height()
    # the other animations are untouched
    assert np.array_equal(asset.animations["Walk"].local_rot, gltf.read_gltf(fox_p, fps=src.fps)
                          .animations["Walk"].local_rot)


@pytest.mark.parametrize("name, anim", [("Fox", "Walk"), ("RiggedSimple", "animation0"),
                                        ("RiggedFigure", "animation0")])
def test_glb_identity_roundtrip(tmp_path, capsys, name, anim):
    """A clip through the identity map back into its own file plays the same.

    Fox: the path on the hip below a floor-level root; RiggedSimple: joints
    under Z-up/Armature *matrix* nodes (unfolded), and a joint node with a
    matrix (turned into TRS so it can be animated); RiggedFigure: a rotated root.
    """
    gltf = pytest.importorskip("morphplayer.io.gltf")
    path = data_file(f"gltf/{name}.glb")
    asset = gltf.read_gltf(path)
    mp = tmp_path / "id.json"
    write_mapfile(mp, identity_mapping(asset.skeleton))
    out = tmp_path / "same.glb"
    rc, _, err = cli(capsys, "retarget", f"{path}#{anim}", "--onto", path, "--map", mp, "-o", out)
    assert rc == 0, err
    validate_glb(out)
    a = gltf.read_gltf(out)
    assert list(a.animations)[-1] == f"{anim}_2"
    p0, p1 = motion_fk(a.animations[anim])[1], motion_fk(a.animations[f"{anim}_2"])[1]
    assert np.abs(p0 - p1).max() < 1e-5 * asset.skeleton.height()
    assert np.abs(motion_fk(asset.animations[anim])[1] - p0).max() < 1e-5 * asset.skeleton.height()


def test_fox_walk_onto_cmu_bvh(tmp_path, capsys):
    pytest.importorskip("morphplayer.io.gltf")
    out = tmp_path / "man.bvh"
    rc, _, err = cli(capsys, "retarget", f"{data_file('gltf/Fox.glb')}#Walk", "--onto",
                     data_file("bvh/cmu_12_01_walk.bvh"), "--map", MAPS / "map_fox_cmu.json", "-o", out, "--quiet")
    assert rc == 0 and err == ""
    m = read_bvh(out)
    # the source's rate: Fox's Walk read at about 30 fps, fitted to its 0.7083 s
    assert m.num_frames == 22 and m.fps == pytest.approx(21 / 0.7083333, rel=1e-5) and m.skeleton.num_joints == 31


# --------------------------------------------------------------------- refusals
def refused(capsys, tmp_path, *argv, what):
    out = tmp_path / "out.bvh" if not any(str(a).endswith(".glb") and a == argv[-1] for a in argv) else argv[-1]
    rc, stdout, err = cli(capsys, *argv)
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("morphplayer: ") and what in lines[0], err
    assert "Traceback" not in err
    assert not Path(out).exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out")]  # no temp files
    return lines[0]


def test_unknown_joint_name(tmp_path, capsys):
    mp = tmp_path / "m.json"
    mp.write_text('{"pairs": [\n  ["Hips", "Hips"],\n  ["LeftUpLg", "LeftUpLeg"]\n]}\n')
    line = refused(capsys, tmp_path, "retarget", data_file("bvh/02_01.bvh"), "--onto", data_file("bvh/07_01.bvh"),
                   "--map", mp, "-o", tmp_path / "out.bvh", what="did you mean 'LeftUpLeg'")
    assert f"{mp}:3:" in line


def test_crossed_ancestry(tmp_path, capsys):
    mp = tmp_path / "m.json"
    mp.write_text('{"pairs": [["Hips", "Hips"], ["Spine", "Head"], ["Head", "Spine"]]}')
    refused(capsys, tmp_path, "retarget", data_file("bvh/02_01.bvh"), "--onto", data_file("bvh/07_01.bvh"),
            "--map", mp, "-o", tmp_path / "out.bvh", what="crossed ancestry")


def test_map_for_other_skeletons(tmp_path, capsys):
    line = refused(capsys, tmp_path, "retarget", data_file("bvh/02_01.bvh"), "--onto", data_file("bvh/07_01.bvh"),
                   "--map", MAPS / "map_fox_cmu.json", "-o", tmp_path / "out.bvh", what="for other skeletons")
    assert "gltf/Fox.glb" in line and "'b_Hip_01'" in line


def test_reversed_one_to_one_map_is_used_reversed(tmp_path, capsys):
    """A map written [target, source] that is invalid as written but valid
    reversed: retarget uses it reversed (with a note), and the result is the
    one the explicitly reversed map gives.  (Maps invalid both ways, e.g.
    crossed ancestry, stay refused: test_crossed_ancestry.)"""
    from morphplayer.io.mapfile import read_mapfile, write_mapfile
    src, fox = data_file("bvh/02_01.bvh"), data_file("gltf/Fox.glb")
    a, b = tmp_path / "a.bvh", tmp_path / "b.bvh"
    assert main(["retarget", str(src), "--onto", str(fox), "--map", str(MAPS / "map_fox_cmu.json"),
                 "-o", str(a)]) == 0
    assert "using it reversed" in capsys.readouterr().err
    flipped = tmp_path / "flipped.json"
    write_mapfile(flipped, read_mapfile(MAPS / "map_fox_cmu.json").reversed())
    assert main(["retarget", str(src), "--onto", str(fox), "--map", str(flipped), "-o", str(b), "--quiet"]) == 0
    assert a.read_text() == b.read_text()


def test_nan_motion(tmp_path, capsys, identity_map):
    text = data_file("bvh/02_01.bvh").read_text().splitlines()
    i = next(k for k, ln in enumerate(text) if ln.startswith("Frame Time")) + 5
    vals = text[i].split()
    vals[7] = "nan"
    text[i] = " ".join(vals)
    bad = tmp_path / "nan.bvh"
    bad.write_text("\n".join(text) + "\n")
    line = refused(capsys, tmp_path, "retarget", bad, "--onto", data_file("bvh/07_01.bvh"), "--map", identity_map,
                   "-o", tmp_path / "out.bvh", what=str(bad))
    assert f"{bad}:{i + 1}:" in line


def test_glb_output_needs_gltf_target(tmp_path, capsys, identity_map):
    out = tmp_path / "out.glb"
    refused(capsys, tmp_path, "retarget", data_file("bvh/02_01.bvh"), "--onto", data_file("bvh/07_01.bvh"),
            "--map", identity_map, "-o", out, what="not glTF")


def test_bad_output_suffix_and_missing_files(tmp_path, capsys, identity_map):
    refused(capsys, tmp_path, "retarget", data_file("bvh/02_01.bvh"), "--onto", data_file("bvh/07_01.bvh"),
            "--map", identity_map, "-o", tmp_path / "out.obj", what="must be .bvh, .glb, .gltf or .fbx")
    refused(capsys, tmp_path, "retarget", tmp_path / "missing.bvh", "--onto", data_file("bvh/07_01.bvh"),
            "--map", identity_map, "-o", tmp_path / "out.bvh", what="no such file")
    refused(capsys, tmp_path, "retarget", data_file("bvh/02_01.bvh"), "--onto", data_file("bvh/07_01.bvh"),
            "--map", tmp_path / "nomap.json", "-o", tmp_path / "out.bvh", what="no such file")


def test_long_clips_go_in_chunks_with_progress_and_same_result(tmp_path, capsys, identity_map, monkeypatch):
    import morphplayer.commands.retarget as cmd
    import morphplayer.io.retarget_run as run
    args = ["retarget", data_file("bvh/02_01.bvh"), "--onto", data_file("bvh/07_01.bvh"), "--map", identity_map]
    rc, _, _ = cli(capsys, *args, "-o", tmp_path / "one.bvh")
    assert rc == 0
    monkeypatch.setattr(cmd, "CHUNK", 100)
    monkeypatch.setattr(run, "CHUNK", 100)
    rc, _, err = cli(capsys, *args, "-o", tmp_path / "chunked.bvh")
    assert rc == 0
    assert [ln for ln in err.splitlines() if "frames (" in ln][-1].endswith("344/344 frames (100%)")
    assert (tmp_path / "one.bvh").read_text() == (tmp_path / "chunked.bvh").read_text()
