"""glTF container access for :mod:`morphplayer.io.gltf` (internal).

``open_gltf(path) -> GltfFile``: the GLB header and chunks (or the ``.gltf``
JSON), every buffer, bufferView, accessor (strides, normalisation, sparse) and
image read with bounds checks; any failure raises
:class:`~morphplayer.errors.InputError` naming the file.
"""
from __future__ import annotations

import base64
import binascii
import io
import json
import struct
from pathlib import Path

import numpy as np

from ..errors import InputError, safe_child_path
from .readfile import MAX_ASSET_BYTES, read_input

# ----------------------------------------------------------------- constants
_GLB_MAGIC = b"glTF"
_CHUNK_JSON = 0x4E4F534A
_CHUNK_BIN = 0x004E4942
_COMP_DTYPE = {5120: np.dtype("i1"), 5121: np.dtype("u1"), 5122: np.dtype("<i2"),
               5123: np.dtype("<u2"), 5125: np.dtype("<u4"), 5126: np.dtype("<f4")}
_NORM_DIV = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0}
_NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
# Required extensions we can honour: quantized attributes are read through the
# generic accessor path; Draco through :mod:`.gltf_draco` (which says what to
# install when DracoPy is missing); the material ones only change shading we
# do not do.
_SUPPORTED_REQUIRED = {"KHR_mesh_quantization", "KHR_draco_mesh_compression", "KHR_materials_unlit",
                       "KHR_materials_emissive_strength", "KHR_materials_ior",
                       "KHR_materials_specular"}


class GltfWarning(UserWarning):
    """Something in a glTF file that we load approximately or repair (named in the text)."""


