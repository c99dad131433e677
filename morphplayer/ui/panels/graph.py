"""The correspondence as a graph (imgui-node-editor): A's skeleton as one node
with a pin per joint on its right, B's as one node with a pin per joint on
its left, a link per pair.

Drag from an A pin to a B pin to pair them (several A pins may link to one B
pin: many-to-one); select a link and press Delete to unpair.  A link the
core refuses is drawn red (hover it for the reason); as in the table, the
session keeps the last valid map meanwhile.  The edits go through the
correspondence panel, so they validate and undo the same way.
"""
from __future__ import annotations

from imgui_bundle import imgui
from imgui_bundle import imgui_node_editor as ed

from .. import style
from ...player import protocol

NODE_A, NODE_B = 1, 2
PIN_A, PIN_B = 1_000, 100_000      # pin id = base + joint index
LINK = 1_000_000                   # link id = base + index in the draft


def _depths(skel) -> list:
    d = []
    for p in skel.parents.tolist():
        d.append(0 if p < 0 else d[p] + 1)
    return d


class CorrespondenceGraph:
    def __init__(self, panel):
        self.panel = panel
        config = ed.Config()
        config.settings_file = None        # positions are ours; nothing written to the working folder
        self.editor = ed.create_editor(config)
        self._placed_for = None
        self._frames = 0
        self.pin_rects: dict = {}          # ("a"|"b", joint name) -> screen rect, for tests

    def release(self) -> None:
        if self.editor is not None:
            ed.destroy_editor(self.editor)
            self.editor = None

    def draw(self, session) -> None:
        src, tgt = protocol.skeletons(session)
        panel = self.panel
        ed.set_current_editor(self.editor)
        ed.begin("##correspondence", imgui.ImVec2(0, 0))
        key = (id(src), id(tgt))
        em = imgui.get_font_size()
        if self._placed_for != key:
            ed.set_node_position(ed.NodeId(NODE_A), imgui.ImVec2(0, 0))
            ed.set_node_position(ed.NodeId(NODE_B), imgui.ImVec2(22 * em, 0))
            self._placed_for, self._frames = key, 0
        self._node(NODE_A, PIN_A, src, "A", style.A_COLOR, ed.PinKind.output)
        self._node(NODE_B, PIN_B, tgt, "B", style.B_COLOR, ed.PinKind.input)
        ia, ib = src.index, tgt.index
        for k, (a, b) in enumerate(panel.pairs):
            if a not in ia or b not in ib:
                continue
            bad = k in panel.invalid
            col = imgui.ImVec4(*style.ERROR) if bad else imgui.ImVec4(0.85, 0.85, 0.88, 0.85)
            ed.link(ed.LinkId(LINK + k), ed.PinId(PIN_A + ia[a]), ed.PinId(PIN_B + ib[b]), col, 2.5 if bad else 1.5)
        self._create(src, tgt)
        self._delete()
        hovered = ed.get_hovered_link()
        ed.end()
        if hovered:
            k = hovered.id() - LINK
            if 0 <= k < len(panel.pairs):
                a, b = panel.pairs[k]
                why = panel.invalid.get(k)
                imgui.set_tooltip(f"{a} -> {b}" + (f"\n{why}" if why else "\nselect and press Delete to unpair"))
        if self._frames == 2:
            ed.navigate_to_content(0.0)
        self._frames += 1

    def _node(self, node_id, pin_base, skel, side, color, kind) -> None:
        ed.begin_node(ed.NodeId(node_id))
        imgui.push_id(side)
        names = protocol.character_names(self.panel.session)
        imgui.text_colored(imgui.ImVec4(*color), f"{side}: {names[0 if side == 'A' else 1]}")
        depth = _depths(skel)
        em = imgui.get_font_size()
        width = 11 * em
        r = 0.3 * em
        for j, name in enumerate(skel.names):
            indent = depth[j] * 0.6 * em
            if kind == ed.PinKind.input:
                self._pin(pin_base + j, kind, r, color, side, name)
                imgui.same_line()
                imgui.dummy(imgui.ImVec2(indent, 0))
                imgui.same_line()
                imgui.text(name)
            else:
                p = imgui.get_cursor_pos()
                imgui.dummy(imgui.ImVec2(indent, 0))
                imgui.same_line()
                imgui.text(name)
                imgui.same_line(p.x + width)
                self._pin(pin_base + j, kind, r, color, side, name)
        imgui.pop_id()
        ed.end_node()

    def _pin(self, pid, kind, r, color, side, name) -> None:
        ed.begin_pin(ed.PinId(pid), kind)
        ed.pin_pivot_alignment(imgui.ImVec2(0.5, 0.5))
        ed.pin_pivot_size(imgui.ImVec2(0, 0))
        tl = imgui.get_cursor_screen_pos()
        h = imgui.get_text_line_height()
        imgui.dummy(imgui.ImVec2(2 * r + 2, h))
        c = imgui.ImVec2(tl.x + r + 1, tl.y + h / 2)
        dl = imgui.get_window_draw_list()
        dl.add_circle_filled(c, r, imgui.get_color_u32(imgui.ImVec4(*color)))
        ed.end_pin()
        # Items inside the editor are in canvas coordinates; record screen ones.
        mn, mx = ed.canvas_to_screen(imgui.get_item_rect_min()), ed.canvas_to_screen(imgui.get_item_rect_max())
        self.pin_rects[(side.lower(), name)] = (mn.x, mn.y, mx.x - mn.x, mx.y - mn.y)

    def _create(self, src, tgt) -> None:
        if not ed.begin_create(imgui.ImVec4(1, 1, 1, 1), 2.0):
            return
        s_id, e_id = ed.PinId(), ed.PinId()
        if ed.query_new_link(s_id, e_id) and s_id and e_id:
            ends = sorted([s_id.id(), e_id.id()])
            if PIN_A <= ends[0] < PIN_B <= ends[1]:
                a, b = src.names[ends[0] - PIN_A], tgt.names[ends[1] - PIN_B]
                imgui.set_tooltip(f"pair {a} -> {b}")
                if ed.accept_new_item(imgui.ImVec4(*style.OK), 2.0):
                    self.link(a, b)
            else:
                ed.reject_new_item(imgui.ImVec4(*style.ERROR), 2.0)
                imgui.set_tooltip("a pair links a joint of A to a joint of B")
        ed.end_create()

    def _delete(self) -> None:
        if not ed.begin_delete():
            return
        lid = ed.LinkId()
        doomed = []
        while ed.query_deleted_link(lid):
            if ed.accept_deleted_item():
                doomed.append(lid.id() - LINK)
        node = ed.NodeId()
        while ed.query_deleted_node(node):
            ed.reject_deleted_item()          # the skeletons themselves stay
        ed.end_delete()
        doomed = [k for k in doomed if 0 <= k < len(self.panel.pairs)]
        if doomed:
            self.unlink(doomed)

    # ------------------------------------------------------------- edits
    def link(self, a: str, b: str) -> bool:
        """Pair A joint ``a`` with B joint ``b`` (replacing ``a``'s pair)."""
        p = self.panel
        new = [q for q in p.pairs if q[0] != a] + [(a, b)]
        return p.edit_pairs(f"pair {a} -> {b}", new)

    def unlink(self, indices) -> bool:
        p = self.panel
        drop = set(indices)
        names = ", ".join(f"{p.pairs[k][0]} -> {p.pairs[k][1]}" for k in sorted(drop))
        return p.edit_pairs(f"unpair {names}", [q for k, q in enumerate(p.pairs) if k not in drop])
