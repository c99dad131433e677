"""ui/state.py: the one UI state and its session-changed event (no GL needed)."""
from __future__ import annotations

from pathlib import Path

from morphplayer.ui.state import SessionChange, UIState


def test_listeners_see_the_new_state_in_order():
    st = UIState()
    seen = []
    st.on_session_changed(lambda c: seen.append(("first", c, st.session)))
    st.on_session_changed(lambda c: seen.append(("second", c, st.session)))
    a, b = object(), object()
    st.set_session(a, "x/s.scene.json")
    st.set_session(b)
    st.characters_changed()
    assert [s[0] for s in seen] == ["first", "second"] * 3
    assert [s[1] for s in seen[::2]] == [SessionChange(a, None, True), SessionChange(b, a, True),
                                          SessionChange(b, b, False)]
    assert all(s[2] is s[1].session for s in seen)   # the state already holds it
    assert st.session is b and st.scene_path is None


def test_scene_path_kept_as_a_path():
    st = UIState()
    st.set_session(object(), "a/b.scene.json")
    assert st.scene_path == Path("a/b.scene.json")
