"""Which pixels of the UI changed since the last frame (damage tracking).

The player's panels hardly change while a clip plays: of the dozen imgui
draw lists of a frame (one per window and child), only the 3D view's and the
playback strip's differ from the last frame.  :class:`Damage` compares each
list with the one at the same place in the last frame's draw data and
returns the rectangles whose pixels may differ; the imgui renderer redraws
only those, into a layer it keeps, and the rest of the layer is last frame's
picture.  Nothing here touches GL or imgui: a list comes in as its vertex
and index bytes and its commands (:class:`DrawList`).

Why the rest is exactly last frame's picture: a pixel's colour is the clear
colour blended with the draws that cover it, list after list, in order.  If
list ``i`` is the same as last frame's list ``i`` (same vertices, indices,
commands and textures), its draws at every pixel are the same; if it
changed, both its old and its new rectangle are redrawn.  So a pixel outside
every returned rectangle sees, list by list, the same draws as last frame.
Textures are the other input: a user texture (the 3D view's image) may
change every frame, so a command that draws one is damaged every frame, and
any change of imgui's own textures (the font atlas growing), of the display
(size, origin, scale) or of the clear colour damages everything
(:meth:`Damage.update` returns None).

Rectangles are ``(x0, y0, x1, y1)`` integer framebuffer pixels, top-left
origin (imgui's), ``x1``/``y1`` exclusive.
"""
from __future__ import annotations

import math

import numpy as np

#: imgui's ImDrawVert (20 bytes): position, texture coordinate, packed colour.
VERTEX = np.dtype([("pos", "<f4", 2), ("uv", "<f4", 2), ("col", "<u4")])

#: More rectangles than this are redrawn as their bounding box (each one is
#: a pass over the commands that reach it).
MAX_RECTS = 8


class DrawList:
    """One imgui draw list as the damage tracker sees it.

    vtx, idx: the list's vertex (:data:`VERTEX` records) and index bytes;
    cmds: per draw command ``(clip_x0, clip_y0, clip_x1, clip_y1, elem_count,
    idx_offset, tex_id)`` in display units (imgui's ``ImDrawCmd``);
    user: per command, whether its texture is a user texture (drawn from an
    image that may change between frames)."""
    __slots__ = ("vtx", "idx", "cmds", "user", "_rect")

    def __init__(self, vtx: bytes, idx: bytes, cmds: tuple, user: tuple):
        self.vtx, self.idx, self.cmds, self.user = vtx, idx, cmds, user
        self._rect = False    # not computed yet

    def same(self, other: "DrawList") -> bool:
        return self.cmds == other.cmds and self.vtx == other.vtx and self.idx == other.idx

    def positions(self) -> np.ndarray:
        """Vertex positions ``(V, 2)`` float32, display units."""
        return np.frombuffer(self.vtx, VERTEX)["pos"]

    def rect(self, view) -> tuple | None:
        """The pixels this list can touch: its vertices' bounding box,
        rounded outwards (a triangle covers only pixels whose centres lie in
        it, and the rasteriser's sub-pixel snapping moves a vertex far less
        than the half pixel that would reach a centre outside the box),
        within its commands' clip rectangles; None for none.  ``view``: the
        :class:`View` it is drawn in (computed once per list)."""
        if self._rect is False:
            pos = self.positions()
            box = None
            if len(pos):
                lo, hi = pos.min(axis=0), pos.max(axis=0)
                box = view.to_pixels((float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])))
            clip = union(view.to_pixels(c[:4]) for c in self.cmds if c[4] > 0)
            self._rect = intersect(box, clip)
        return self._rect

    def image_quad(self, k: int, view, idx_dtype):
        """Command ``k`` as an image quad: ``(x0, y0, x1, y1)`` whole pixels,
        ``(u0, v0, u1, v1)`` at its top-left and bottom-right corners, where
        it draws two triangles over four vertices forming an axis-aligned
        rectangle on pixel edges, untinted (white, opaque: what
        ``imgui.image`` makes); None otherwise."""
        c = self.cmds[k]
        if c[4] != 6:
            return None
        v = np.frombuffer(self.vtx, VERTEX)[np.frombuffer(self.idx, idx_dtype)[c[5]:c[5] + 6]]
        if not np.all(v["col"] == 0xFFFFFFFF):
            return None
        (ox, oy), (sx, sy) = view.origin, view.scale
        px = (v["pos"][:, 0].astype(np.float64) - ox) * sx
        py = (v["pos"][:, 1].astype(np.float64) - oy) * sy
        x0, x1, y0, y1 = px.min(), px.max(), py.min(), py.max()
        xs, ys = np.isin(px, (x0, x1)), np.isin(py, (y0, y1))
        if not (xs.all() and ys.all()) or x1 <= x0 or y1 <= y0:
            return None
        if any(float(q) != round(float(q)) for q in (x0, y0, x1, y1)):
            return None
        u, w = v["uv"][:, 0], v["uv"][:, 1]
        tl = (px == x0) & (py == y0)
        br = (px == x1) & (py == y1)
        if not tl.any() or not br.any():
            return None
        # The same uv at every vertex of a corner, and each edge's uv the corner's.
        u0, v0 = float(u[tl][0]), float(w[tl][0])
        u1, v1 = float(u[br][0]), float(w[br][0])
        if not (np.all(u[px == x0] == u0) and np.all(u[px == x1] == u1)
                and np.all(w[py == y0] == v0) and np.all(w[py == y1] == v1)):
            return None
        return (int(x0), int(y0), int(x1), int(y1)), (u0, v0, u1, v1)

    def take_rect(self, other: "DrawList") -> None:
        """Reuse the rectangle ``other`` (the same list, last frame, same
        view) computed: the renderer asks every list for it each frame."""
        if self._rect is False:
            self._rect = other._rect

    def user_rects(self, view, idx_dtype) -> list:
        """Rectangles of the commands that draw a (changing) user texture:
        the bounding box of the vertices they index, within their clip
        rectangle."""
        if not any(self.user):
            return []
        pos = self.positions()
        idx = np.frombuffer(self.idx, idx_dtype)
        out = []
        for c, user in zip(self.cmds, self.user):
            if not user or c[4] <= 0:
                continue
            p = pos[idx[c[5]:c[5] + c[4]]]
            lo, hi = p.min(axis=0), p.max(axis=0)
            box = view.to_pixels((float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])))
            r = intersect(box, view.to_pixels(c[:4]))
            if r is not None:
                out.append(r)
        return out


