"""Hypothesis strategies for the four input formats: BVH, glTF, map, scene.

Each strategy builds a *plausible* document (so the search reaches deep into
the readers) and then may damage it the ways the corpus did: extreme or
non-finite numbers, odd names, wrong types in JSON, truncation, inserted or
flipped bytes, BOMs and line-end styles.  ``(name, bytes)`` pairs come out,
``name`` carrying the file suffix the reader dispatches on.
"""
from __future__ import annotations

import json

import numpy as np
from hypothesis import strategies as st

from tests.fuzz.cases import POS, ROT

# Numbers the corpus used: ordinary ones and the edges of float64.
EDGE_FLOATS = [0.0, -0.0, 1e-308, 5e-324, 1e12, -1e12, 1e13, 1e308, -1e308, float("inf"), float("nan")]
numbers = st.one_of(st.floats(-1e3, 1e3, allow_nan=False), st.sampled_from(EDGE_FLOATS),
                    st.integers(-2 ** 63, 2 ** 63))
names = st.one_of(st.from_regex(r"[A-Za-z][A-Za-z0-9_:.]{0,12}", fullmatch=True),
                  st.text(min_size=1, max_size=20).filter(lambda s: s.strip() and "{" not in s and "}" not in s),
                  st.sampled_from(["x" * 5000, "Left Arm", "Ünïcödé", "End", "ROOT", "JOINT"]))


def _fmt(v) -> str:
    return repr(float(v)) if isinstance(v, float) else str(v)


@st.composite
def bvh_source(draw) -> str:
    """Structurally valid-looking BVH text (may still be invalid in its values)."""
    J = draw(st.integers(1, 12))
    parents = [-1] + [draw(st.integers(0, j - 1)) for j in range(1, J)]
    jn = draw(st.lists(names, min_size=J, max_size=J))
    chan_sets = [POS + " " + ROT, ROT, "Xrotation", "Yposition Zrotation", "", ROT + " " + POS]
    chans = [draw(st.sampled_from(chan_sets)) for _ in range(J)]
    kids = [[k for k in range(J) if parents[k] == j] for j in range(J)]
    out = ["HIERARCHY"]

    def emit(j, d):
        ind = "  " * d
        off = [draw(numbers) if draw(st.booleans()) and draw(st.integers(0, 9)) == 0 else draw(
            st.floats(-50, 50, allow_nan=False)) for _ in range(3)]
        c = chans[j].split()
        out.extend([f"{ind}{'ROOT' if j == 0 else 'JOINT'} {jn[j]}", f"{ind}{{",
                    f"{ind}  OFFSET {' '.join(_fmt(v) for v in off)}", f"{ind}  CHANNELS {len(c)} {' '.join(c)}"])
        for k in kids[j]:
            emit(k, d + 1)
        if not kids[j]:
            out.extend([f"{ind}  End Site", f"{ind}  {{", f"{ind}    OFFSET 0 1 0", f"{ind}  }}"])
        out.append(f"{ind}}}")

    emit(0, 0)
    ncols = sum(len(c.split()) for c in chans)
    F = draw(st.integers(0, 6))
    declared = draw(st.one_of(st.just(F), st.integers(-2, 10), st.sampled_from(["x", "1e9", "999999999999"])))
    ft = draw(st.one_of(st.just(1 / 30), st.sampled_from([0, -1, "nan", "1e-300", "abc"])))
    out += ["MOTION", f"Frames: {declared}", f"Frame Time: {ft}"]
    for _ in range(F):
        row = [draw(st.floats(-180, 180, allow_nan=False)) if draw(st.integers(0, 19)) else draw(numbers)
               for _ in range(ncols + draw(st.sampled_from([0, 0, 0, -1, 1])))]
        out.append(" ".join(_fmt(v) for v in row))
    return "\n".join(out) + "\n"


@st.composite
def damaged(draw, data: bytes) -> bytes:
    """``data`` with up to three of: truncation, inserted/flipped bytes, BOM, line ends."""
    for _ in range(draw(st.integers(0, 3))):
        op = draw(st.sampled_from(["cut", "insert", "flip", "bom", "crlf", "cr", "nul"]))
        if not data:
            break
        i = draw(st.integers(0, len(data) - 1))
        if op == "cut":
            data = data[:i]
        elif op == "insert":
            data = data[:i] + draw(st.binary(min_size=1, max_size=8)) + data[i:]
        elif op == "flip":
            data = data[:i] + bytes([data[i] ^ (1 << draw(st.integers(0, 7)))]) + data[i + 1:]
        elif op == "bom":
            data = b"\xef\xbb\xbf" + data
        elif op == "crlf":
            data = data.replace(b"\n", b"\r\n")
        elif op == "cr":
            data = data.replace(b"\n", b"\r")
        else:
            data = data[:i] + b"\x00" + data[i:]
    return data


@st.composite
def bvh_files(draw):
    text = draw(bvh_source())
    return "f.bvh", draw(damaged(text.encode("utf-8")))


