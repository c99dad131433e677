"""Correspondence: which joints of A drive which joints of B (paper 3.1).

Two joint lists (A's, B's skeleton as indented trees) and the table of pairs.
Select one or more A joints and one B joint, press *Pair*: one pair per A
joint (several A joints on one B joint make a many-to-one pair).  *Unpair*
removes the pairs of the selected joints; the x on a row removes that pair.
*Suggest* fills the table from :func:`morphplayer.core.suggest.suggest_mapping`
with its confidences.  Load/save read and write the mapping file.

The table is a draft: every edit is validated with the core's
:func:`~morphplayer.core.correspondence.bind_mapping`, whose messages name
the pairs.  Pairs it refuses are shown red with the reason and the session
keeps the last valid map (the figure on screen does not break); when the
draft is valid again it is applied.  Each edit is one undo step.
"""
from __future__ import annotations

from pathlib import Path

from imgui_bundle import imgui

from ...core.correspondence import Mapping, MappingError
from .. import style
from ...player import protocol
from .base import Panel
from .files import FileField, display_path


def validate_pairs(pairs, check, suspects=()) -> tuple[dict, str | None]:
    """Which pairs are refused, and why: ``({pair index: reason}, general)``.

    ``check(mapping)`` raises the core's :class:`MappingError` for a map that
    does not fit (:func:`morphplayer.player.protocol.check_mapping`: binding,
    then the meta-skeleton).  The core stops at the first offending pair (it
    reports the pair's line, here its 1-based index), so that pair is set
    aside and the rest checked again until the remainder fits.  Where the
    error names an older pair while ``suspects`` (the pairs just added) are
    still in, the newest suspect is the one set aside: the edit, not the map
    that worked, is what the user has to fix.  ``general``: a message that
    concerns no single pair (an empty map, a map for other skeletons).
    """
    bad: dict = {}
    suspects = [k for k in suspects if 0 <= k < len(pairs)]
    for _ in range(len(pairs) + 1):
        live = [k for k in range(len(pairs)) if k not in bad]
        m = Mapping(tuple(pairs[k] for k in live), lines=tuple(k + 1 for k in live))
        try:
            check(m)
            return bad, None
        except MappingError as e:
            k = (e.line - 1) if e.line is not None else None
            open_suspects = [j for j in suspects if j not in bad]
            if k is not None and k not in suspects and open_suspects:
                k = open_suspects[-1]
            if k is None or not (0 <= k < len(pairs)) or k in bad:
                return bad, e.message
            bad[k] = e.message
    return bad, None


def _depths(skel) -> list:
    d = []
    for p in skel.parents.tolist():
        d.append(0 if p < 0 else d[p] + 1)
    return d


