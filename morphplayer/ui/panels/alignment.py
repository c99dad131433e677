"""Alignment: the per-joint twist offsets of B's mapped joints (paper 3.2).

The session aligns bone directions (and twist where a second reference
exists) automatically; a twist left wrong (the paper's example: a man's
hand with no finger mapped to the dog's paw) is fixed here, live, with a
slider in degrees about the bone axis, or with the rotation handle the 3D
view draws at the selected joint (:mod:`morphplayer.ui.gizmo`).  A slider
or handle drag is one undo step.  Clicking a joint's name selects it (again:
deselects); *0* sets its twist back to 0.

Above the twists, each character's *alignment pose*: its rest pose, a frame
of its clip, or ``auto`` (the rest pose unless it is degenerate -- every
bone along one axis, chains collapsed, limbs folded -- and then a neutral,
open frame of the clip); ``map`` uses the map file's setting.  What was
chosen, and why, shows beside it.
"""
from __future__ import annotations

from imgui_bundle import imgui

from .. import state as ui_state, style
from ...player import protocol
from .base import Panel


class AlignmentPanel(Panel):
    title = "Alignment"

    def __init__(self, app):
        super().__init__(app)
        self.only_twisted = False
        self._drag_start: dict = {}      # joint -> degrees when its drag began
        self.selected: str | None = None  # the joint the 3D view's twist handle turns

    def draw(self) -> None:
        if self.begin():
            s = self.session
            m = protocol.mapping(s) if s is not None else None
            if m is None:
                imgui.text_disabled("Pair joints first: twists apply to B's mapped joints.")
            else:
                self._draw(s, m)
        imgui.end()

    def set_twist(self, joint: str, degrees: float, *, merge: bool = False) -> bool:
        """An undoable twist change (``merge``: part of one slider drag)."""
        s = self.session
        old = self._drag_start.get(joint, protocol.twists(s).get(joint, 0.0)) if merge else \
            protocol.twists(s).get(joint, 0.0)
        new = float(degrees)
        ok, _ = self.app.guarded(f"twist {joint}", protocol.set_twist, s, joint, new)
        if ok:
            self.app.history.push(f"twist {joint} {new:+.0f} deg",
                                  lambda: protocol.set_twist(s, joint, new),
                                  lambda: protocol.set_twist(s, joint, old),
                                  merge_key=("twist", joint) if merge else None)
            self.app.mark_dirty()
        return ok

    ALIGN_CHOICES = ("map", "rest", "auto", "frame")

    def set_align_pose(self, key: str, setting) -> bool:
        """Character ``key``'s alignment pose (None: the map's); errors are reported."""
        ok, _ = self.app.guarded(f"align pose of {key.upper()}", ui_state.set_align_pose, self.session, key,
                                 setting)
        if ok:
            self.app.mark_dirty()
        return ok

    def _align_poses(self, s) -> None:
        for key in ("a", "b"):
            a = protocol.align_info(s, key)
            if a is None:
                return
            st = a["setting"]
            mode = 0 if st is None else (1 if st == "rest" else 2 if st == "auto" else 3)
            imgui.align_text_to_frame_padding()
            imgui.text(f"{key.upper()} aligns on")
            imgui.same_line()
            imgui.set_next_item_width(80 * self.app.scale)
            changed, k = imgui.combo(f"##align{key}", mode, list(self.ALIGN_CHOICES))
            self.remember(f"align:{key}")
            if changed and k != mode:
                self.set_align_pose(key, (None, "rest", "auto", a["frame"] or 0)[k])
            if mode == 3:
                imgui.same_line()
                imgui.set_next_item_width(110 * self.app.scale)
                ch, f = imgui.slider_int(f"##alignframe{key}", int(st), 0, max(a["frames"] - 1, 0))
                self.remember(f"alignframe:{key}")
                if imgui.is_item_deactivated_after_edit() or (ch and not imgui.is_item_active()):
                    self.set_align_pose(key, int(f))
            imgui.same_line()
            imgui.text_disabled(a["note"])

    def _draw(self, s, m) -> None:
        self._align_poses(s)
        imgui.separator()
        tw = protocol.twists(s)
        _, self.only_twisted = imgui.checkbox("only twisted joints", self.only_twisted)
        imgui.same_line()
        imgui.text_disabled(f"{len(tw)} twisted")
        imgui.text_disabled("degrees about each B bone's axis, after automatic alignment")
        _, tgt = protocol.skeletons(s)
        mapped = {b for _, b in m.pairs}
        order = [n for n in tgt.names if n in mapped]
        if self.selected is not None and self.selected not in mapped:
            self.selected = None
        # One line either way, so the list does not move when a joint is picked.
        imgui.text_disabled(f"{self.selected}: drag the ring in the 3D view to twist" if self.selected
                            else "click a joint to twist it in the 3D view")
        sources = {}
        for a, b in m.pairs:
            sources.setdefault(b, []).append(a)
        imgui.begin_child("##twists", imgui.ImVec2(0, 0))
        w = imgui.get_content_region_avail().x
        for name in order:
            deg = float(tw.get(name, 0.0))
            if self.only_twisted and deg == 0.0:
                continue
            imgui.push_id(name)
            col = style.B_COLOR if deg == 0.0 else style.WARN
            imgui.align_text_to_frame_padding()
            imgui.push_style_color(imgui.Col_.text, imgui.ImVec4(*col))
            clicked, _ = imgui.selectable(name, self.selected == name, 0,
                                          imgui.ImVec2(w * 0.42 - imgui.get_style().item_spacing.x, 0))
            imgui.pop_style_color()
            self.remember(f"joint:{name}")
            if clicked:
                self.selected = None if self.selected == name else name
            if imgui.is_item_hovered():
                imgui.set_tooltip("driven by " + ", ".join(sources[name]))
            imgui.same_line(w * 0.42)
            imgui.set_next_item_width(w * 0.58 - 30 * self.app.scale)
            changed, val = imgui.slider_float("##deg", deg, -180.0, 180.0, "%.0f deg")
            self.remember(f"twist:{name}")
            if imgui.is_item_activated():
                self._drag_start[name] = deg
            if changed:
                self.set_twist(name, val, merge=True)
            if imgui.is_item_deactivated():
                self._drag_start.pop(name, None)
                self.app.history.seal()
            imgui.same_line()
            imgui.begin_disabled(deg == 0.0)
            if imgui.small_button("0"):
                self.set_twist(name, 0.0)
            imgui.end_disabled()
            imgui.pop_id()
        imgui.end_child()
