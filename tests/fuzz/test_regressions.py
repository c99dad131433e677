"""The classes of the generated corpus of issue 15, each a regression test.

Every input here once gave a traceback, a hang, unbounded memory, a partial
output or a silent acceptance; each test checks the class's fix through the
command line (one line, exit 2, nothing written) or the reader, and, where
the input is valid, that it loads.  The fuzz tests (test_fuzz.py) search the
space around them.
"""
import base64
import json
import os
import time

import numpy as np
import pytest

from morphplayer.errors import InputError
from tests.fuzz.cases import bvh_text, check_promise, identity_map, run_cli

pytestmark = pytest.mark.filterwarnings("ignore")


@pytest.fixture
def rig():
    pytest.importorskip("pygltflib")
    from tests.io.test_gltf import Rig
    return Rig


def _ok_bvh(tmp_path, name="ok.bvh", **kw):
    p = tmp_path / name
    p.write_text(bvh_text(**kw))
    return p


# ------------------------------------------------------ numbers that overflow
@pytest.mark.parametrize("where", ["joint", "root"])
def test_offset_1e308_is_one_line_in_every_command(tmp_path, where):
    offs = [(0, 0, 0), (0, 1, 0)]
    offs[1 if where == "joint" else 0] = (0.0, 1e308, 0.0)
    bad = _ok_bvh(tmp_path, "bad.bvh", offsets=offs)
    ok = _ok_bvh(tmp_path)
    mp = tmp_path / "m.json"
    mp.write_text(identity_map(["Hips", "J1"]))
    for argv in (["info", bad], ["map", "suggest", bad, ok, "-o", tmp_path / "o.json"],
                 ["transition", bad, ok, "--map", mp, "-o", tmp_path / "t.bvh"],
                 ["retarget", ok, "--onto", bad, "--map", mp, "-o", tmp_path / "r.bvh"]):
        rc, lines = check_promise(argv, outputs=[tmp_path / "o.json", tmp_path / "t.bvh", tmp_path / "r.bvh"])
        assert rc == 2 and "beyond the 1e+12" in lines[0] and str(bad) in lines[0], lines


def test_frame_value_1e300_is_one_line(tmp_path):
    fr = np.zeros((3, 9))
    fr[1, 0] = 1e300
    bad = _ok_bvh(tmp_path, "bad.bvh", frames=fr)
    rc, lines = check_promise(["info", bad])
    assert rc == 2 and "root positions of 1e+300 at frame 1" in lines[0]


def test_largest_allowed_coordinates_still_load(tmp_path):
    from morphplayer.io.bvh import read_bvh
    m = read_bvh(_ok_bvh(tmp_path, offsets=[(0, 0, 0), (0, 1e12, 0)]))
    assert m.skeleton.offsets[1, 1] == 1e12


@pytest.mark.parametrize("which", ["ancestor", "joint", "inverse_bind"])
def test_all_zero_matrices_are_one_line(tmp_path, rig, which):
    r = rig()
    if which == "inverse_bind":
        bv = r.g.bufferViews[r.g.accessors[r.g.skins[0].inverseBindMatrices].bufferView]
        r.blob[bv.byteOffset:bv.byteOffset + bv.byteLength] = bytes(bv.byteLength)
    else:
        n = r.g.nodes[0 if which == "ancestor" else 1]
        n.matrix, n.translation, n.rotation, n.scale = [0.0] * 16, None, None, None
    p = r.save_glb(tmp_path / "z.glb")
    for argv in (["info", p], ["render", p, "--frames", "1", "--size", "32x18", "-q", "-o", tmp_path / "z.mp4"]):
        rc, lines = check_promise(argv, outputs=[tmp_path / "z.mp4"])
        assert rc == 2 and "singular" in lines[0], lines


# ----------------------------------------------------------------- paths
def test_nul_byte_in_paths_inside_files(tmp_path, rig):
    from morphplayer.io.gltf import read_gltf
    from morphplayer.io.readfile import read_input
    with pytest.raises(InputError, match="NUL"):
        read_input(str(tmp_path / "a\x00b.bvh"), 100)
    p = rig().save_gltf(tmp_path / "r.gltf", uri="rig\x00.bin", bin_path=tmp_path / "rig.bin")
    with pytest.raises(InputError, match="NUL") as e:
        read_gltf(p)
    assert "\x00" not in str(e.value).replace("\\x00", "")  or "\\x00" in str(e.value)
    ok = _ok_bvh(tmp_path)
    scene = tmp_path / "s.scene.json"
    scene.write_text(json.dumps({"version": 1, "a": {"motion": "ok\u0000.bvh"}}))
    rc, lines = check_promise(["render", scene, "--frames", "1", "--size", "32x18", "-q", "-o", tmp_path / "x.mp4"])
    assert rc == 2 and "NUL" in lines[0] and ok.exists()
    rc, lines = check_promise(["info", str(tmp_path / "a\x00.bvh")])
    assert rc == 2 and "NUL" in lines[0] and "\x00" not in lines[0]


