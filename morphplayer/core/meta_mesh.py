"""The surface meta-mesh: one mesh that morphs from A's shape into B's.

Its vertices are the union of A's and B's (A's first).  Each carries two rest
positions, two normals and two sets of 4 skin influences: side 0 on A's
mesh joints (A's bind space), side 1 on B's.  A vertex of A has its own data
on side 0 and its partner's on B (:mod:`.surface_map`: barycentric on a
triangle of B) on side 1; a vertex of B the other way round.  Triangles are
A's, then B's (indices shifted by ``VA``), each mesh's material runs kept.

At morph weight ``w`` with A's skinning matrices ``SA`` and B's ``SB`` (both
riding the one meta-skeleton pose, :class:`~.morph.MorphRig`):

    p = (1 - w) * LBS(SA, p0, j0, w0) + w * LBS(SB, p1, j1, w1)
    n = (1 - w) * unit(cof(SA-blend) n0) + w * unit(cof(SB-blend) n1)

i.e. linear blend skinning with the union of both influence sets, A's
weighted by ``1 - w`` and B's by ``w``, each applied to its own side's rest
position.  At ``w = 0`` this is A's own skinning exactly, at ``w = 1`` B's.

Appearance: A's triangles carry A's material, B's B's.  A's surface fades
out (dither visibility ``1 - w``) while B's fades in (``w``, complementary
dither), as the dissolve does, but now both surfaces lie on one morphing
shape; and each surface's albedo slides towards the *other* side's albedo
at its partner point (``other_color``, linear RGB sampled once from the
partner's material and texture) by ``w`` for A's and ``1 - w`` for B's, so
the two dithered surfaces show the same colour and the dither does not
read as a pattern.  :func:`skin_meta_mesh` is the numpy twin of
``shaders/surface_vert.glsl``.

Partner data (each vertex's other-side rest position, normal and weights)
is smoothed over the vertex's own mesh by :data:`SMOOTHING` rounds of
Taubin's lambda/mu smoothing (no shrinking): a radial projection folds where
the other surface is concave (an armpit, a hip) and across region borders,
and a fold is a triangle that flips on its way; the smoothing halves the
flips along the built-in morph (benchmarks and tests measure them).  Given
meta poses (``build_meta_mesh(..., pose=...)``, as :mod:`.surface_morph`
does), the folds left are then untangled locally (:mod:`.surface_untangle`:
partner positions and skin weights) and a partner normal that strays more than 45 degrees from the partner
surface itself (the own mesh's triangles on the partner positions) is
replaced by that surface's: the other mesh's normals at the partner points
disagree with it wherever the field folds or shears, and a blended normal
against its own face reads (and shades) as a flip.  Own data is never touched, so the ends stay exact.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .meta_morph import build_meta_morph, meta_morphed_rest
from .surface_map import SurfaceMap
from .surface_untangle import blend_matrices, cofactor_apply, untangle_partners

__all__ = ["MetaMesh", "build_meta_mesh", "skin_meta_mesh", "triangle_health", "influences4", "smooth_partners"]


@dataclass(eq=False)
class MetaMesh:
    """Arrays of the meta-mesh (module docstring); ``V = VA + VB``.

    positions, normals ``(2, V, 3)``; joints ``(2, V, 4)`` int32 into side
    ``s``'s mesh joints; weights ``(2, V, 4)`` float32 summing to 1;
    uv ``(V, 2)`` own UVs; other_color ``(V, 3)`` linear albedo of the partner;
    side ``(V,)`` 0 for A's vertices, 1 for B's; triangles ``(T, 3)``;
    parts: ``(first_triangle, count, base_color (4,), texture, double_sided,
    side, flat)`` runs; num_joints ``(JA, JB)``; size: the larger mesh size;
    inverse_bind ``((JA, 4, 4), (JB, 4, 4))`` and skeletons (each mesh's
    own, for drawing helpers such as shadows); morph: both meshes' morph
    targets over the meta-mesh's vertices (A's ``morph_split`` first, moving
    side A; then B's, moving side B; :mod:`.meta_morph`), None without.
    """
    positions: np.ndarray
    normals: np.ndarray
    joints: np.ndarray
    weights: np.ndarray
    uv: np.ndarray
    other_color: np.ndarray
    side: np.ndarray
    triangles: np.ndarray
    parts: tuple
    num_joints: tuple
    size: float
    inverse_bind: tuple = ()
    skeletons: tuple = (None, None)
    name: str = "meta-mesh"
    morph: object = None
    morph_split: int = 0

    @property
    def num_vertices(self) -> int:
        return int(self.side.shape[0])

    @property
    def num_a(self) -> int:
        return int(np.count_nonzero(self.side == 0))


def influences4(joints: np.ndarray, weights: np.ndarray, num_joints: int):
    """``(V, K)`` influences (repeats allowed) -> the 4 strongest per vertex,
    summed per joint and renormalised: ``(int32 (V, 4), float32 (V, 4))``."""
    j = np.asarray(joints, np.int64)
    w = np.asarray(weights, np.float64)
    V = j.shape[0]
    dense = np.zeros((V, max(num_joints, 1)))
    np.add.at(dense, (np.repeat(np.arange(V), j.shape[1]), j.reshape(-1)), w.reshape(-1))
    k = min(4, dense.shape[1])
    order = np.argsort(-dense, axis=1, kind="stable")[:, :k]
    top = np.take_along_axis(dense, order, 1)
    if k < 4:
        order = np.concatenate([order, np.zeros((V, 4 - k), np.int64)], 1)
        top = np.concatenate([top, np.zeros((V, 4 - k))], 1)
    s = top.sum(1, keepdims=True)
    top = np.where(s > 0, top / np.where(s > 0, s, 1.0), 0.0)
    order = np.where(top > 0, order, 0)
    return order.astype(np.int32), top.astype(np.float32)


def vertex_normals(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Area-weighted unit vertex normals ``(V, 3)`` (+Y where undefined)."""
    n = np.zeros_like(np.asarray(p, np.float64))
    fn = np.cross(p[tri[:, 1]] - p[tri[:, 0]], p[tri[:, 2]] - p[tri[:, 0]])
    for k in range(3):
        np.add.at(n, tri[:, k], fn)
    ln = np.linalg.norm(n, axis=1, keepdims=True)
    return np.where(ln > 0, n / np.where(ln > 0, ln, 1), (0.0, 1.0, 0.0))


