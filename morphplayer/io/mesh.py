"""Static (unskinned) meshes: OBJ, PLY, STL, OFF, GLB/glTF/VRM without skin, via trimesh.

``read_static_mesh(path) -> StaticMesh``.  A file holding a scene of several
meshes gives one mesh: trimesh concatenates them with their node transforms
applied.  Referenced files (OBJ ``mtllib`` and textures, glTF buffers) are
read only from inside the file's folder, as for our own glTF reader
(:func:`morphplayer.errors.safe_child_path`).  Failures raise
:class:`~morphplayer.errors.InputError` naming the file.

trimesh is imported inside the function: it takes ~0.4 s to import and the
glTF reader (which builds ``StaticMesh`` objects itself) should not pay that.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError, safe_child_path
from .readfile import MAX_ASSET_BYTES, read_input

__all__ = ["StaticMesh", "read_static_mesh", "STATIC_SUFFIXES"]

STATIC_SUFFIXES = (".obj", ".ply", ".stl", ".off", ".glb", ".gltf", ".vrm")
# trimesh's parser for each suffix that is not its own name (a VRM avatar is a GLB).
_TRIMESH_TYPE = {".vrm": "glb"}


@dataclass(eq=False)
class StaticMesh:
    """A triangle mesh that does not deform.

    - ``positions (V, 3)`` float32, in the file's units and space (Y up for glTF);
    - ``triangles (T, 3)`` int32, counter-clockwise front faces;
    - ``normals (V, 3)`` float32 unit vertex normals, or None;
    - ``color (4,)`` float RGBA in 0..1 (the material's base colour, else grey);
    - ``vertex_colors (V, 4)`` float32 RGBA in 0..1, or None;
    - ``name``.
    """
    positions: np.ndarray
    triangles: np.ndarray
    normals: np.ndarray | None = None
    color: np.ndarray = None
    vertex_colors: np.ndarray | None = None
    name: str = ""

    def __post_init__(self):
        if self.color is None:
            self.color = np.array([0.8, 0.8, 0.8, 1.0])
        self.color = np.asarray(self.color, dtype=np.float64).reshape(4)

    @property
    def num_vertices(self) -> int:
        return int(self.positions.shape[0])

    def size(self) -> float:
        """Largest extent of the bounding box."""
        p = np.asarray(self.positions, np.float64)
        return float((p.max(0) - p.min(0)).max()) if p.size else 0.0


def _safe_resolver(path: Path):
    """A trimesh resolver that refuses ``../`` and absolute references."""
    import trimesh.resolvers

    class _Resolver(trimesh.resolvers.Resolver):
        def __init__(self):
            self.parent = path.parent

        def get(self, name):
            try:
                p = safe_child_path(self.parent, str(name).strip(), path)
            except InputError as e:
                # trimesh swallows resolver errors (it logs and loads without
                # the material); remember the refusal and raise it afterwards.
                refused.append(e)
                raise
            return read_input(p, MAX_ASSET_BYTES, "referenced file", owner=path,
                              label=f"referenced file {str(name)!r}: ")

        def keys(self):
            return iter(())

        def namespaced(self, namespace):
            sub = safe_child_path(self.parent, str(namespace), path)
            r = _Resolver()
            r.parent = sub
            return r

        def write(self, name, data):
            raise InputError(path, "refusing to write while reading a mesh")

    refused: list = []
    return _Resolver(), refused


def _color_of(mesh) -> tuple[np.ndarray, np.ndarray | None]:
    """``(color (4,), vertex_colors (V,4) | None)`` from a trimesh visual."""
    color = np.array([0.8, 0.8, 0.8, 1.0])
    vcol = None
    vis = getattr(mesh, "visual", None)
    kind = getattr(vis, "kind", None)
    try:
        if kind == "vertex":
            vcol = np.asarray(vis.vertex_colors, np.float32) / 255.0
        elif kind == "face":
            vcol = np.asarray(vis.face_colors, np.float32) / 255.0  # converted below
            vcol = None if vcol.shape[0] != len(mesh.faces) else vcol
            if vcol is not None:
                color = vcol.mean(axis=0).astype(np.float64)
                vcol = None
        elif kind == "texture":
            mat = getattr(vis, "material", None)
            main = getattr(mat, "main_color", None)
            if main is not None:
                color = np.asarray(main, np.float64) / 255.0
    except (AttributeError, ValueError, TypeError):
        pass  # a colour is cosmetic: keep grey rather than fail the load
    return color, vcol


def read_static_mesh(path) -> StaticMesh:
    """Load an OBJ/PLY/STL/OFF/GLB/glTF file as one :class:`StaticMesh`.

    Raises InputError for a missing, unreadable, malformed or empty file.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in STATIC_SUFFIXES:
        raise InputError(path, f"unknown mesh type {suffix or '(none)'}; expected "
                               + ", ".join(STATIC_SUFFIXES))
    data = read_input(path, MAX_ASSET_BYTES, "mesh file")
    if not data:
        raise InputError(path, "file is empty")
    import io
    import trimesh
    resolver, refused = _safe_resolver(path)
    try:
        loaded = trimesh.load(io.BytesIO(data), file_type=_TRIMESH_TYPE.get(suffix, suffix[1:]), resolver=resolver,
                              force="mesh", process=False)
    except InputError:
        raise
    except Exception as e:  # trimesh raises anything from its many parsers
        if refused:
            raise refused[0] from None
        raise InputError(path, f"cannot parse {suffix[1:].upper()}: {type(e).__name__}: {e}") from None
    if refused:
        raise refused[0]
    if isinstance(loaded, list):
        loaded = trimesh.util.concatenate(loaded) if loaded else None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise InputError(path, "no triangles in file")
    v = np.asarray(loaded.vertices, np.float64)
    f = np.asarray(loaded.faces, np.int64)
    if not np.all(np.isfinite(v)):
        raise InputError(path, "vertex positions hold NaN or infinity")
    if f.min() < 0 or f.max() >= len(v):
        raise InputError(path, "face refers to a vertex that does not exist")
    try:
        n = np.asarray(loaded.vertex_normals, np.float32)
        n = n if n.shape == v.shape and np.all(np.isfinite(n)) else None
    except Exception:
        n = None
    color, vcol = _color_of(loaded)
    if vcol is not None and vcol.shape[0] != len(v):
        vcol = None
    return StaticMesh(v.astype(np.float32), f.astype(np.int32), n, color,
                      None if vcol is None else vcol.astype(np.float32), path.stem)
