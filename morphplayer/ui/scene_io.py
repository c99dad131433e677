"""Adapter between the UI and the player's Session (filled in when it lands)."""
from __future__ import annotations


def load_session(path):
    raise NotImplementedError


def meshes(session) -> dict:
    return {}


def render_frame(session, handles):
    return None


def bounds(session):
    return None


def overlay_lines(session):
    return []


def camera_settings(session):
    return None


def frame_rate(session):
    return 30.0


def weight_at(session, t):
    return None


def transition_window(session):
    return None


def weight_curve(session, n):
    return None


def save_scene(app, path):
    raise NotImplementedError
