"""A file-name field with Browse / Load / Save, used by several panels.

Browse opens the system's file dialog through imgui-bundle's portable file
dialogs, which run the dialog as a separate process (zenity, kdialog, the
Windows / macOS dialogs): the frame loop polls it and never waits.  Where
no dialog program exists the path can still be typed (or a file dropped on
the window).
"""
from __future__ import annotations

import shutil
import sys

from imgui_bundle import imgui


def display_path(p) -> str:
    """``p`` relative to the working directory when inside it (short, and the
    same on every checkout), else as given."""
    import os
    from pathlib import Path
    try:
        rel = os.path.relpath(Path(p).resolve(), Path.cwd())
    except ValueError:      # another drive (Windows)
        return str(p)
    return str(p) if rel.startswith("..") else rel


_DIALOGS: list = []


def dialogs_available() -> bool:
    """Whether a system file dialog can be shown (looked up once)."""
    if not _DIALOGS:
        _DIALOGS.append(sys.platform in ("win32", "darwin")
                        or any(shutil.which(p) for p in ("zenity", "kdialog", "matedialog", "qarma")))
    return _DIALOGS[0]


class FileField:
    """``[path.........] [Browse] [Load] [Save]`` on one line.

    name: id (and label) of the field; filters: ``("Scenes (*.json)", ["*.json"])``
    style pairs for the dialog.
    """

    def __init__(self, app, name: str, filter_label: str, patterns: list):
        self.app = app
        self.name = name
        self.path = ""
        self.filters = [filter_label, " ".join(patterns), "All files", "*"]
        self._dialog = None
        self._dialog_kind = None

    def draw(self, load=None, save=None, width_buttons: int | None = None) -> None:
        self._poll(load, save)
        n = (1 if load else 0) + (1 if save else 0) + (1 if dialogs_available() else 0)
        bw = 52.0 * self.app.scale
        sp = imgui.get_style().item_spacing.x
        imgui.set_next_item_width(max(imgui.get_content_region_avail().x - n * (bw + sp), 60.0))
        _, self.path = imgui.input_text_with_hint(f"##{self.name}path", f"{self.name} file", self.path)
        if dialogs_available():
            imgui.same_line()
            if imgui.button(f"...##{self.name}", imgui.ImVec2(bw, 0)) and self._dialog is None:
                self.browse("load" if load else "save")
        if load:
            imgui.same_line()
            if imgui.button(f"Load##{self.name}", imgui.ImVec2(bw, 0)):
                self._run(load)
        if save:
            imgui.same_line()
            if imgui.button(f"Save##{self.name}", imgui.ImVec2(bw, 0)):
                self._run(save)

    def _run(self, fn) -> None:
        p = self.path.strip()
        if not p:
            self.app.report(f"type a {self.name} file name first (or use ...)")
            return
        fn(p)

    def browse(self, kind: str) -> None:
        from imgui_bundle import portable_file_dialogs as pfd
        try:
            if kind == "load":
                self._dialog = pfd.open_file(f"Open {self.name} file", self.path, self.filters)
            else:
                self._dialog = pfd.save_file(f"Save {self.name} file", self.path, self.filters)
            self._dialog_kind = kind
        except Exception as e:  # noqa: BLE001
            self._dialog = None
            self.app.report(e, "file dialog")

    def _poll(self, load, save) -> None:
        if self._dialog is None or not self._dialog.ready(0):
            return
        res = self._dialog.result()
        kind, self._dialog = self._dialog_kind, None
        path = res[0] if isinstance(res, list) and res else res if isinstance(res, str) else ""
        if not path:
            return
        self.path = path
        fn = load if kind == "load" else save
        if fn is not None:
            fn(path)