def _unit(v):
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


#: how far towards its triangle's centre a partner's colour is sampled
UV_INSET = 0.25


def _triangle_albedo(mesh, tri: np.ndarray, bary: np.ndarray) -> np.ndarray:
    """Linear albedo ``(V, 3)`` of ``mesh`` at barycentric points on triangles
    ``tri``: the triangle's material factor times its texture (nearest texel,
    repeat, decoded from sRGB with the shader's 2.2 power)."""
    parts = mesh.material_parts()
    part_of = np.zeros(len(np.asarray(mesh.triangles).reshape(-1, 3)), np.int64)
    for k, p in enumerate(parts):
        part_of[p.first:p.first + p.count] = k
    pk = part_of[tri]
    out = np.stack([np.asarray(parts[k].base_color, np.float64)[:3] for k in range(len(parts))])[pk]
    if mesh.uvs is None:
        return out
    t3 = np.asarray(mesh.triangles, np.int64).reshape(-1, 3)[tri]
    # Sampled a quarter of the way towards the triangle's centre: a point on
    # an edge of a UV island would take a texel of the atlas's background.
    inner = (1.0 - UV_INSET) * bary + UV_INSET / 3.0
    uv = np.einsum("vk,vkc->vc", inner, np.asarray(mesh.uvs, np.float64)[t3])
    for k, p in enumerate(parts):
        if p.texture is None:
            continue
        sel = pk == k
        img = np.asarray(p.texture)
        img = img[..., None] if img.ndim == 2 else img
        h, w = img.shape[:2]
        x = np.floor(uv[sel, 0] * w).astype(np.int64) % w
        y = np.floor(uv[sel, 1] * h).astype(np.int64) % h
        texel = img[y, x, :3].astype(np.float64) / 255.0
        texel = np.repeat(texel, 3, 1) if texel.shape[1] == 1 else texel
        out[sel] *= texel ** 2.2
    return out


