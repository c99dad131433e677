"""The player's panels, one module each; ``build_panels(app)`` makes them in
drawing order (the viewport first, so the 3D view of this frame is drawn
before the panels that overlay it)."""
from __future__ import annotations


def build_panels(app) -> dict:
    from .alignment import AlignmentPanel
    from .capture import CapturePanel
    from .characters import CharactersPanel
    from .correspondence import CorrespondencePanel
    from .playback import PlaybackPanel
    from .transition import TransitionPanel
    from .viewport import ViewportPanel
    return {
        "viewport": ViewportPanel(app),
        "correspondence": CorrespondencePanel(app),
        "alignment": AlignmentPanel(app),
        "characters": CharactersPanel(app),
        "transition": TransitionPanel(app),
        "capture": CapturePanel(app),
        "playback": PlaybackPanel(app),
    }