class CorrespondencePanel(Panel):
    title = "Correspondence"
    clip_lists = True    # build only the rows in view (off: every row; the tests compare the two)

    def __init__(self, app):
        super().__init__(app)
        self.pairs: list = []             # draft [(a name, b name)]
        self.confidence: dict = {}        # (a, b) -> 0..1 from suggestion
        self.invalid: dict = {}           # draft index -> reason
        self.general_error: str | None = None
        self.sel_a: set = set()
        self.sel_b: str | None = None
        self.filter = ""
        self.map_file = FileField(app, "map", "Mapping files (*.json)", ["*.json"])
        self._session_seen = None
        # Any change of the session (or of its characters, in place) starts the draft from its map again.
        app.state.on_session_changed(lambda change: setattr(self, "_session_seen", None))
        self.hints = (None, None)
        self._scroll_to = None
        self.view = "table"
        self.graph = None

    # ---------------------------------------------------------------- state
    def _sync(self) -> None:
        """Start from the session's map when the session changes."""
        s = self.session
        if s is self._session_seen:
            return
        self._session_seen = s
        self.sel_a, self.sel_b = set(), None
        m = protocol.mapping(s) if s is not None else None
        self.pairs = list(m.pairs) if m is not None else []
        self.confidence = dict(zip(m.pairs, m.confidence)) if m is not None and m.confidence else {}
        self.hints = (m.source, m.target) if m is not None else (None, None)
        self.invalid, self.general_error = {}, None
        if m is not None and m.path:
            self.map_file.path = display_path(m.path)

    def set_pairs(self, pairs, confidence=None, twist=None) -> None:
        """Make ``pairs`` the draft; apply it to the session when valid (with
        ``twist``, default: the current twists of joints still paired).
        This is what undo/redo replays."""
        s = self.session
        self.pairs = [tuple(p) for p in pairs]
        if confidence is not None:
            self.confidence = dict(confidence)
        current = set(protocol.mapping(s).pairs) if protocol.mapping(s) is not None else set()
        suspects = [k for k, p in enumerate(self.pairs) if p not in current]
        self.invalid, self.general_error = validate_pairs(
            self.pairs, lambda m: protocol.check_mapping(s, m), suspects)
        if self.invalid:
            self._scroll_to = min(self.invalid)       # show the first refused pair
        if not self.invalid and self.general_error is None:
            old = protocol.mapping(s)
            src_twist = (old.twist if old else {}) if twist is None else twist
            twist = {k: v for k, v in src_twist.items() if k in {b for _, b in self.pairs}}
            conf = tuple(self.confidence.get(p, 1.0) for p in self.pairs) if self.confidence else None
            m = Mapping(tuple(self.pairs), twist, self.hints[0], self.hints[1], conf)
            try:
                protocol.apply_mapping(s, m)
            except (MappingError, ValueError) as e:     # refused by the session: it keeps its map
                self.general_error = e.message if isinstance(e, MappingError) else str(e)

    def edit_pairs(self, label: str, new_pairs, confidence=None) -> bool:
        """An undoable edit of the draft; invalid pairs are reported, kept red."""
        old_pairs, old_conf = list(self.pairs), dict(self.confidence)
        new_pairs = [tuple(p) for p in new_pairs]
        new_conf = dict(confidence) if confidence is not None else dict(self.confidence)
        ok = self.app.edit(label, lambda: self.set_pairs(new_pairs, new_conf),
                           lambda: self.set_pairs(old_pairs, old_conf))
        if ok and (self.invalid or self.general_error):
            reasons = list(self.invalid.values()) or [self.general_error]
            self.app.report(f"{label}: {reasons[0]} (the map is not applied until this is fixed)")
        return ok

    # ---------------------------------------------------------------- actions
    def pair_selected(self) -> bool:
        if not self.sel_a or self.sel_b is None:
            self.app.report("select one or more joints of A and one joint of B, then Pair")
            return False
        src, _ = protocol.skeletons(self.session)
        order = {n: k for k, n in enumerate(src.names)}
        new = [p for p in self.pairs if p[0] not in self.sel_a]       # a source drives one target
        new += [(a, self.sel_b) for a in sorted(self.sel_a, key=lambda n: order.get(n, 0))]
        label = f"pair {', '.join(sorted(self.sel_a))} -> {self.sel_b}"
        ok = self.edit_pairs(label, new)
        if ok:
            self.sel_a, self.sel_b = set(), None
            if not self.invalid:
                self._scroll_to = len(self.pairs) - 1   # show the new pair
        return ok

    def unpair_selected(self) -> bool:
        new = [p for p in self.pairs if p[0] not in self.sel_a and p[1] != self.sel_b]
        if len(new) == len(self.pairs):
            return False
        return self.edit_pairs("unpair", new)

    def remove_pair(self, k: int) -> bool:
        a, b = self.pairs[k]
        return self.edit_pairs(f"unpair {a} -> {b}", self.pairs[:k] + self.pairs[k + 1:])

    def suggest(self) -> bool:
        from ...core.suggest import suggest_mapping
        ms, mt = protocol.motions(self.session)
        ok, sug = self.app.guarded("suggest", suggest_mapping, ms.skeleton, mt.skeleton if mt is not None else None,
                                   source_motion=ms, target_motion=mt, for_morph=True)
        if not ok:
            return False
        pairs = [(p.source, p.target) for p in sug]
        conf = {(p.source, p.target): p.confidence for p in sug}
        self.reasons = {(p.source, p.target): p.reason for p in sug}
        if not pairs:
            self.app.report("suggest: no joint of A has a confident partner in B")
            return False
        return self.edit_pairs(f"suggest ({len(pairs)} pairs)", pairs, conf)

    def load_map(self, path, background: bool = True) -> bool:
        """Read a map file (in the background: the frame loop never waits on
        the disk) and make it the draft; see :meth:`apply_loaded_map`."""
        from ...io.mapfile import read_mapfile
        name = Path(path).name
        if background:
            self.app.jobs.submit(f"load {name}", lambda job: read_mapfile(path),
                                 on_done=lambda m: self.apply_loaded_map(path, m),
                                 on_error=lambda e: self.app.report(e, f"load map {name}"))
            return True
        ok, m = self.app.guarded(f"load map {name}", read_mapfile, path)
        return ok and self.apply_loaded_map(path, m)

    def apply_loaded_map(self, path, m) -> bool:
        """A map read from ``path``: one undo step; pairs that do not fit are red
        (the session keeps its map); a map for other skeletons is refused."""
        s = self.session
        if s is None:
            self.app.report(f"{path}: open a scene before loading a map")
            return False
        bad, general = validate_pairs(list(m.pairs), lambda mm: protocol.check_mapping(s, mm))
        if general is not None and not bad:
            self.app.report(MappingError(path, general), "load map")   # other skeletons: keep the current map
            return False
        self.hints = (m.source, m.target)
        conf = dict(zip(m.pairs, m.confidence)) if m.confidence else {}
        old_pairs, old_conf = list(self.pairs), dict(self.confidence)
        old_twist = protocol.twists(s)
        ok = self.app.edit(f"load map {Path(path).name}",
                           lambda: self.set_pairs(list(m.pairs), conf, twist=m.twist),
                           lambda: self.set_pairs(old_pairs, old_conf, twist=old_twist))
        if ok:
            self.map_file.path = display_path(path)
            if self.invalid:
                self.app.report(f"{path}: {next(iter(self.invalid.values()))} (shown in red; not applied)")
        return ok

    def save_map(self, path, background: bool = True) -> bool:
        """Write the session's map (pairs, twists, confidences) to ``path``."""
        from ...io.mapfile import format_mapfile
        from ..scene_save import write_files
        if self.invalid or self.general_error:
            self.app.report("save map: the map has invalid pairs (red); fix them first")
            return False
        m = protocol.mapping(self.session)
        if m is None:
            self.app.report("save map: no map to save")
            return False
        ok, text = self.app.guarded("save map", format_mapfile, m)
        if not ok:
            return False
        files = [(Path(path), text)]
        if background:
            self.app.jobs.submit(f"save {Path(path).name}", lambda job: write_files(files),
                                 on_done=lambda _: self.app.info(f"saved {path}"),
                                 on_error=lambda e: self.app.report(e, "save map"))
            return True
        ok, _ = self.app.guarded(f"save map {Path(path).name}", write_files, files)
        if ok:
            self.app.info(f"saved {path}")
        return ok

    # ---------------------------------------------------------------- draw
    def draw(self) -> None:
        if self.begin():
            s = self.session
            if s is None or protocol.skeletons(s)[1] is None:
                imgui.text_disabled("Open a scene with two characters to pair their joints.")
            else:
                self._sync()
                self._draw(s)
        imgui.end()

    def _draw(self, s) -> None:
        src, tgt = protocol.skeletons(s)
        if imgui.button("Suggest"):
            self.suggest()
        self.remember("suggest")
        _tip("Fill the table from names, topology, symmetry and rest geometry")
        imgui.same_line()
        can_pair = bool(self.sel_a) and self.sel_b is not None
        imgui.begin_disabled(not can_pair)
        if imgui.button("Pair"):
            self.pair_selected()
        imgui.end_disabled()
        self.remember("pair")
        imgui.same_line()
        imgui.begin_disabled(not self.sel_a and self.sel_b is None)
        if imgui.button("Unpair"):
            self.unpair_selected()
        imgui.end_disabled()
        self.remember("unpair")
        imgui.same_line()
        if imgui.button("Clear"):
            self.edit_pairs("clear the map", [])
        imgui.same_line()
        self._status()
        if imgui.begin_tab_bar("##corrviews"):
            sel = imgui.begin_tab_item_simple("Table")
            self.remember("tab:table")
            if sel:
                self.view = "table"
                self._table_view(s, src, tgt)
                imgui.end_tab_item()
            sel = imgui.begin_tab_item_simple("Graph")
            self.remember("tab:graph")
            if sel:
                self.view = "graph"
                h = max(imgui.get_content_region_avail().y - imgui.get_frame_height_with_spacing() - 2, 80.0)
                imgui.begin_child("##graph", imgui.ImVec2(0, h))
                if self.graph is None:
                    from .graph import CorrespondenceGraph
                    self.graph = CorrespondenceGraph(self)
                self.graph.draw(s)
                imgui.end_child()
                imgui.end_tab_item()
            imgui.end_tab_bar()
        self.map_file.draw(load=self.load_map, save=self.save_map)

    def _table_view(self, s, src, tgt) -> None:
        imgui.set_next_item_width(-1)
        _, self.filter = imgui.input_text_with_hint("##filter", "filter joints", self.filter)
        self.remember("filter")
        avail = imgui.get_content_region_avail()
        list_h = max(avail.y * 0.48, 80.0)
        colw = (avail.x - imgui.get_style().item_spacing.x) / 2
        names = protocol.character_names(s)
        sides = s.map_sides          # the map's source is listed first
        mapped_a = {}
        mapped_b = {}
        for k, (a, b) in enumerate(self.pairs):
            mapped_a.setdefault(a, []).append((b, k))
            mapped_b.setdefault(b, []).append((a, k))
        color = {"a": style.A_COLOR, "b": style.B_COLOR}
        self._joint_list("A", names[0], src, mapped_a, colw, list_h, color[sides[0]], sides[0].upper())
        imgui.same_line()
        self._joint_list("B", names[1], tgt, mapped_b, colw, list_h, color[sides[1]], sides[1].upper())
        self._pairs_table()

    def _status(self) -> None:
        n = len(self.pairs)
        if self.general_error:
            imgui.text_colored(imgui.ImVec4(*style.ERROR), "not applied")
            _tip(self.general_error)
        elif self.invalid:
            imgui.text_colored(imgui.ImVec4(*style.ERROR), f"{len(self.invalid)} invalid")
            _tip("Red pairs are refused; the last valid map stays in use:\n"
                 + "\n".join(self.invalid.values()))
        else:
            many = len({b for _, b in self.pairs}) < n
            imgui.text_colored(imgui.ImVec4(*style.OK), f"{n} pairs" + (", many-to-one" if many else ""))

    def _joint_list(self, side, title, skel, mapped, w, h, color, label) -> None:
        """``side``: "A" for the map's source list, "B" for its target; ``label``
        the character's letter shown."""
        imgui.begin_child(f"##list{side}", imgui.ImVec2(w, h), imgui.ChildFlags_.borders)
        imgui.text_colored(imgui.ImVec4(*color), f"{label}: {title}")
        imgui.same_line()
        imgui.text_disabled(f"{skel.num_joints} joints")
        depth = _depths(skel)
        flt = self.filter.strip().lower()
        invalid_names = {self.pairs[k][0 if side == "A" else 1] for k in self.invalid}
        rows = [j for j, name in enumerate(skel.names) if not flt or flt in name.lower()]
        prefix = "src:" if side == "A" else "tgt:"
        shown = set()
        # Only the rows in view are built (issue 16: a list of every joint
        # cost ~0.5 ms of Python a frame each); the clipper keeps the list's
        # height, scrolling and pixels as they were.
        for r in _rows_in_view(len(rows), self.clip_lists):
            j = rows[r]
            name = skel.names[j]
            shown.add(name)
            sel = (name in self.sel_a) if side == "A" else (name == self.sel_b)
            partner = mapped.get(name)
            label = ("  " * depth[j] if not flt else "") + name
            if name in invalid_names:
                imgui.push_style_color(imgui.Col_.text, imgui.ImVec4(*style.ERROR))
            elif partner is None:
                imgui.push_style_color(imgui.Col_.text, imgui.ImVec4(*style.MUTED))
            else:
                imgui.push_style_color(imgui.Col_.text, imgui.get_style().color_(imgui.Col_.text))
            clicked, _ = imgui.selectable(f"{label}##{side}{j}", sel)
            imgui.pop_style_color()
            self.remember(f"{'src' if side == 'A' else 'tgt'}:{name}")
            if partner and imgui.is_item_hovered():
                imgui.set_tooltip("paired with " + ", ".join(p for p, _ in partner))
            if clicked:
                if side == "A":
                    if imgui.get_io().key_ctrl or imgui.get_io().key_shift:
                        self.sel_a ^= {name}
                    else:
                        self.sel_a = set() if sel and len(self.sel_a) == 1 else {name}
                else:
                    self.sel_b = None if sel else name
        for name in skel.names:      # rows not built this frame: no stale rectangle to click
            if name not in shown:
                self.rects.pop(prefix + name, None)
        imgui.end_child()

    def _pairs_table(self) -> None:
        flags = (imgui.TableFlags_.row_bg | imgui.TableFlags_.borders_inner_v | imgui.TableFlags_.scroll_y
                 | imgui.TableFlags_.sizing_stretch_prop)
        h = max(imgui.get_content_region_avail().y - imgui.get_frame_height_with_spacing() - 4, 60.0)
        if not imgui.begin_table("##pairs", 4, flags, imgui.ImVec2(0, h)):
            return
        imgui.table_setup_scroll_freeze(0, 1)
        imgui.table_setup_column("A joint", imgui.TableColumnFlags_.width_stretch, 1.0)
        imgui.table_setup_column("B joint", imgui.TableColumnFlags_.width_stretch, 1.0)
        imgui.table_setup_column("conf.", imgui.TableColumnFlags_.width_fixed, 38.0 * self.app.scale)
        imgui.table_setup_column("", imgui.TableColumnFlags_.width_fixed, 18.0 * self.app.scale)
        imgui.table_headers_row()
        count_b = {}
        for _, b in self.pairs:
            count_b[b] = count_b.get(b, 0) + 1
        remove = None
        reasons = getattr(self, "reasons", {})
        shown = set()
        for k in _rows_in_view(len(self.pairs), self.clip_lists, self._scroll_to):
            a, b = self.pairs[k]
            shown.add(k)
            imgui.table_next_row()
            bad = self.invalid.get(k)
            imgui.table_next_column()
            if self._scroll_to == k:
                imgui.set_scroll_here_y(0.5)
                self._scroll_to = None
            if bad:
                imgui.text_colored(imgui.ImVec4(*style.ERROR), a)
            else:
                imgui.text(a)
            self.remember(f"pair_row:{k}")
            if imgui.is_item_hovered() and (bad or (a, b) in reasons):
                imgui.set_tooltip(bad or reasons[(a, b)])
            imgui.table_next_column()
            text = b + ("  (many-to-one)" if count_b[b] > 1 else "")
            if bad:
                imgui.text_colored(imgui.ImVec4(*style.ERROR), text)
                if imgui.is_item_hovered():
                    imgui.set_tooltip(bad)
            else:
                imgui.text(text)
            imgui.table_next_column()
            c = self.confidence.get((a, b))
            if c is not None:
                col = style.OK if c >= 0.8 else style.WARN if c >= 0.5 else style.ERROR
                imgui.text_colored(imgui.ImVec4(*col), f"{c:.2f}")
            imgui.table_next_column()
            if imgui.small_button(f"x##rm{k}"):
                remove = k
            self.remember(f"remove:{k}")
        imgui.end_table()
        for k in range(len(self.pairs)):   # rows not built this frame: no stale rectangle to click
            if k not in shown:
                self.rects.pop(f"pair_row:{k}", None)
                self.rects.pop(f"remove:{k}", None)
        if remove is not None:
            self.remove_pair(remove)
        if self.invalid:
            k, why = next(iter(self.invalid.items()))
            imgui.text_colored(imgui.ImVec4(*style.ERROR), f"pair {k + 1}: {why}")
            self.remember("invalid_reason")


    def release(self) -> None:
        if self.graph is not None:
            self.graph.release()
            self.graph = None


def _rows_in_view(n: int, clip: bool = True, include: int | None = None):
    """Indices of the ``n`` rows of the current list to build this frame:
    with ``clip`` those in view (imgui's list clipper; the list keeps its
    height and scrolling, and rows out of view draw nothing either way),
    plus ``include`` (a row about to be scrolled to); else all of them.
    Consume it whole: the clipper ends with the loop."""
    if not clip:
        yield from range(n)
        return
    clipper = imgui.ListClipper()
    clipper.begin(n)
    if include is not None and 0 <= include < n:
        clipper.include_item_by_index(include)
    while clipper.step():
        yield from range(clipper.display_start, clipper.display_end)
    clipper.end()


def _tip(text: str) -> None:
    if imgui.is_item_hovered(imgui.HoveredFlags_.delay_short):
        imgui.set_tooltip(text)