def _partner(mesh, tri, bary, j4, w4, nrm):
    """Side data of partner points on ``mesh``: rest positions, unit normals,
    4 influences (the corners' merged by barycentric weight)."""
    t3 = np.asarray(mesh.triangles, np.int64).reshape(-1, 3)[tri]          # (V, 3)
    pos = np.einsum("vk,vkc->vc", bary, np.asarray(mesh.positions, np.float64)[t3])
    n = _unit(np.einsum("vk,vkc->vc", bary, nrm[t3]))
    J = int(np.asarray(mesh.inverse_bind).shape[0])
    jj = j4[t3].reshape(len(tri), 12)
    ww = (w4[t3] * bary[:, :, None]).reshape(len(tri), 12)
    pj, pw = influences4(jj, ww, J)
    return pos, n, pj, pw


#: Taubin smoothing rounds of the partner data, and its two factors
SMOOTHING = 10
TAUBIN = (0.5, -0.53)


def _neighbour_mean(tri: np.ndarray, n: int):
    """The umbrella operator ``x -> mean of x over each vertex's neighbours``
    of a triangle mesh, as a sparse ``(n, n)`` matrix (identity rows for
    isolated vertices)."""
    i = np.concatenate([tri[:, 0], tri[:, 1], tri[:, 2], tri[:, 1], tri[:, 2], tri[:, 0]])
    j = np.concatenate([tri[:, 1], tri[:, 2], tri[:, 0], tri[:, 0], tri[:, 1], tri[:, 2]])
    a = sp.coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n)).tocsr()
    a.data[:] = 1.0                                 # an edge shared by two triangles counts once
    deg = np.asarray(a.sum(1)).ravel()
    lone = deg == 0
    a = a + sp.diags(lone.astype(np.float64))
    return sp.diags(1.0 / np.where(lone, 1.0, deg)) @ a


def smooth_partners(tri, own, pos, nrm, joints, weights, num_joints, rounds: int = SMOOTHING):
    """Taubin-smoothed partner data over one mesh's triangles ``tri``: rest
    positions ``(V, 3)``, normals, and influences (as dense weights, then the 4
    strongest again).  Returns ``(pos, unit normals, joints4, weights4)``.

    Vertices at one own rest position (``own (V, 3)``: the copies a flat-shaded
    or UV-seamed mesh has per facet) are welded first and share their mean
    data: smoothed apart, each facet would shrink on its own and open cracks."""
    n = len(pos)
    if rounds <= 0 or n == 0:
        return pos, nrm, joints, weights
    _, weld = np.unique(np.asarray(own, np.float64), axis=0, return_inverse=True)
    weld = weld.reshape(-1)
    G = int(weld.max()) + 1
    mean = sp.coo_matrix((np.ones(n), (weld, np.arange(n))), shape=(G, n)).tocsr()
    mean = sp.diags(1.0 / np.asarray(mean.sum(1)).ravel()) @ mean
    avg = _neighbour_mean(weld[np.asarray(tri, np.int64)], G)
    dense = np.zeros((n, max(num_joints, 1)))
    np.add.at(dense, (np.repeat(np.arange(n), joints.shape[1]), joints.reshape(-1)),
              weights.reshape(-1).astype(np.float64))
    x = mean @ np.concatenate([pos, nrm, dense], 1)
    for _ in range(rounds):
        for f in TAUBIN:
            x = x + f * (avg @ x - x)
    x = x[weld]
    dense = np.clip(x[:, 6:], 0.0, None)
    cols = np.broadcast_to(np.arange(dense.shape[1]), dense.shape)
    j4, w4 = influences4(cols, dense, num_joints)
    return x[:, :3], _unit(x[:, 3:6]), j4, w4


