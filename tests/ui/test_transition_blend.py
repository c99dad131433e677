"""The transition panel's blend choice (crossfade / inertialize)."""
import numpy as np
import pytest

from morphplayer.core.inertialize import shape_weight
from morphplayer.ui import transition_query
from morphplayer.ui.testing import center

pytestmark = pytest.mark.usefixtures("demo_scene")
SIZE = (1280, 720)


def test_picking_inertialize_in_the_combo(make_ui):
    ui, d = make_ui(SIZE)
    s, panel = ui.app.session, ui.app.panels["transition"]
    x, y, w, h = panel.rects["blend"]
    d.click(*center(panel.rects["blend"]))             # opens the list under the combo
    d.frames(2)
    d.click(x + 0.3 * w, y + h + 1.5 * h)              # its second row (rows about one combo high): inertialize
    d.frames(2)
    assert s.settings.blend == "inertialize", ui.app.last_error


def test_blend_choice(make_ui):
    ui, d = make_ui(SIZE)
    s, panel = ui.app.session, ui.app.panels["transition"]
    assert "blend" in panel.rects and transition_query.transition_settings(s)["blend"] == "crossfade"
    assert ui.app.set_transition(blend="inertialize")
    assert s.settings.blend == "inertialize" and s.inertial is not None
    assert transition_query.transition_settings(s)["blend"] == "inertialize"
    u = np.linspace(0, 1, 9)
    assert np.allclose(transition_query.weights(s, u), shape_weight(u, 1.0))  # the plot shows the figure's weight
    assert transition_query.transition_file_settings(s)["blend"] == "inertialize"
    s.seek(0.5 * sum(s.window))
    d.frames(2)
    assert ui.app.last_error is None or "blend" not in str(ui.app.last_error)
    # a bad value is refused and nothing changes
    assert not ui.app.set_transition(blend="dead")
    assert s.settings.blend == "inertialize"
    assert ui.app.set_transition(blend="crossfade") and s.inertial is None
