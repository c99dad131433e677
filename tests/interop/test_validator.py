"""Our glTF outputs checked by the Khronos glTF-Validator, and made self-contained.

The validator (npm ``gltf-validator``) runs through node; install it outside
the repository once::

    npm install --prefix ~/.cache/morphplayer/gltf-validator gltf-validator

(or point MORPHPLAYER_GLTF_VALIDATOR at such a folder).  Where node or the
package is missing the validator tests skip with that reason; the
self-containedness tests run everywhere.  The promise: an output adds no
validator error or warning code its input did not have (the inputs carry
their own, e.g. CesiumMan's non-normalised weights), and never an IO_ERROR
or UNSATISFIED_DEPENDENCY.
"""
import base64
import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import data_file
from tests.fuzz.cases import check_promise

pytestmark = pytest.mark.filterwarnings("ignore")
HERE = Path(__file__).resolve().parent


def _validator_dir():
    d = Path(os.environ.get("MORPHPLAYER_GLTF_VALIDATOR", Path.home() / ".cache" / "morphplayer" / "gltf-validator"))
    return d if (d / "node_modules" / "gltf-validator").is_dir() else None


@pytest.fixture(scope="module")
def validate():
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed: the Khronos glTF-Validator runs on node")
    d = _validator_dir()
    if d is None:
        pytest.skip("npm package gltf-validator not found: npm install --prefix "
                    "~/.cache/morphplayer/gltf-validator gltf-validator (or set MORPHPLAYER_GLTF_VALIDATOR)")

    def run(path) -> set:
        r = subprocess.run([node, str(HERE / "validate_gltf.js"), str(d), str(path)], capture_output=True,
                           text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        rep = json.loads(r.stdout)
        return {m["code"] for m in rep["issues"]["messages"] if m["severity"] <= 1}
    return run


def _rig():
    pytest.importorskip("pygltflib")
    from tests.io.test_gltf import Rig
    return Rig()


def _identity_map(path, names):
    path.write_text(json.dumps({"pairs": [[n, n] for n in names]}))
    return path


def _retarget(src, onto, out, tmp_path):
    from morphplayer.io.load import load_motion
    mp = _identity_map(tmp_path / "id.json", load_motion(onto).skeleton.names)
    rc, lines = check_promise(["retarget", src, "--onto", onto, "--map", mp, "-o", out, "--quiet"])
    assert rc == 0, lines
    return out


def _with_external_image(tmp_path):
    import pygltflib as gl
    from PIL import Image
    from scipy.spatial.transform import Rotation
    r = _rig()
    src = tmp_path / "src"
    src.mkdir()
    Image.new("RGBA", (4, 4), (200, 30, 30, 255)).save(src / "tex.png")
    r.g.images = [gl.Image(uri="tex.png")]
    r.g.textures = [gl.Texture(source=0)]
    r.g.materials[0].pbrMetallicRoughness.baseColorTexture = gl.TextureInfo(index=0)
    r.animate(1, "rotation", [0.0, 1.0], Rotation.from_euler("x", [[0], [40]], degrees=True).as_quat())
    return r.save_gltf(src / "rig.gltf")


def _with_sparse(tmp_path):
    """The rig plus a sparse accessor without a bufferView (zeros, one value set)."""
    import pygltflib as gl
    from scipy.spatial.transform import Rotation
    r = _rig()
    r.animate(1, "rotation", [0.0, 1.0], Rotation.from_euler("x", [[0], [40]], degrees=True).as_quat())
    idx = r.acc(np.array([1], np.uint16), gl.SCALAR, gl.UNSIGNED_SHORT)
    val = r.acc(np.array([[0.5, 0.0, 0.0]], np.float32), gl.VEC3)
    iv, vv = r.g.accessors[idx].bufferView, r.g.accessors[val].bufferView
    r.g.accessors = r.g.accessors[:idx]
    r.g.accessors.append(gl.Accessor(componentType=gl.FLOAT, count=12, type=gl.VEC3, min=[0, 0, 0], max=[0.5, 0, 0],
                                     byteOffset=None,
                                     sparse=gl.Sparse(count=1, indices=gl.AccessorSparseIndices(bufferView=iv, componentType=gl.UNSIGNED_SHORT),
                                                      values=gl.AccessorSparseValues(bufferView=vv))))
    r.g.meshes[0].primitives[0].targets = [{"POSITION": len(r.g.accessors) - 1}]
    r.g.meshes[0].weights = [0.0]
    p = r.save_glb(tmp_path / "sparse.glb")
    js = json.loads(p.read_bytes()[20:20 + int.from_bytes(p.read_bytes()[12:16], "little")])
    assert "byteOffset" not in js["accessors"][-1]   # the input is clean
    return p


@pytest.mark.parametrize("suffix", [".glb", ".gltf"])
def test_external_image_is_embedded_and_the_output_opens_elsewhere(tmp_path, suffix):
    from morphplayer.io.gltf import read_gltf
    src = _with_external_image(tmp_path)
    out = _retarget(src, src, tmp_path / "elsewhere" / f"out{suffix}", tmp_path)
    assert sorted(p.name for p in out.parent.iterdir()) == [out.name]      # one file, nothing beside it
    a, b = read_gltf(src), read_gltf(out)
    np.testing.assert_array_equal(b.mesh.texture, a.mesh.texture)
    np.testing.assert_array_equal(b.mesh.positions, a.mesh.positions)
    assert list(b.animations)[:len(a.animations)] == list(a.animations) and len(b.animations) == len(a.animations) + 1


def test_sparse_accessor_written_without_a_byte_offset(tmp_path):
    src = _with_sparse(tmp_path)
    out = _retarget(src, src, tmp_path / "out.glb", tmp_path)
    data = out.read_bytes()
    js = json.loads(data[20:20 + int.from_bytes(data[12:16], "little")])
    sparse = [a for a in js["accessors"] if "sparse" in a]
    assert sparse and all("byteOffset" not in a and "bufferView" not in a for a in sparse)


def test_gltf_output_is_one_json_file_with_a_data_uri(tmp_path):
    src = data_file("gltf/Fox.glb")
    out = _retarget(src, src, tmp_path / "fox.gltf", tmp_path)
    js = json.loads(out.read_text())
    assert len(js["buffers"]) == 1 and js["buffers"][0]["uri"].startswith("data:application/octet-stream;base64,")
    assert len(base64.b64decode(js["buffers"][0]["uri"].split(",", 1)[1])) == js["buffers"][0]["byteLength"]
    assert all("uri" not in im for im in js.get("images", []))


@pytest.mark.parametrize("case", ["Fox.glb", "CesiumMan.glb", "RiggedFigure.glb", "external image", "sparse",
                                  "gltf output"])
def test_outputs_add_no_validator_issue(tmp_path, validate, case):
    if case == "external image":
        src, out = _with_external_image(tmp_path), tmp_path / "o" / "out.glb"
    elif case == "sparse":
        src, out = _with_sparse(tmp_path), tmp_path / "out.glb"
    elif case == "gltf output":
        src, out = data_file("gltf/Fox.glb"), tmp_path / "out.gltf"
    else:
        src, out = data_file(f"gltf/{case}"), tmp_path / "out.glb"
    before = validate(src)
    after = validate(_retarget(src, src, out, tmp_path))
    assert after <= before, f"new validator issues: {sorted(after - before)}"
    assert not after & {"IO_ERROR", "UNSATISFIED_DEPENDENCY"}


@pytest.mark.parametrize("name", ["dog.glb", "human.glb"])
def test_built_in_assets_written_by_write_glb_are_clean(validate, name):
    from morphplayer.resources import asset_path
    p = asset_path(name)
    if not p.is_file():
        pytest.skip(f"built-in asset {p} not found")
    assert validate(p) == set()


def test_transition_glb_validates_clean(tmp_path, validate):
    from morphplayer.core.correspondence import identity_mapping
    from morphplayer.io.bvh import read_bvh
    from morphplayer.io.mapfile import write_mapfile
    walk, run_ = data_file("bvh/02_01.bvh"), data_file("bvh/02_03.bvh")
    mp = tmp_path / "id.json"
    write_mapfile(mp, identity_mapping(read_bvh(walk).skeleton))
    out = tmp_path / "m.glb"
    rc, lines = check_promise(["transition", walk, run_, "--map", mp, "--at", "120:40", "--length", "0.5",
                               "--quiet", "-o", out])
    assert rc == 0, lines
    assert validate(out) == set()