def build_meta_mesh(mesh_a, mesh_b, smap: SurfaceMap, smoothing: int = SMOOTHING, pose=None) -> MetaMesh:
    """The meta-mesh of two :class:`~.skinning.SkinnedMesh` es and their
    correspondence (module docstring); ``smoothing``: Taubin rounds of the
    partner data (0: the raw projections); ``pose``: meta poses at which the
    partner field is untangled (:mod:`.surface_untangle`), each ``(skin_a
    (JA, 4, 4), skin_b (JB, 4, 4))`` skinning matrices; None: not."""
    sides = []
    for m in (mesh_a, mesh_b):
        p = np.asarray(m.positions, np.float64)
        tri = np.asarray(m.triangles, np.int64).reshape(-1, 3)
        n = _unit(np.asarray(m.normals, np.float64)) if m.normals is not None else vertex_normals(p, tri)
        J = int(np.asarray(m.inverse_bind).shape[0])
        j4, w4 = influences4(m.joints, m.weights, J)
        sides.append((p, tri, n, j4, w4))
    (pa, ta, na, ja, wa), (pb, tb, nb, jb, wb) = sides
    VA, VB = len(pa), len(pb)
    # A's vertices: own on side 0, partner on B on side 1; B's the other way.
    qb, mb, kb, vb = smooth_partners(ta, pa, *_partner(mesh_b, smap.tri_ab, smap.bary_ab, jb, wb, nb),
                                     len(mesh_b.inverse_bind), smoothing)
    qa, ma, ka, va = smooth_partners(tb, pb, *_partner(mesh_a, smap.tri_ba, smap.bary_ba, ja, wa, na),
                                     len(mesh_a.inverse_bind), smoothing)
    # a partner normal that averaged out to nothing takes the vertex's own
    mb = np.where(np.linalg.norm(mb, axis=1, keepdims=True) > 0.5, mb, na)
    ma = np.where(np.linalg.norm(ma, axis=1, keepdims=True) > 0.5, ma, nb)
    if pose is not None:
        qb, mb, kb, vb = _untangle(ta, pa, na, ja, wa, qb, mb, kb, vb, [(sa, sb) for sa, sb in pose],
                                   mesh_a.normals is None)
        qa, ma, ka, va = _untangle(tb, pb, nb, jb, wb, qa, ma, ka, va, [(sb, sa) for sa, sb in pose],
                                   mesh_b.normals is None)
    positions = np.stack([np.concatenate([pa, qa]), np.concatenate([qb, pb])])
    normals = np.stack([np.concatenate([na, ma]), np.concatenate([mb, nb])])
    joints = np.stack([np.concatenate([ja, ka]), np.concatenate([kb, jb])])
    weights = np.stack([np.concatenate([wa, va]), np.concatenate([vb, wb])])
    uv = np.concatenate([np.zeros((VA, 2)) if mesh_a.uvs is None else np.asarray(mesh_a.uvs, np.float64),
                         np.zeros((VB, 2)) if mesh_b.uvs is None else np.asarray(mesh_b.uvs, np.float64)])
    other = np.concatenate([_triangle_albedo(mesh_b, smap.tri_ab, smap.bary_ab),
                            _triangle_albedo(mesh_a, smap.tri_ba, smap.bary_ba)])
    side = np.concatenate([np.zeros(VA, np.uint8), np.ones(VB, np.uint8)])
    parts = []
    for s, (m, shift) in enumerate(((mesh_a, 0), (mesh_b, len(ta)))):
        for p in m.material_parts():
            parts.append((p.first + shift, p.count, np.asarray(p.base_color, np.float64), p.texture,
                          bool(p.double_sided), s, m.normals is None))
    morph, split = build_meta_morph(mesh_a, mesh_b, smap)   # each side's blend shapes
    return MetaMesh(positions, normals, joints, weights, uv, other, side,
                    np.concatenate([ta, tb + VA]), tuple(parts),
                    (int(np.asarray(mesh_a.inverse_bind).shape[0]), int(np.asarray(mesh_b.inverse_bind).shape[0])),
                    float(max(mesh_a.size(), mesh_b.size())),
                    tuple(np.asarray(m.inverse_bind, np.float64) for m in (mesh_a, mesh_b)),
                    (mesh_a.skeleton, mesh_b.skeleton), f"{mesh_a.name} -> {mesh_b.name}", morph, split)


