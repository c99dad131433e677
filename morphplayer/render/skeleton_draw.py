"""Skeletons drawn as octahedral bones and joint spheres (instanced).

Per frame the CPU computes one model matrix per bone (parent joint to child
joint, and joint to each of its End Sites) and per joint (a sphere); the GPU
draws all bones, then all joints, in two instanced calls whatever the number
of skeletons.  End Sites get a bone but no sphere: they are the tips of the
feet, paws and head, not joints.

:func:`lowest_point` is the lowest vertex of that drawing (numpy, the same
matrices and shapes): a figure drawn as a skeleton stands on the ground when
the ground is put there (its End Sites reach the ground, its spheres do not
sink into it).
"""
from __future__ import annotations

import numpy as np
import moderngl

from . import shaders


def octahedron() -> tuple[np.ndarray, np.ndarray]:
    """Unshared-vertex octahedral bone from (0,0,0) to (0,1,0), waist at 0.15:
    positions and flat face normals ``(24, 3)``."""
    w = 0.07
    tip, end = np.array([0, 0, 0.0]), np.array([0, 1, 0.0])
    ring = [np.array([w, 0.15, w]), np.array([w, 0.15, -w]), np.array([-w, 0.15, -w]), np.array([-w, 0.15, w])]
    tris = []
    for i in range(4):
        a, b = ring[i], ring[(i + 1) % 4]
        tris.append((tip, a, b))
        tris.append((end, b, a))
    pos = np.array([v for t in tris for v in t], np.float64)
    nrm = []
    for t in tris:
        n = np.cross(t[1] - t[0], t[2] - t[0])
        n /= np.linalg.norm(n)
        nrm += [n, n, n]
    return pos.astype("f4"), np.array(nrm, "f4")


def icosphere(subdiv: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Unit sphere, unshared vertices with smooth normals ``(V, 3)``."""
    t = (1 + 5 ** 0.5) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
         (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2),
         (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5),
         (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    verts = [np.array(p, float) / np.linalg.norm(p) for p in v]
    for _ in range(subdiv):
        nf, cache = [], {}

        def mid(a, b):
            key = (min(a, b), max(a, b))
            if key not in cache:
                m = verts[a] + verts[b]
                verts.append(m / np.linalg.norm(m))
                cache[key] = len(verts) - 1
            return cache[key]
        for a, b, c in f:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            nf += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        f = nf
    pos = np.array([verts[i] for tri in f for i in tri], "f4")
    return pos, pos.copy()


def bone_matrices(positions: np.ndarray, parents: np.ndarray, thickness: float | None = None,
                  end_positions: np.ndarray | None = None, end_parents: np.ndarray | None = None):
    """Model matrices ``(B, 4, 4)`` mapping the unit bone onto each (parent, child)
    pair of ``positions (N, J, 3)``, then onto each (joint, End Site) pair of
    ``end_positions (N, E, 3)`` / ``end_parents (E,)``; zero-length bones are
    skipped.  ``thickness``: bone width as a fraction of its length (default 1:
    the shape's own proportions), capped so long bones stay slender."""
    pos = np.asarray(positions, np.float64).reshape(-1, np.shape(positions)[-2], 3)
    par = np.asarray(parents)
    child = np.nonzero(par >= 0)[0]
    a = [pos[:, par[child]].reshape(-1, 3)]
    b = [pos[:, child].reshape(-1, 3)]
    if end_positions is not None and len(end_parents):
        ends = np.asarray(end_positions, np.float64).reshape(pos.shape[0], -1, 3)
        a.append(pos[:, np.asarray(end_parents, np.int64)].reshape(-1, 3))
        b.append(ends.reshape(-1, 3))
    a, b = np.concatenate(a), np.concatenate(b)
    d = b - a
    ln = np.linalg.norm(d, axis=1)
    keep = ln > 1e-9 * max(float(ln.max(initial=0.0)), 1e-30)
    a, d, ln = a[keep], d[keep], ln[keep]
    y = d / ln[:, None]
    # Any perpendicular: cross with the world axis least aligned with the bone.
    ref = np.where(np.abs(y[:, 1:2]) < 0.9, np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0]))
    x = np.cross(y, ref)
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    z = np.cross(x, y)
    width = ln if thickness is None else ln * thickness
    m = np.zeros((len(a), 4, 4))
    m[:, :3, 0] = x * width[:, None]
    m[:, :3, 1] = d
    m[:, :3, 2] = z * width[:, None]
    m[:, :3, 3] = a
    m[:, 3, 3] = 1.0
    return m


def joint_matrices(positions: np.ndarray, radius: float) -> np.ndarray:
    """Model matrices ``(N * J, 4, 4)``: the unit sphere scaled to ``radius`` at each joint."""
    pos = np.asarray(positions, np.float64).reshape(-1, 3)
    jm = np.zeros((len(pos), 4, 4))
    jm[:, 0, 0] = jm[:, 1, 1] = jm[:, 2, 2] = radius
    jm[:, :3, 3] = pos
    jm[:, 3, 3] = 1.0
    return jm


