"""KHR_draco_mesh_compression: Draco-compressed primitives, decoded with DracoPy (internal).

``draco_primitive(doc, prim, where) -> (attributes, triangles) | None``.  A
compressed primitive keeps its ``attributes`` accessors (count, type,
``normalized``) but their data lives in one Draco stream (the extension's
``bufferView``); the extension's own ``attributes`` map names the Draco
attribute (by unique id) holding each glTF attribute, skinning's
``JOINTS_n``/``WEIGHTS_n`` included.  Positions come back dequantised by
Draco itself; integer data is normalised here as the accessor says.

DracoPy (Google's Draco decoder, wrapped) is an optional dependency (the
``draco`` extra): a file that *requires* the extension without it installed
is refused with one line saying what to install; a file that only *uses* it
falls back to the uncompressed accessors it must then also carry.
"""
from __future__ import annotations

import numpy as np

EXT = "KHR_draco_mesh_compression"
_NORM_DIV = {np.dtype("i1"): 127.0, np.dtype("u1"): 255.0, np.dtype("i2"): 32767.0, np.dtype("u2"): 65535.0}


def _decoder(doc):
    try:
        import DracoPy
    except ImportError:
        if EXT in (doc.js.get("extensionsRequired") or []):
            doc.fail(f"its meshes are Draco-compressed ({EXT}); install DracoPy to read them "
                     "(pip install DracoPy, or pip install 'morphplayer[draco]')")
        return None
    return DracoPy


def draco_primitive(doc, prim, where):
    """Decoded ``({glTF attribute name: (V, C) array}, triangles (T, 3) int64)``
    of a Draco-compressed primitive, or None when it is not compressed (or
    DracoPy is missing and the file carries uncompressed data too).

    Float attributes are float64 (NaN allowed: the caller checks what must be
    finite); integer ones stay integers unless the accessor is ``normalized``,
    when they are scaled to 0..1 / -1..1 like any accessor."""
    ext = (prim.get("extensions") or {}).get(EXT)
    if ext is None:
        return None
    where = f"{where} {EXT}"
    if not isinstance(ext, dict) or not isinstance(ext.get("attributes"), dict):
        doc.fail(f"{where}: the extension has no attributes map")
    dp = _decoder(doc)
    if dp is None:
        return None
    view, _ = doc.view_bytes(ext.get("bufferView"), where)
    try:
        mesh = dp.decode(bytes(view))
    except Exception as e:  # DracoPy raises its own and ValueError/RuntimeError
        doc.fail(f"{where}: Draco data cannot be decoded ({type(e).__name__}: {e})")
    faces = getattr(mesh, "faces", None)
    if faces is None or np.size(faces) == 0:
        doc.fail(f"{where}: Draco data is a point cloud, not a triangle mesh")
    tris = np.asarray(faces, np.int64).reshape(-1, 3)
    gl_attrs = prim.get("attributes") or {}
    out = {}
    V = None
    for name, uid in ext["attributes"].items():
        if not isinstance(uid, int) or isinstance(uid, bool):
            doc.fail(f"{where}: attribute {name} id {uid!r} is not an integer")
        att = mesh.get_attribute_by_unique_id(uid)
        if att is None or att.get("data") is None:
            doc.fail(f"{where}: attribute {name} (Draco id {uid}) is not in the Draco data")
        data = np.asarray(att["data"])
        data = data.reshape(data.shape[0], -1)
        if V is None:
            V = data.shape[0]
        elif data.shape[0] != V:
            doc.fail(f"{where}: attribute {name} has {data.shape[0]} values, others {V}")
        acc = doc.item("accessors", gl_attrs[name], where) if name in gl_attrs else {}
        if data.dtype.kind == "f":
            data = data.astype(np.float64)
        elif acc.get("normalized") and data.dtype in _NORM_DIV:
            data = np.maximum(data.astype(np.float64) / _NORM_DIV[data.dtype], -1.0)
        else:
            data = data.astype(np.int64) if name.startswith("JOINTS_") else data.astype(np.float64)
        out[name] = data
    if "POSITION" not in out:
        doc.fail(f"{where}: no POSITION in the Draco data")
    if tris.size and (tris.min() < 0 or tris.max() >= V):
        doc.fail(f"{where}: Draco face refers to vertex {int(tris.max())} of {V}")
    return out, tris