# ------------------------------------------------------------ file container
class GltfFile:
    """The parsed JSON plus its binary buffers, with checked access."""

    def __init__(self, path: Path, js: dict, bin_chunk: bytes | None):
        self.path = path
        self.folder = path.parent
        self.js = js
        self.bin_chunk = bin_chunk
        self._buffers: dict = {}
        self._acc_cache: dict = {}

    def fail(self, msg: str):
        raise InputError(self.path, msg)

    def array(self, key: str) -> list:
        v = self.js.get(key, [])
        if not isinstance(v, list):
            self.fail(f"'{key}' is not an array")
        return v

    def item(self, key: str, i, where: str) -> dict:
        arr = self.array(key)
        if not isinstance(i, int) or isinstance(i, bool) or not 0 <= i < len(arr):
            self.fail(f"{where}: {key} index {i!r} out of range (file has {len(arr)})")
        d = arr[i]
        if not isinstance(d, dict):
            self.fail(f"{key}[{i}] is not an object")
        return d

    def uri_bytes(self, uri, where: str) -> bytes:
        if not isinstance(uri, str):
            self.fail(f"{where}: uri is not a string")
        if uri.startswith("data:"):
            head, sep, data = uri.partition(",")
            if not sep or not head.endswith(";base64"):
                self.fail(f"{where}: only base64 data: URIs are supported")
            try:
                return base64.b64decode(data, validate=True)
            except (binascii.Error, ValueError):
                self.fail(f"{where}: data: URI is not valid base64")
        from urllib.parse import unquote
        p = safe_child_path(self.folder, unquote(uri), self.path)
        return read_input(p, MAX_ASSET_BYTES, "glTF buffer or image", owner=self.path, label=f"{where}: ")

    def buffer(self, i: int, where: str) -> bytes:
        if i in self._buffers:
            return self._buffers[i]
        b = self.item("buffers", i, where)
        n = b.get("byteLength")
        if not isinstance(n, int) or n < 0:
            self.fail(f"buffers[{i}]: byteLength missing or invalid")
        if "uri" in b:
            data = self.uri_bytes(b["uri"], f"buffers[{i}]")
        elif i == 0 and self.bin_chunk is not None:
            data = self.bin_chunk
        else:
            self.fail(f"buffers[{i}] has no uri and there is no GLB binary chunk for it")
        if len(data) < n:
            self.fail(f"buffers[{i}] is truncated: {len(data)} bytes, byteLength says {n}")
        self._buffers[i] = data
        return data

    def view_bytes(self, vi: int, where: str):
        """``(memoryview of the bufferView, byteStride or None)``."""
        bv = self.item("bufferViews", vi, where)
        off = bv.get("byteOffset", 0)
        n = bv.get("byteLength")
        if not isinstance(off, int) or off < 0 or not isinstance(n, int) or n < 0:
            self.fail(f"bufferViews[{vi}]: byteOffset/byteLength invalid")
        data = self.buffer(bv.get("buffer"), f"bufferViews[{vi}]")
        if off + n > len(data):
            self.fail(f"bufferViews[{vi}] (bytes {off}..{off + n}) runs past the end of "
                      f"buffers[{bv.get('buffer')}] ({len(data)} bytes)")
        stride = bv.get("byteStride")
        if stride is not None and (not isinstance(stride, int) or not 4 <= stride <= 252):
            self.fail(f"bufferViews[{vi}]: byteStride {stride!r} invalid")
        return memoryview(data)[off:off + n], stride

    def _strided(self, vi, byte_offset, count, ncomp, dtype, where):
        view, stride = self.view_bytes(vi, where)
        esize = ncomp * dtype.itemsize
        if stride is not None and stride < esize:
            # Elements would overlap: the spec requires byteStride >= the element size.
            self.fail(f"{where}: bufferViews[{vi}].byteStride {stride} is smaller than its {esize}-byte element")
        stride = stride or esize
        if not isinstance(byte_offset, int) or byte_offset < 0:
            self.fail(f"{where}: byteOffset {byte_offset!r} invalid")
        need = byte_offset + stride * (count - 1) + esize if count else 0
        if need > len(view):
            self.fail(f"{where}: {count} elements need {need} bytes but bufferViews[{vi}] "
                      f"holds {len(view)} (accessor out of bounds)")
        if count == 0:
            return np.zeros((0, ncomp), dtype)
        arr = np.ndarray((count, ncomp), dtype=dtype, buffer=view, offset=byte_offset,
                         strides=(stride, dtype.itemsize))
        return arr.copy()

    def accessor(self, i, where: str, types=None, integer: bool = False,
                 finite: bool = True) -> np.ndarray:
        """Accessor ``i`` as ``(count, ncomp)``: float64 (normalised ints scaled
        to 0..1 / -1..1), or int64 when ``integer`` (indices, joints).
        ``finite=False`` lets NaN/inf through (skin weights, which the mesh
        reader repairs) instead of refusing the file."""
        key = (i, integer, finite)
        if key in self._acc_cache:
            return self._acc_cache[key]
        a = self.item("accessors", i, where)
        where = f"{where} (accessors[{i}])"
        ctype, typ, count = a.get("componentType"), a.get("type"), a.get("count")
        if ctype not in _COMP_DTYPE:
            self.fail(f"{where}: componentType {ctype!r} invalid")
        if typ not in _NCOMP:
            self.fail(f"{where}: type {typ!r} invalid")
        if types is not None and typ not in types:
            self.fail(f"{where}: type {typ} where {'/'.join(types)} is required")
        if not isinstance(count, int) or count < 1:
            self.fail(f"{where}: count {count!r} invalid")
        if typ.startswith("MAT") and ctype != 5126:
            self.fail(f"{where}: non-float matrices are not supported")
        ncomp, dtype = _NCOMP[typ], _COMP_DTYPE[ctype]
        if "bufferView" in a:
            raw = self._strided(a["bufferView"], a.get("byteOffset", 0), count, ncomp, dtype, where)
        else:
            raw = np.zeros((count, ncomp), dtype)
        sp = a.get("sparse")
        if sp is not None:
            raw = self._apply_sparse(raw, sp, ncomp, dtype, where)
        if integer:
            if ctype == 5126 or a.get("normalized"):
                self.fail(f"{where}: integer data required, found {'normalized ' if a.get('normalized') else ''}{dtype}")
            out = raw.astype(np.int64)
        elif ctype == 5126:
            out = raw.astype(np.float64)
            if finite and not np.all(np.isfinite(out)):
                bad = int(np.nonzero(~np.isfinite(out).all(axis=1))[0][0])
                self.fail(f"{where}: element {bad} holds NaN or infinity")
        elif a.get("normalized"):
            out = np.maximum(raw.astype(np.float64) / _NORM_DIV[ctype], -1.0)
        else:
            out = raw.astype(np.float64)
        self._acc_cache[key] = out
        return out

    def _apply_sparse(self, raw, sp, ncomp, dtype, where):
        n = sp.get("count") if isinstance(sp, dict) else None
        if not isinstance(n, int) or n < 1 or n > raw.shape[0]:
            self.fail(f"{where}: sparse count {n!r} invalid")
        ind, val = sp.get("indices"), sp.get("values")
        if not isinstance(ind, dict) or not isinstance(val, dict):
            self.fail(f"{where}: sparse indices/values missing")
        ict = ind.get("componentType")
        if ict not in (5121, 5123, 5125):
            self.fail(f"{where}: sparse index componentType {ict!r} invalid")
        idx = self._strided(ind.get("bufferView"), ind.get("byteOffset", 0), n, 1,
                            _COMP_DTYPE[ict], where + " sparse indices")[:, 0].astype(np.int64)
        if np.any(idx >= raw.shape[0]):
            self.fail(f"{where}: sparse index {int(idx.max())} >= count {raw.shape[0]}")
        vals = self._strided(val.get("bufferView"), val.get("byteOffset", 0), n, ncomp, dtype,
                             where + " sparse values")
        raw = raw.copy()
        raw[idx] = vals
        return raw

    def image(self, i, where: str) -> np.ndarray | None:
        """Image ``i`` decoded with Pillow to ``(H, W, 4)`` uint8 (row 0 = top)."""
        im = self.item("images", i, where)
        if "bufferView" in im:
            view, _ = self.view_bytes(im["bufferView"], f"images[{i}]")
            data = bytes(view)
        elif "uri" in im:
            data = self.uri_bytes(im["uri"], f"images[{i}]")
        else:
            self.fail(f"images[{i}] has neither uri nor bufferView")
        from PIL import Image, UnidentifiedImageError
        try:
            with Image.open(io.BytesIO(data)) as img:
                return np.asarray(img.convert("RGBA"), dtype=np.uint8).copy()
        except (UnidentifiedImageError, OSError, ValueError, Image.DecompressionBombError) as e:
            self.fail(f"images[{i}] cannot be decoded: {e}")