json_leaf = st.one_of(st.none(), st.booleans(), numbers.filter(lambda v: v == v and abs(v) != float("inf")),
                      st.text(max_size=12), st.sampled_from(["", "data:", "../x.bin", "/etc/passwd", "a\x00b"]))
json_values = st.recursive(json_leaf, lambda kids: st.one_of(st.lists(kids, max_size=4),
                                                           st.dictionaries(st.text(max_size=8), kids, max_size=4)),
                           max_leaves=12)


@st.composite
def mutated_json(draw, doc):
    """``doc`` (a JSON value) with 1..4 members replaced, removed or added at random paths."""
    doc = json.loads(json.dumps(doc))
    for _ in range(draw(st.integers(1, 4))):
        node, key = doc, None
        for _ in range(draw(st.integers(0, 6))):
            if isinstance(node, dict) and node:
                k = draw(st.sampled_from(sorted(node)))
            elif isinstance(node, list) and node:
                k = draw(st.integers(0, len(node) - 1))
            else:
                break
            if not isinstance(node[k], (dict, list)):
                key = k
                break
            node, key = node[k], None
            key = k
            if draw(st.booleans()):
                break
        op = draw(st.sampled_from(["set", "del", "add"]))
        if isinstance(node, (dict, list)) and node:
            if key is None or (isinstance(node, dict) and key not in node) or (
                    isinstance(node, list) and not (isinstance(key, int) and key < len(node))):
                key = draw(st.sampled_from(sorted(node) if isinstance(node, dict) else list(range(len(node)))))
            if op == "del":
                del node[key]
            elif op == "add" and isinstance(node, dict):
                node[draw(st.text(max_size=10))] = draw(json_values)
            else:
                node[key] = draw(json_values)
    return doc


def _rig_doc():
    """A small valid skinned, animated glTF (tests/io/test_gltf.py's Rig) as (json, blob)."""
    from scipy.spatial.transform import Rotation

    from tests.io.test_gltf import Rig
    r = Rig()
    r.animate(1, "rotation", [0.0, 0.5, 1.0], Rotation.from_euler("x", [[0], [30], [60]], degrees=True).as_quat())
    r.g.buffers = []
    import pygltflib as gl
    r.g.buffers = [gl.Buffer(byteLength=len(r.blob))]
    return json.loads(r.g.to_json()), bytes(r.blob)


_RIG = None


def glb_bytes(js: dict, blob: bytes) -> bytes:
    j = json.dumps(js).encode()
    j += b" " * (-len(j) % 4)
    b = blob + b"\0" * (-len(blob) % 4)
    body = (len(j).to_bytes(4, "little") + b"JSON" + j + len(b).to_bytes(4, "little") + b"BIN\0" + b)
    return b"glTF" + (2).to_bytes(4, "little") + (12 + len(body)).to_bytes(4, "little") + body


@st.composite
def gltf_files(draw):
    """A GLB built from the rig with a mutated JSON chunk and possibly damaged bytes."""
    global _RIG
    if _RIG is None:
        _RIG = _rig_doc()
    js, blob = _RIG
    js = draw(mutated_json(js)) if draw(st.integers(0, 4)) else js
    if not isinstance(js, dict):
        js = {"asset": {"version": "2.0"}}
    data = glb_bytes(js, blob)
    if draw(st.integers(0, 3)) == 0:
        data = draw(damaged(data))
    return "f.glb", data


@st.composite
def map_files(draw, joint_names=("Hips", "J1")):
    pairs = [[draw(st.sampled_from(list(joint_names) + ["nope"])), draw(st.sampled_from(list(joint_names)))]
             for _ in range(draw(st.integers(0, 4)))]
    doc = {"source": "a.bvh", "target": "b.bvh", "pairs": pairs}
    if draw(st.booleans()):
        doc["twist"] = {joint_names[0]: draw(numbers.filter(lambda v: v == v and abs(v) != float("inf")))}
    if draw(st.booleans()):
        doc = draw(mutated_json(doc))
    data = json.dumps(doc).encode()
    if draw(st.integers(0, 3)) == 0:
        data = draw(damaged(data))
    return "f.json", data


@st.composite
def scene_files(draw, motion="ok.bvh"):
    doc = {"version": 1, "a": {"motion": motion, "loop": draw(st.booleans())},
           "transition": {"at": draw(st.sampled_from(["auto", "0:0", [0, 1], "x"])),
                          "length": draw(st.sampled_from([0.5, 0, -1, 1e308]))},
           "camera": {"yaw": draw(st.floats(-360, 360)), "pitch": 10, "fov": 35}}
    if draw(st.booleans()):
        doc["b"] = {"motion": motion}
        doc["map"] = "m.json"
    if draw(st.booleans()):
        doc = draw(mutated_json(doc))
    data = json.dumps(doc).encode()
    if draw(st.integers(0, 3)) == 0:
        data = draw(damaged(data))
    return "f.scene.json", data