def _untangle(tri, own, own_n, own_j, own_w, q, qn, qj, qw, skins, flat):
    """One side's partner positions and weights untangled at the poses
    ``skins`` (``(own side's, other side's)`` skinning matrices each), and
    their normals ``qn`` replaced by those of the partner surface itself
    (own topology) where they differ by more than ``acos(NORMAL_AGREE)``
    (:func:`.surface_untangle.partner_normals`, the rule the untangling
    tests with).  Returns ``(positions, normals, joints4, weights4)``."""
    states = []
    for own_skin, other_skin in skins:
        m_own = blend_matrices(own_skin, own_j, own_w)
        posed = np.einsum("vij,vj->vi", m_own[:, :, :3], own) + m_own[:, :, 3]
        states.append((posed, cofactor_apply(m_own, own_n), np.asarray(other_skin, np.float64)))
    J = len(skins[0][1])
    dense = np.zeros((len(q), J))
    np.add.at(dense, (np.repeat(np.arange(len(q)), qj.shape[1]), qj.reshape(-1)), qw.reshape(-1).astype(np.float64))
    res = untangle_partners(tri, own, states, q, flat, weights=dense, other_normals=qn)
    moved = np.nonzero(np.any(res.weights != dense, 1))[0]
    qj, qw = qj.copy(), qw.copy()
    if len(moved):
        cols = np.broadcast_to(np.arange(J), (len(moved), J))
        qj[moved], qw[moved] = influences4(cols, res.weights[moved], J)
    return res.partner, res.normals, qj, qw


def skin_meta_mesh(mm: MetaMesh, skin_a: np.ndarray, skin_b: np.ndarray, w: float, morph_weights=None):
    """Numpy twin of ``shaders/surface_vert.glsl``: ``(positions (V, 3),
    normals (V, 3))`` at morph weight ``w`` with skinning matrices
    ``skin_a (JA, 4, 4)``, ``skin_b (JB, 4, 4)`` (normals not unit: the
    fragment stage normalises); ``morph_weights (TA + TB,)``: the meshes'
    morph-target weights (None: their defaults; :mod:`.meta_morph`)."""
    rest_p, rest_n = meta_morphed_rest(mm, morph_weights)
    out_p, out_n = [], []
    for s, skin in enumerate((skin_a, skin_b)):
        m = np.einsum("vk,vkij->vij", mm.weights[s].astype(np.float64), np.asarray(skin, np.float64)[mm.joints[s]])
        p = np.einsum("vij,vj->vi", m[:, :3, :3], rest_p[s]) + m[:, :3, 3]
        a = m[:, :3, :3]
        # cofactor matrix (inverse transpose up to det): normals under stretch
        cof = np.stack([np.cross(a[:, 1], a[:, 2]), np.cross(a[:, 2], a[:, 0]), np.cross(a[:, 0], a[:, 1])], 1)
        n = _unit(np.einsum("vij,vj->vi", cof, rest_n[s]))
        out_p.append(p)
        out_n.append(n)
    w = float(w)
    if w <= 0.0 or w >= 1.0:                 # one side alone, as the shader
        s = int(w >= 1.0)
        return out_p[s], out_n[s]
    return (1.0 - w) * out_p[0] + w * out_p[1], (1.0 - w) * out_n[0] + w * out_n[1]


def triangle_health(mm: MetaMesh, positions: np.ndarray, normals: np.ndarray, side: int):
    """``(inverted fraction, min area / size**2)`` of side ``side``'s triangles
    at a posed state ``positions``/``normals (V, 3)`` (:func:`skin_meta_mesh`):
    a triangle is inverted where its face normal points against the mean of
    its (blended) vertex normals; size is the posed figure's largest extent."""
    tri = mm.triangles[mm.side[mm.triangles[:, 0]] == side]
    p = positions[tri]
    fn = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    area = 0.5 * np.linalg.norm(fn, axis=1)
    vn = normals[tri].sum(1)
    inverted = np.einsum("tk,tk->t", fn, vn) < 0
    size = float((positions.max(0) - positions.min(0)).max())
    return float(inverted.mean()), float(area.min() / size ** 2)
