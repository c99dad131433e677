"""Transition: where the morph starts in A and in B, how long, which curve.

- the pose-distance matrix (paper 4.2, computed by the session on the
  meta-skeleton) as a heat map: frames of A along x, frames of B along y;
  clicking a cell picks ``(i, j)``; the ranked automatic candidates are
  marked and listed (a row click picks one); *auto* follows the best;
- window length (seconds), curve (smoothstep / cosine / linear) with its
  plot ``w(u)``, blend (crossfade / inertialize), time warp on/off.

Nothing here computes a distance or a weight: the matrix, the candidates
and ``w(u)`` come from the session (:mod:`morphplayer.ui.transition_query`).
"""
from __future__ import annotations

import numpy as np
from imgui_bundle import imgui, implot

from .. import style, transition_query
from .base import Panel

MAX_CELLS = 160    # heat map resolution per side (the matrix is pooled down for display)
# viridis (as implot's), low distance dark blue to high yellow
VIRIDIS = np.array([(68, 1, 84), (72, 35, 116), (64, 67, 135), (52, 94, 141), (41, 120, 142), (32, 144, 140),
                    (34, 167, 132), (68, 190, 112), (121, 209, 81), (189, 222, 38), (253, 231, 37)], np.float64)


def colormap(values: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """``(H, W)`` values -> ``(H, W, 4)`` uint8 viridis (inf: dark grey)."""
    u = np.clip((np.asarray(values, np.float64) - lo) / max(hi - lo, 1e-12), 0.0, 1.0)
    x = u * (len(VIRIDIS) - 1)
    k = np.minimum(np.floor(x).astype(int), len(VIRIDIS) - 2)
    f = (x - k)[..., None]
    rgb = VIRIDIS[k] * (1 - f) + VIRIDIS[k + 1] * f
    rgb = np.where(np.isfinite(values)[..., None], rgb, 40.0)
    return np.concatenate([rgb, np.full(rgb.shape[:-1] + (1,), 255.0)], -1).astype(np.uint8)


def pooled(D: np.ndarray, n: int = MAX_CELLS) -> np.ndarray:
    """Block-minimum of ``D`` to at most ``n x n`` cells (a good transition in
    a block stays visible), for display only."""
    D = np.asarray(D, np.float64)
    fa, fb = D.shape
    ka, kb = -(-fa // n), -(-fb // n)
    if ka == 1 and kb == 1:
        return D
    pa, pb = (-fa) % ka, (-fb) % kb
    P = np.pad(D, ((0, pa), (0, pb)), constant_values=np.inf)
    return P.reshape(P.shape[0] // ka, ka, P.shape[1] // kb, kb).min(axis=(1, 3))


class TransitionPanel(Panel):
    title = "Transition"

    def __init__(self, app):
        super().__init__(app)
        self.plot_rect = (0.0, 0.0, 1.0, 1.0)     # the heat map's plot area, display units
        self.matrix_shape = None                  # (frames of A, frames of B) shown
        self._cache_key = None
        self._cache = None
        self.kind = transition_query.DISTANCE_KINDS[0]
        self._tex = None
        self._tex_ref = None
        self._tex_for = None
        self.value_range = (0.0, 1.0)
        self.cell = (1.0, 1.0)

    def draw(self) -> None:
        if self.begin():
            s = self.session
            if s is None:
                imgui.text_disabled("Open a scene with two characters.")
            elif not transition_query.has_transition(s):
                imgui.text_disabled("The transition needs two characters and a valid map.")
            else:
                self._draw(s)
        imgui.end()

    # ---------------------------------------------------------------- parts
    def _draw(self, s) -> None:
        app = self.app
        tr = transition_query.transition_settings(s)
        # --- where
        auto = bool(tr.get("auto", True))
        changed, auto = imgui.checkbox("auto", auto)
        self.remember("auto")
        if changed:
            app.set_transition(at="auto" if auto else tuple(tr["at"]))
        _tip("Follow the best automatic candidate (lowest pose distance)")
        imgui.same_line()
        i, j = tr["at"]
        imgui.text(f"A frame {i}  ->  B frame {j}")
        self._heatmap(s, tr)
        self._candidates(s, tr)
        imgui.separator()
        # --- how long, which curve
        ln = float(tr["length"])
        hi = float(transition_query.max_transition_length(s))
        imgui.set_next_item_width(-90 * app.scale)
        changed, ln = imgui.slider_float("length (s)", ln, 0.05, max(hi, 0.1), "%.2f s")
        self.remember("length")
        if changed:
            app.set_transition(length=ln)
        curves = transition_query.curve_names()
        cur = curves.index(tr["curve"]) if tr["curve"] in curves else 0
        unused = tr.get("blend") == "inertialize"  # the quintic sets its own decay
        if unused:
            imgui.begin_disabled()
        imgui.set_next_item_width(-90 * app.scale)
        changed, cur = imgui.combo("curve", cur, curves)
        if unused:
            imgui.end_disabled()
        if changed:
            app.set_transition(curve=curves[cur])
        changed, tw = imgui.checkbox("time warp", bool(tr.get("time_warp", False)))
        self.remember("time_warp")
        if changed:
            app.set_transition(time_warp=tw)
        _tip("Warp B's time inside the window so the two gaits' cadences line up")
        # foot contacts and the blend on the same row: the panel keeps its height
        imgui.same_line()
        changed, fc = imgui.checkbox("contacts", bool(getattr(s, "contacts", False)))
        self.remember("contacts")
        if changed:
            app.guarded("contacts", s.set_contacts, fc)
        _tip("Plant the feet through the window where A's (then B's) feet are down, so the morph does not "
             "make them slide (as `transition` writes it); the timeline marks the contacts")
        imgui.same_line()
        blends = transition_query.blend_names()
        cur = blends.index(tr["blend"]) if tr.get("blend") in blends else 0
        imgui.set_next_item_width(-50 * app.scale)
        changed, cur = imgui.combo("blend", cur, blends)
        self.remember("blend")
        if changed:
            app.set_transition(blend=blends[cur])
        _tip("crossfade: both clips blended through the window; inertialize: switch to B at once "
             "and let the offset from A decay (Bollo's quintic)")
        self._curve_plot(s, tr)

    def _matrix(self, s):
        key = transition_query.distance_key(s, self.kind)
        if key != self._cache_key:
            ok, res = self.app.guarded("pose distance", transition_query.distance_matrix, s, self.kind)
            self._cache_key, self._cache = key, (res if ok else None)
        return self._cache

    def _heatmap(self, s, tr) -> None:
        kinds = list(transition_query.DISTANCE_KINDS)
        imgui.set_next_item_width(150 * self.app.scale)
        changed, k = imgui.combo("pose distance", kinds.index(self.kind), kinds)
        if changed:
            self.kind = kinds[k]
        res = self._matrix(s)
        if res is None:
            imgui.text_disabled("(no pose-distance matrix)")
            return
        D, (ka, kb) = res
        na, nb = D.shape
        fa, fb = na * ka, nb * kb                # the plot's axes are frames of A and of B
        self.matrix_shape = (fa, fb)
        self.cell = (ka, kb)
        ref = self._texture(D)
        avail = imgui.get_content_region_avail()
        side = max(min(avail.x, 0.42 * avail.y), 80.0)
        flags = implot.Flags_.no_legend | implot.Flags_.no_menus | implot.Flags_.no_box_select \
            | implot.Flags_.crosshairs
        if implot.begin_plot("##distance", imgui.ImVec2(-1, side), flags):
            ax = implot.AxisFlags_.lock | implot.AxisFlags_.no_grid_lines
            implot.setup_axes("frame of A", "frame of B", ax, ax)
            implot.setup_axes_limits(0, fa, 0, fb, implot.Cond_.always)
            # One textured quad (the matrix as an image, made when it changes): a
            # heat map of rectangles would be thousands of triangles every frame.
            implot.plot_image("##D", ref, implot.Point(0, 0), implot.Point(fa, fb))
            self._marks(s, tr)
            pos = implot.get_plot_pos()
            size = implot.get_plot_size()
            self.plot_rect = (pos.x, pos.y, size.x, size.y)
            if implot.is_plot_hovered():
                m = implot.get_plot_mouse_pos()
                ci = int(np.clip(np.floor(m.x / ka), 0, na - 1))
                cj = int(np.clip(np.floor(m.y / kb), 0, nb - 1))
                i, j = int(round(ci * ka)), int(round(cj * kb))
                d = D[ci, cj]
                imgui.set_tooltip(f"A frame {i}, B frame {j}: " +
                                  (f"distance {d:.3g}" if np.isfinite(d) else "the window does not fit here"))
                if imgui.is_mouse_clicked(imgui.MouseButton_.left):
                    self.pick(i, j)    # clamped there to a start that fits, saying so
            implot.end_plot()

    def _marks(self, s, tr) -> None:
        cands = transition_query.candidates(s)[:8]
        if cands:
            ka, kb = self.cell
            xs = np.array([c[0] + 0.5 * ka for c in cands], np.float64)
            ys = np.array([c[1] + 0.5 * kb for c in cands], np.float64)
            spec = implot.Spec()
            spec.marker = implot.Marker_.circle
            spec.marker_size = 3
            spec.line_color = imgui.ImVec4(1, 1, 1, 0.8)
            spec.fill_color = imgui.ImVec4(1, 1, 1, 0.0)
            implot.plot_scatter("candidates", xs, ys, spec)
        i, j = tr["at"]
        i, j = i + 0.5 * self.cell[0], j + 0.5 * self.cell[1]
        spec = implot.Spec()
        spec.marker = implot.Marker_.cross
        spec.marker_size = 7
        spec.line_weight = 2
        spec.line_color = imgui.ImVec4(*style.ERROR)
        implot.plot_scatter("chosen", np.array([i], np.float64), np.array([j], np.float64), spec)

    def _texture(self, D):
        """The matrix as a viridis texture, remade only when the matrix changes."""
        if self._tex_for is not D:
            P = pooled(D)
            finite = P[np.isfinite(P)]
            lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
            # Image rows run top to bottom: B's last frame first, so frame 0 is at the bottom.
            img = np.ascontiguousarray(colormap(P.T[::-1], lo, hi))
            self._release_texture()
            import moderngl
            self._tex = self.app.ctx.texture((img.shape[1], img.shape[0]), 4, img.tobytes())
            self._tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
            self._tex_ref = self.app.gui.register_texture(self._tex, static=True)   # never written again
            self._tex_for = D
            self.value_range = (lo, hi)
        return self._tex_ref

    def _release_texture(self) -> None:
        if self._tex is not None:
            self.app.gui.unregister_texture(self._tex)
            self._tex.release()
            self._tex = None

    def release(self) -> None:
        self._release_texture()

    def pick(self, i: int, j: int) -> bool:
        """Start the morph at frame ``i`` of A and ``j`` of B (manual).

        A start whose window would run past the end of a clamped clip (a cell
        rounded up to a clip frame, a stale candidate after the length changed)
        is moved to the latest frame that fits, and the panel says why rather
        than leaving an export to refuse it later.  Returns whether it was moved."""
        s = self.session
        ok, res = self.app.guarded("pose distance", lambda: s.matches)
        ci, cj = int(i), int(j)
        if ok:
            fa, fb = s.a.motion.fps, s.b.motion.fps
            ci, cj = (int(x) for x in res.clamp_frames(i, j, fa, fb))
        if (ci, cj) != (int(i), int(j)):
            moved = [(side, g, m) for side, f, g, m in (("A", int(i), ci, s.a.motion), ("B", int(j), cj, s.b.motion))
                     if f != g]
            past = " and ".join(f"{side}'s end ({m.duration:.2f} s)" for side, _, m in moved)
            instead = ", ".join(f"{side} frame {g}" for side, g, _ in moved)
            self.app.report(f"A frame {int(i)}, B frame {int(j)}: the {s.settings.length:g} s window would run "
                            f"past {past}; starting at {instead} instead")
        self.app.set_transition(at=(ci, cj))
        return (ci, cj) != (int(i), int(j))

    def _candidates(self, s, tr) -> None:
        cands = transition_query.candidates(s)
        if not cands:
            return
        flags = imgui.TableFlags_.row_bg | imgui.TableFlags_.scroll_y | imgui.TableFlags_.borders_inner_v
        rows = min(len(cands), 4)
        h = (rows + 1) * imgui.get_text_line_height_with_spacing() + 6
        if imgui.begin_table("##cands", 4, flags, imgui.ImVec2(0, h)):
            imgui.table_setup_scroll_freeze(0, 1)
            for name in ("rank", "A frame", "B frame", "distance"):
                imgui.table_setup_column(name)
            imgui.table_headers_row()
            cur = tuple(tr["at"])
            for r, (i, j, cost) in enumerate(cands):
                i, j = int(round(i)), int(round(j))
                imgui.table_next_row()
                imgui.table_next_column()
                sel = (i, j) == cur
                clicked, _ = imgui.selectable(f"{r + 1}##cand{r}", sel,
                                              imgui.SelectableFlags_.span_all_columns)
                self.remember(f"candidate:{r}")
                imgui.table_next_column()
                imgui.text(str(i))
                imgui.table_next_column()
                imgui.text(str(j))
                imgui.table_next_column()
                imgui.text(f"{cost:.3g}")
                if clicked:
                    self.pick(i, j)
            imgui.end_table()

    def _curve_plot(self, s, tr) -> None:
        u = np.linspace(0.0, 1.0, 65)
        ok, w = self.app.guarded("weight curve", transition_query.weights, s, u)
        if not ok or w is None:
            return
        avail = imgui.get_content_region_avail()
        flags = implot.Flags_.no_legend | implot.Flags_.no_menus | implot.Flags_.no_box_select
        if implot.begin_plot("##curve", imgui.ImVec2(-1, max(min(avail.y, 150.0 * self.app.scale), 90.0 * self.app.scale)), flags):
            ax = implot.AxisFlags_.lock
            implot.setup_axes("u (through the window)", "w", ax, ax)
            implot.setup_axes_limits(0, 1, -0.05, 1.05, implot.Cond_.always)
            implot.plot_line(tr["curve"], u.astype(np.float64), np.asarray(w, np.float64))
            now = transition_query.window_position(s, s.time)   # where the playhead is in the window
            if now is not None:
                implot.plot_inf_lines("now", np.array([now], np.float64))
            implot.end_plot()


def _tip(text: str) -> None:
    if imgui.is_item_hovered(imgui.HoveredFlags_.delay_short):
        imgui.set_tooltip(text)
