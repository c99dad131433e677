"""Fonts, colours and sizes of the player's UI (one place, so the window and
the offscreen captures look the same)."""
from __future__ import annotations

from pathlib import Path

import imgui_bundle
from imgui_bundle import imgui

from ..render.frame import A_COLOR, B_COLOR  # noqa: F401 - one source for UI and captures

FONT_SIZE = 15.0
FONT_FILE = Path(imgui_bundle.__file__).parent / "assets" / "fonts" / "Roboto" / "Roboto-Regular.ttf"

ERROR = (0.95, 0.33, 0.30, 1.0)
WARN = (0.95, 0.75, 0.30, 1.0)
OK = (0.45, 0.85, 0.45, 1.0)
MUTED = (0.62, 0.64, 0.68, 1.0)
WINDOW_COLOR = (0.95, 0.62, 0.20, 0.28)
CONTACT_COLOR = (0.45, 0.85, 0.55, 0.85)  # planted foot contacts on the timeline
WINDOW_BG = (0.135, 0.14, 0.15, 1.0)


def setup(scale: float = 1.0) -> None:
    """Load the UI font and set the style; ``scale`` is the monitor's content
    scale (HiDPI), applied to sizes and the font."""
    io = imgui.get_io()
    if FONT_FILE.exists():
        io.fonts.add_font_from_file_ttf(str(FONT_FILE), FONT_SIZE)
    else:  # a build of imgui-bundle without its assets: imgui's own font
        io.fonts.add_font_default()
    imgui.style_colors_dark()
    st = imgui.get_style()
    st.window_rounding = 3.0
    st.frame_rounding = 3.0
    st.grab_rounding = 3.0
    st.tab_rounding = 3.0
    st.window_border_size = 1.0
    st.frame_padding = (6.0, 4.0)
    st.item_spacing = (7.0, 5.0)
    st.window_padding = (8.0, 8.0)
    st.scrollbar_size = 13.0
    st.font_size_base = FONT_SIZE
    if scale != 1.0:
        st.scale_all_sizes(scale)
        st.font_scale_dpi = scale
    C = imgui.Col_
    for idx, col in ((C.window_bg, WINDOW_BG),
                     (C.child_bg, (0.115, 0.12, 0.13, 1.0)),
                     (C.popup_bg, (0.12, 0.125, 0.135, 0.98)),
                     (C.frame_bg, (0.215, 0.225, 0.245, 1.0)),
                     (C.frame_bg_hovered, (0.27, 0.29, 0.32, 1.0)),
                     (C.frame_bg_active, (0.30, 0.33, 0.38, 1.0)),
                     (C.table_row_bg_alt, (1.0, 1.0, 1.0, 0.035)),
                     (C.title_bg_active, (0.16, 0.22, 0.30, 1.0)),
                     (C.tab_selected, (0.26, 0.46, 0.72, 1.0)),
                     (C.tab_dimmed_selected, (0.20, 0.30, 0.44, 1.0)),
                     (C.header, (0.22, 0.34, 0.50, 0.70))):
        st.set_color_(idx, imgui.ImVec4(*col))