def test_symlink_loops(tmp_path, rig):
    (tmp_path / "l1.bvh").symlink_to("l2.bvh")
    (tmp_path / "l2.bvh").symlink_to("l1.bvh")
    rc, lines = check_promise(["info", tmp_path / "l1.bvh"])
    assert rc == 2 and "symbolic link loop" in lines[0]
    (tmp_path / "b1.bin").symlink_to("b2.bin")
    (tmp_path / "b2.bin").symlink_to("b1.bin")
    r = rig()
    r.g.buffers = []
    import pygltflib as gl
    r.g.buffers = [gl.Buffer(byteLength=len(r.blob), uri="b1.bin")]
    p = tmp_path / "loop.gltf"
    p.write_text(r.g.to_json())
    rc, lines = check_promise(["info", p])
    assert rc == 2 and "link loop" in lines[0] and str(p) in lines[0]


# ----------------------------------------------------------------- JSON
def _deep(n=200_000):
    return "[" * n + "]" * n


@pytest.mark.parametrize("kind", ["map", "scene", "gltf"])
def test_json_nested_200000_deep_is_one_line(tmp_path, kind):
    ok = _ok_bvh(tmp_path)
    if kind == "map":
        p = tmp_path / "m.json"
        p.write_text('{"pairs": ' + _deep() + "}")
        argv = ["retarget", ok, "--onto", ok, "--map", p, "-o", tmp_path / "o.bvh"]
    elif kind == "scene":
        p = tmp_path / "s.scene.json"
        p.write_text('{"a": ' + _deep() + "}")
        argv = ["render", p, "--frames", "1", "--size", "32x18", "-q", "-o", tmp_path / "o.mp4"]
    else:
        p = tmp_path / "d.gltf"
        p.write_text('{"asset": {"version": "2.0"}, "x": ' + _deep() + "}")
        argv = ["info", p]
    rc, lines = check_promise(argv)
    assert rc == 2 and "nested too deeply" in lines[0] and str(p) in lines[0]


# ---------------------------------------------------------- valid, once refused
@pytest.mark.parametrize("suffix", [".gltf", ".glb"])
def test_data_uri_holding_the_whole_bin_loads_and_retargets(tmp_path, rig, suffix):
    import pygltflib as gl
    from morphplayer.io.gltf import read_gltf
    r = rig()
    r.g.buffers = [gl.Buffer(byteLength=len(r.blob),
                             uri="data:application/octet-stream;base64," + base64.b64encode(bytes(r.blob)).decode())]
    p = tmp_path / f"d{suffix}"
    if suffix == ".gltf":
        p.write_text(r.g.to_json())
    else:
        r.g.save_binary(str(p))
    plain = read_gltf(rig().save_glb(tmp_path / "plain.glb"))
    a = read_gltf(p)
    np.testing.assert_array_equal(a.mesh.positions, plain.mesh.positions)
    mp = tmp_path / "m.json"
    mp.write_text(identity_map(a.skeleton.names))
    out = tmp_path / "other" / "o.glb"
    rc, lines = check_promise(["retarget", tmp_path / "plain.glb", "--onto", p, "--map", mp, "-o", out])
    assert rc == 0, lines
    assert read_gltf(out).mesh.num_vertices == a.mesh.num_vertices


def test_utf8_bom_bvh_is_accepted_and_equal(tmp_path):
    from morphplayer.io.bvh import read_bvh
    fr = np.random.default_rng(0).uniform(-30, 30, (4, 9))
    plain = _ok_bvh(tmp_path, frames=fr)
    bom = tmp_path / "bom.bvh"
    bom.write_bytes(b"\xef\xbb\xbf" + plain.read_bytes())
    a, b = read_bvh(plain), read_bvh(bom)
    assert a.skeleton.names == b.skeleton.names
    np.testing.assert_array_equal(a.local_rot, b.local_rot)
    np.testing.assert_array_equal(a.root_pos, b.root_pos)


