"""Player layer: the live :class:`Session` (assets, settings, clock; ``evaluate(t) -> Frame``),
the single-clip :class:`~.clip_session.ClipSession`, the one protocol both speak
(:mod:`.protocol`) and the scene file they load.  Imports core and io only, never GL or UI code."""
from .session import Character, CharacterFrame, Frame, FrameBatch, Session, TransitionSettings, looks_like_loop
from .scene import SCENE_KEYS, Key, add_keys, load_session, parse_scene, read_scene, session_from_files

__all__ = ["Session", "Character", "TransitionSettings", "Frame", "FrameBatch", "CharacterFrame",
           "looks_like_loop", "SCENE_KEYS", "Key", "add_keys", "read_scene", "parse_scene", "load_session",
           "session_from_files"]
