"""A glTF material's doubleSided flag reaches the SkinnedMesh (the renderer
then draws back faces instead of culling them)."""
import json
import struct

from morphplayer.io.gltf import read_gltf
from tests.conftest import data_file


def _with_double_sided(src, dst, flag):
    b = src.read_bytes()
    n = struct.unpack("<I", b[12:16])[0]
    js = json.loads(b[20:20 + n])
    for m in js["materials"]:
        m["doubleSided"] = flag
    j = json.dumps(js).encode()
    j += b" " * (-len(j) % 4)
    rest = b[20 + n:]
    body = struct.pack("<I", len(j)) + b"JSON" + j + rest
    dst.write_bytes(b[:8] + struct.pack("<I", 12 + len(body)) + body)


def test_double_sided_material(tmp_path):
    src = data_file("gltf/RiggedSimple.glb")
    assert read_gltf(src).mesh.double_sided is False
    for flag in (True, False):
        out = tmp_path / f"ds_{flag}.glb"
        _with_double_sided(src, out, flag)
        assert read_gltf(out).mesh.double_sided is flag