# ------------------------------------------------------- silently accepted
def test_extensions_required_as_a_string_is_refused(tmp_path, rig):
    r = rig()
    r.g.extensionsRequired = "KHR_draco_mesh_compression"
    rc, lines = check_promise(["info", r.save_glb(tmp_path / "e.glb")])
    assert rc == 2 and "'extensionsRequired' must be an array" in lines[0]


def test_byte_stride_smaller_than_its_element_is_refused(tmp_path, rig):
    r = rig()
    r.g.bufferViews[0].byteStride = 4    # POSITION: 12-byte elements
    rc, lines = check_promise(["info", r.save_glb(tmp_path / "s.glb")])
    assert rc == 2 and "byteStride 4 is smaller than its 12-byte element" in lines[0]


# --------------------------------------------------------- not regular files
@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this system")
@pytest.mark.parametrize("role", ["bvh", "map", "scene", "scene motion", "glb", "buffer", "image"])
def test_fifo_is_refused_before_reading(tmp_path, rig, role):
    ok = _ok_bvh(tmp_path)
    fifo = tmp_path / {"bvh": "f.bvh", "map": "f.json", "scene": "f.scene.json", "scene motion": "f.bvh",
                       "glb": "f.glb", "buffer": "f.bin", "image": "f.png"}[role]
    os.mkfifo(fifo)
    mp = tmp_path / "m.json"
    mp.write_text(identity_map(["Hips", "J1"]))
    if role in ("bvh", "glb"):
        argv = ["info", fifo]
    elif role == "map":
        argv = ["retarget", ok, "--onto", ok, "--map", fifo, "-o", tmp_path / "o.bvh"]
    elif role in ("scene", "scene motion"):
        scene = fifo
        if role == "scene motion":
            scene = tmp_path / "s.scene.json"
            scene.write_text(json.dumps({"version": 1, "a": {"motion": fifo.name}}))
        argv = ["render", scene, "--frames", "1", "--size", "32x18", "-q", "-o", tmp_path / "o.mp4"]
    else:
        import pygltflib as gl
        r = rig()
        if role == "image":
            r.g.images = [gl.Image(uri=fifo.name)]
            r.g.textures = [gl.Texture(source=0)]
            r.g.materials[0].pbrMetallicRoughness.baseColorTexture = gl.TextureInfo(index=0)
            p = r.save_glb(tmp_path / "r.glb")
        else:
            r.g.buffers = [gl.Buffer(byteLength=len(r.blob), uri=fifo.name)]
            p = tmp_path / "r.gltf"
            p.write_text(r.g.to_json())
        argv = ["info", p]
    t = time.perf_counter()
    rc, lines = check_promise(argv, seconds=30)
    assert rc == 2 and "FIFO" in lines[0] and "only regular files are read" in lines[0], lines
    assert time.perf_counter() - t < 30


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="no /dev/zero")
@pytest.mark.parametrize("name", ["z.bvh", "z.json", "z.glb"])
def test_link_to_dev_zero_is_refused_before_reading(tmp_path, name):
    z = tmp_path / name
    z.symlink_to("/dev/zero")
    ok = _ok_bvh(tmp_path)
    argv = (["retarget", ok, "--onto", ok, "--map", z, "-o", tmp_path / "o.bvh"] if name.endswith(".json")
            else ["info", z])
    rc, lines = check_promise(argv, seconds=30)
    assert rc == 2 and "character device" in lines[0]


def test_size_cap_is_checked_before_reading(tmp_path, monkeypatch):
    from morphplayer.io import readfile
    p = _ok_bvh(tmp_path)
    size = p.stat().st_size
    reads = []
    real_read = os.read
    monkeypatch.setattr(readfile.os, "read", lambda fd, n: reads.append(n) or real_read(fd, n))
    with pytest.raises(InputError) as e:
        readfile.read_input(p, size - 1, "BVH file")
    assert str(e.value) == f"{p}: {size} bytes is more than the {size - 1} bytes a BVH file may have"
    assert reads == []      # refused on fstat, nothing read
    assert readfile.read_input(p, size, "BVH file") == p.read_bytes()


# ------------------------------------------------------ amplification caps
def _rig_with_key_at(rig, tmp_path, t_last, name="long.glb"):
    from scipy.spatial.transform import Rotation
    r = rig()
    r.animate(1, "rotation", [0.0, t_last], Rotation.from_euler("x", [[0], [60]], degrees=True).as_quat())
    return r.save_glb(tmp_path / name)