def open_gltf(path: Path) -> GltfFile:
    data = read_input(path, MAX_ASSET_BYTES, "glTF file")
    bin_chunk = None
    if data[:4] == _GLB_MAGIC:
        if len(data) < 20:
            raise InputError(path, f"truncated GLB: {len(data)} bytes, header needs 20")
        _, version, length = struct.unpack_from("<4sII", data, 0)
        if version != 2:
            raise InputError(path, f"GLB version {version}; only glTF 2.0 is supported")
        if length > len(data):
            raise InputError(path, f"truncated GLB: header says {length} bytes, file has {len(data)}")
        pos, chunks = 12, []
        while pos < length:
            if pos + 8 > length:
                raise InputError(path, f"truncated GLB: chunk header at byte {pos}")
            clen, ctype = struct.unpack_from("<II", data, pos)
            if pos + 8 + clen > length:
                raise InputError(path, f"truncated GLB: chunk at byte {pos} needs {clen} bytes, "
                                       f"{length - pos - 8} left")
            chunks.append((ctype, data[pos + 8:pos + 8 + clen]))
            pos += 8 + ((clen + 3) & ~3)
        if not chunks or chunks[0][0] != _CHUNK_JSON:
            raise InputError(path, "GLB does not start with a JSON chunk")
        text = chunks[0][1]
        if len(chunks) > 1 and chunks[1][0] == _CHUNK_BIN:
            bin_chunk = chunks[1][1]
    else:
        text = data
    try:
        js = json.loads(text.decode("utf-8").rstrip("\x00 "))
    except UnicodeDecodeError:
        raise InputError(path, "not glTF: neither a GLB nor UTF-8 JSON") from None
    except RecursionError:
        raise InputError(path, "invalid JSON: nested too deeply") from None
    except json.JSONDecodeError as e:
        raise InputError(path, f"invalid JSON: {e.msg} (column {e.colno})",
                         None if bin_chunk is not None or data[:4] == _GLB_MAGIC else e.lineno) from None
    if not isinstance(js, dict) or not isinstance(js.get("asset"), dict):
        raise InputError(path, "not glTF: JSON has no 'asset' object")
    ver = str(js["asset"].get("version", ""))
    if not ver.startswith("2"):
        raise InputError(path, f"glTF version {ver or '(none)'}; only 2.x is supported")
    req = js.get("extensionsRequired", [])
    if not isinstance(req, list) or not all(isinstance(e, str) for e in req):
        # A bare string would otherwise be skipped, and a required extension ignored.
        raise InputError(path, f"'extensionsRequired' must be an array of names, found {json.dumps(req)[:60]}")
    missing = [e for e in req if e not in _SUPPORTED_REQUIRED]
    if missing:
        raise InputError(path, f"requires unsupported extension(s) {', '.join(map(str, missing))}")
    return GltfFile(path, js, bin_chunk)


def num_list(doc, v, n, where):
    """JSON array of ``n`` finite numbers -> float64 array (InputError otherwise)."""
    if not isinstance(v, list) or len(v) != n or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
        doc.fail(f"{where}: expected {n} numbers")
    a = np.asarray(v, dtype=np.float64)
    if not np.all(np.isfinite(a)):
        doc.fail(f"{where}: holds NaN or infinity")
    return a
