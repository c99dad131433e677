"""The Transition panel's *contacts* checkbox turns the player's foot contacts
off and on; the timeline draws the contacts it plants."""
import pytest

from morphplayer.ui.testing import center

pytestmark = pytest.mark.usefixtures("demo_scene")
SIZE = (1280, 720)


def test_the_checkbox_toggles_the_contacts(make_ui):
    ui, d = make_ui(SIZE)
    s, panel = ui.app.session, ui.app.panels["transition"]
    assert s.contacts and "contacts" in panel.rects
    d.click(*center(panel.rects["contacts"]))
    assert not s.contacts, ui.app.last_error
    d.click(*center(panel.rects["contacts"]))
    assert s.contacts
    assert s.contact_track() is not None and s.contact_track().spans