def test_key_times_far_out_are_capped_before_allocating(tmp_path, rig, monkeypatch):
    import tracemalloc
    p = _rig_with_key_at(rig, tmp_path, 1e6)           # 3e7 frames at 30 fps
    tracemalloc.start()
    rc, lines = check_promise(["info", p])
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert rc == 2 and "30000001 frames at 30 fps is more than the 1000000 frames" in lines[0], lines
    assert peak < 200e6, f"peak {peak / 1e6:.0f} MB before refusing"
    # frames x joints: 2 joints, 3e5 frames under a cap lowered to 1e5 samples
    from morphplayer.io import gltf_anim
    monkeypatch.setattr(gltf_anim, "MAX_SAMPLES", 100_000)
    rc, lines = check_promise(["info", _rig_with_key_at(rig, tmp_path, 1e4, "l2.glb")])
    assert rc == 2 and "300001 frames x 2 joints = 600002 samples" in lines[0] and "GB" in lines[0], lines


def test_bvh_samples_cap_before_parsing(tmp_path, monkeypatch):
    from morphplayer.io import bvh
    monkeypatch.setattr(bvh, "MAX_SAMPLES", 10, raising=False)
    import morphplayer.io.readfile as rf
    monkeypatch.setattr(rf, "MAX_SAMPLES", 10)
    p = _ok_bvh(tmp_path, frames=np.zeros((20, 9)))
    rc, lines = check_promise(["info", p])
    assert rc == 2 and "frames x 2 joints" in lines[0] and "more than the 10" in lines[0], lines


# ------------------------------------------------------------ costs that grew
def test_map_suggest_cost_stays_low_for_wide_skeletons_and_long_names(tmp_path):
    rng = np.random.default_rng(1)
    a = _ok_bvh(tmp_path, "a.bvh", offsets=[(0, 0, 0)] + rng.normal(size=(100, 3)).tolist())
    b = _ok_bvh(tmp_path, "b.bvh", offsets=[(0, 0, 0)] + rng.normal(size=(100, 3)).tolist(),
                names=["Root"] + [f"K{i}" for i in range(100)])
    long = _ok_bvh(tmp_path, "c.bvh", offsets=[(0, 0, 0), (0, 1, 0), (1, 0, 0)],
                   names=["Hips", "x" * 50_000, "LeftArm" * 7000])
    t = time.perf_counter()
    for s, d in ((a, b), (long, a)):
        rc, lines = check_promise(["map", "suggest", s, d, "-o", tmp_path / "o.json"], seconds=120)
        assert rc in (0, 2)
    # Once 254 s and 57 s; a budget far above today's ~1 s keeps the test stable.
    assert time.perf_counter() - t < 60


def test_map_of_30000_unknown_pairs_is_read_in_linear_time(tmp_path):
    from morphplayer.io.mapfile import read_mapfile
    mp = tmp_path / "m.json"
    mp.write_text(json.dumps({"pairs": [[f"x{i}", f"y{i}"] for i in range(30_000)]}, indent=1))
    t = time.perf_counter()
    m = read_mapfile(mp)
    assert len(m.pairs) == 30_000 and time.perf_counter() - t < 5.0   # once 15 s


def test_900000_empty_nodes_load_in_linear_time(tmp_path, rig):
    r = rig()
    p = r.save_gltf(tmp_path / "r.gltf")
    js = json.loads(p.read_text())
    js["nodes"] += [{}] * 900_000
    p.write_text(json.dumps(js))
    t = time.perf_counter()
    rc, lines = check_promise(["info", p], seconds=120)
    assert rc == 0 and time.perf_counter() - t < 60


def test_a_name_too_long_for_the_file_system_is_one_line(tmp_path):
    """Found by benchmarks/reliability.py: a scene naming a 1000-character file
    (ENAMETOOLONG from the system, not a missing file)."""
    (tmp_path / "ok.bvh").write_text(bvh_text())
    scene = tmp_path / "s.scene.json"
    scene.write_text(json.dumps({"version": 1, "a": {"motion": "x" * 1000 + ".bvh"}}))
    rc, lines = check_promise(["render", scene, "--frames", "1", "--size", "32x18", "-q", "-o", tmp_path / "o.mp4"])
    assert rc == 2 and "xxxx" in lines[0] and len(lines) == 1
