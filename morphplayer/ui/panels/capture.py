from __future__ import annotations

from imgui_bundle import imgui

from .base import Panel


class CapturePanel(Panel):
    title = "Capture"

    def draw(self) -> None:
        if self.begin():
            imgui.text_disabled("(to do)")
        imgui.end()

    def open_scene_dialog(self):
        pass

    def save_scene_dialog(self):
        pass

    def dropped(self, paths):
        pass