class View:
    """How display units map to the framebuffer's pixels: ``origin`` (imgui's
    display_pos), ``scale`` (framebuffer_scale), ``size`` (fb pixels)."""
    __slots__ = ("origin", "scale", "size")

    def __init__(self, origin, scale, size):
        self.origin = (float(origin[0]), float(origin[1]))
        self.scale = (float(scale[0]), float(scale[1]))
        self.size = (int(size[0]), int(size[1]))

    def key(self) -> tuple:
        return self.origin, self.scale, self.size

    def to_pixels(self, r, pad: int = 0) -> tuple | None:
        """Display rectangle ``(x0, y0, x1, y1)`` -> the integer pixel box
        holding it (rounded outwards, ``pad`` pixels wider), clamped to the
        framebuffer; None when empty."""
        (ox, oy), (sx, sy), (w, h) = self.origin, self.scale, self.size
        x0 = max(math.floor((r[0] - ox) * sx) - pad, 0)
        y0 = max(math.floor((r[1] - oy) * sy) - pad, 0)
        x1 = min(math.ceil((r[2] - ox) * sx) + pad, w)
        y1 = min(math.ceil((r[3] - oy) * sy) + pad, h)
        return (x0, y0, x1, y1) if x1 > x0 and y1 > y0 else None


def intersect(a, b):
    if a is None or b is None:
        return None
    x0, y0, x1, y1 = max(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), min(a[3], b[3])
    return (x0, y0, x1, y1) if x1 > x0 and y1 > y0 else None


def union(rects):
    """Bounding box of the rectangles (Nones skipped); None for none."""
    out = None
    for r in rects:
        if r is None:
            continue
        out = r if out is None else (min(out[0], r[0]), min(out[1], r[1]), max(out[2], r[2]), max(out[3], r[3]))
    return out


def area(r) -> int:
    return (r[2] - r[0]) * (r[3] - r[1])


def merge(rects: list, limit: int = MAX_RECTS) -> list:
    """Fewer rectangles covering ``rects``: overlapping or touching ones
    are joined into their bounding box (a pixel in two would be redrawn
    twice: right, since each redraw starts from the clear colour, but twice
    the cost); beyond ``limit`` everything becomes one box."""
    out = [r for r in rects if r is not None]
    changed = True
    while changed:
        changed = False
        for i in range(len(out)):
            for j in range(i + 1, len(out)):
                a, b = out[i], out[j]
                if a[0] <= b[2] and b[0] <= a[2] and a[1] <= b[3] and b[1] <= a[3]:
                    out[i] = union((a, b))
                    del out[j]
                    changed = True
                    break
            if changed:
                break
    if len(out) > limit:
        out = [union(out)]
    return out


class Damage:
    """Last frame's draw lists, and what changed since (see the module docstring)."""

    def __init__(self):
        self._lists: list[DrawList] = []
        self._key = None

    def reset(self) -> None:
        """Forget last frame: the next :meth:`update` damages everything."""
        self._lists, self._key = [], None

    def update(self, lists: list, view: View, idx_dtype, extra_key=None) -> list | None:
        """This frame's ``lists`` (:class:`DrawList`, in draw order) ->
        the rectangles to redraw (merged, possibly empty), or None for the
        whole framebuffer.  ``extra_key``: anything else the picture depends
        on (the clear colour); a change of it or of ``view`` is None."""
        key = (view.key(), extra_key)
        old, self._lists = self._lists, list(lists)
        if key != self._key:
            self._key = key
            return None
        rects = []
        for i in range(max(len(old), len(lists))):
            a = old[i] if i < len(old) else None
            b = lists[i] if i < len(lists) else None
            if a is not None and b is not None and a.same(b):
                b.take_rect(a)
                rects.extend(b.user_rects(view, idx_dtype))   # same draws, maybe a new image
                continue
            if a is not None:
                rects.append(a.rect(view))
            if b is not None:
                rects.append(b.rect(view))
        rects = merge(rects)
        if rects and sum(area(r) for r in rects) > 0.75 * view.size[0] * view.size[1]:
            return None     # most of it: one pass, no scissor bookkeeping
        return rects