def draw_matrices(s) -> tuple:
    """``(bone models, joint models)`` of a :class:`~morphplayer.render.frame.SkeletonDraw`."""
    pos = np.asarray(s.positions, np.float64)
    pos = pos.reshape(-1, pos.shape[-2], 3)
    r = s.radius if s.radius is not None else default_radius(pos, s.parents)
    return bone_matrices(pos, s.parents, end_positions=s.end_positions, end_parents=s.end_parents), \
        joint_matrices(pos, r)


_SHAPE_Y = {}


def _shape_y(name: str) -> np.ndarray:
    """``(V, 4)`` homogeneous vertices of the bone or joint shape (as uploaded, float32)."""
    if name not in _SHAPE_Y:
        p = (octahedron() if name == "bone" else icosphere(1))[0]
        _SHAPE_Y[name] = np.concatenate([p.astype(np.float64), np.ones((len(p), 1))], 1)
    return _SHAPE_Y[name]


def lowest_point(skeletons) -> float:
    """Lowest Y of any vertex drawn for these :class:`SkeletonDraw` s (bones,
    End Site bones, joint spheres), ``inf`` if none: where the ground goes so
    the drawn figure stands on it."""
    low = np.inf
    for s in skeletons:
        bones, joints = draw_matrices(s)
        for name, m in (("bone", bones), ("joint", joints)):
            if len(m):
                low = min(low, float((m[:, 1, :] @ _shape_y(name).T).min()))
    return low


def default_radius(positions: np.ndarray, parents: np.ndarray) -> float:
    """Joint sphere radius: a fraction of the median bone length."""
    pos = np.asarray(positions, np.float64).reshape(-1, np.shape(positions)[-2], 3)[0]
    par = np.asarray(parents)
    ln = np.linalg.norm(pos[1:] - pos[par[1:]], axis=1)
    ln = ln[ln > 0]
    return float(0.12 * np.median(ln)) if len(ln) else 0.01


class SkeletonDrawer:
    """Programs and buffers for drawing :class:`~morphplayer.render.frame.SkeletonDraw` lists."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self.prog = shaders.program(ctx, "solid_vert", "solid_frag")
        self._shapes = {}
        for name, (p, n) in (("bone", octahedron()), ("joint", icosphere(1))):
            self._shapes[name] = dict(pos=ctx.buffer(p.tobytes()), nrm=ctx.buffer(n.tobytes()),
                                      count=len(p), cap=0, inst=None, vao=None)

    def _instances(self, name: str, data: np.ndarray):
        s = self._shapes[name]
        n = len(data)
        if n > s["cap"]:
            if s["vao"] is not None:
                s["vao"].release()
                s["inst"].release()
            cap = max(64, 1 << (n - 1).bit_length())
            s["inst"] = self.ctx.buffer(reserve=cap * 80)
            s["vao"] = self.ctx.vertex_array(self.prog, [
                (s["pos"], "3f", "a_position"), (s["nrm"], "3f", "a_normal"),
                (s["inst"], "16f 4f/i", "a_model", "a_color")])
            s["cap"] = cap
        s["inst"].write(data.tobytes())
        return s

    def draw(self, skeletons, view_proj, eye, key_dir) -> None:
        if not skeletons:
            return
        p = self.prog
        p["u_view_proj"].write(np.ascontiguousarray(view_proj.T, "f4").tobytes())
        p["u_eye"].value = tuple(float(c) for c in eye)
        p["u_key_dir"].value = tuple(float(c) for c in key_dir)
        for xray in (False, True):
            group = [s for s in skeletons if bool(s.xray) == xray]
            if not group:
                continue
            bones, joints = [], []
            for s in group:
                col = np.asarray(s.color, np.float64)
                m, jm = draw_matrices(s)
                bones.append(self._pack(m, col))
                jcol = np.concatenate([np.clip(col[:3] * 1.25 + 0.1, 0, 1), col[3:]])
                if s.highlight is not None:  # per joint: those a limit holds in their own colour
                    hl = np.resize(np.asarray(s.highlight, bool), len(jm))
                    jcol = np.where(hl[:, None], np.asarray(s.highlight_color, np.float64)[:4], jcol)
                joints.append(self._pack(jm, jcol))
            if xray:
                self.ctx.disable(moderngl.DEPTH_TEST)
            for name, data in (("bone", np.concatenate(bones)), ("joint", np.concatenate(joints))):
                if len(data):
                    s = self._instances(name, data)
                    s["vao"].render(moderngl.TRIANGLES, vertices=s["count"], instances=len(data))
            if xray:
                self.ctx.enable(moderngl.DEPTH_TEST)

    @staticmethod
    def _pack(models: np.ndarray, color: np.ndarray) -> np.ndarray:
        """(B,4,4) row-major models + RGBA (one, or ``(B, 4)`` per instance) ->
        (B, 20) float32 rows: the model column-major (transposed once, here at
        the GPU boundary) then colour."""
        out = np.empty((len(models), 20), "f4")
        out[:, :16] = np.swapaxes(models, 1, 2).reshape(-1, 16)
        if color.ndim == 2:
            out[:, 16:] = color
        else:
            out[:, 16:] = color[:4] if color.size >= 4 else np.append(color[:3], 1.0)
        return out

    def release(self) -> None:
        for s in self._shapes.values():
            for k in ("vao", "inst", "pos", "nrm"):
                if s[k] is not None:
                    s[k].release()
        self.prog.release()
