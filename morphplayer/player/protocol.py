"""The one player protocol, and the queries that read either session the same way.

Two classes implement it: the morph :class:`~.session.Session` and the
single-clip :class:`~.clip_session.ClipSession`.  The UI and ``render`` talk
only to it (``render`` by duck typing, since it imports nothing from the
player).  :class:`PlayerSession` states it; the functions below are the
questions the panels ask of a session (names, the map's direction, a
character's facts), written once for both kinds, with the few places where
the kinds really differ (a morph's names and alignment pose, its map checked
against the meta-skeleton) said in one spot each.
"""
from __future__ import annotations

from pathlib import Path
from typing import Protocol, runtime_checkable

__all__ = ["PlayerSession", "is_morph", "mapping", "motions", "skeletons", "display_name", "character_names",
           "check_mapping", "apply_mapping", "twists", "set_twist", "character_info", "placement_info",
           "align_info", "UNIT_CHOICES", "UP_CHOICES", "camera_settings", "frame_rate", "overlay_lines"]


@runtime_checkable
class PlayerSession(Protocol):
    """What every session offers (shapes in each implementation's docs).

    - ``duration``, ``fps``: the timeline's length (s) and display rate; the
      clock intents of :class:`~.clock.Clock` (``time``, ``play``, ``pause``,
      ``seek``, ``step``, ``set_speed``, ``set_loop``, ``advance``);
    - ``evaluate(t)``: the poses at time ``t`` (a morph ``Frame``, a ``ClipFrame``);
    - ``characters``, ``character(key)``; ``meshes``: ``{key: SkinnedMesh}`` to upload;
    - ``bounds(times, samples, relative)``: ``(lo, hi)`` world box of what is
      drawn (None: nothing), for framing;
    - ``is_morph``; ``mapping``, ``map_sides``, ``set_map``, ``set_twist``;
    - ``camera``, ``view``: the scene file's saved camera and view options;
      ``path``, ``specs``, ``mesh_files``, ``morph``: the files it came from.
    """
    is_morph: bool
    duration: float
    fps: float
    mapping: object
    camera: dict
    view: dict
    specs: dict
    mesh_files: dict
    morph: str | None
    map_sides: tuple

    @property
    def characters(self): ...

    @property
    def meshes(self) -> dict: ...

    def character(self, key): ...

    def evaluate(self, t=None): ...

    def bounds(self, times=None, samples: int = 9, relative: bool = False): ...

    def set_map(self, mapping): ...

    def set_twist(self, joint: str, degrees: float): ...

    def seek(self, t: float): ...


def is_morph(session) -> bool:
    """Whether ``session`` morphs (a :class:`~.session.Session`) rather than
    plays single clips; False for no session."""
    return bool(getattr(session, "is_morph", False))


def mapping(session):
    """The session's current (valid) :class:`~morphplayer.core.correspondence.Mapping`, or None."""
    return getattr(session, "mapping", None)


def motions(session):
    """``(source motion, target motion or None)`` in the map's direction
    (the correspondence panel lists the map's source on the left)."""
    src, tgt = (session.character(k) for k in session.map_sides)
    return src.motion, (tgt.motion if tgt is not None else None)


def skeletons(session):
    """``(source skeleton, target skeleton or None)`` in the map's direction."""
    ms, mt = motions(session)
    return ms.skeleton, (mt.skeleton if mt is not None else None)


def _stem(spec) -> str:
    return Path(str(spec).split("#")[0]).stem


def display_name(session, key: str) -> str:
    """A character's label: a morph character's scene name, else its motion
    file's stem (else the clip's own name); "" for no such character."""
    c = session.character(key)
    if c is None:
        return ""
    if not is_morph(session):
        return _stem(session.specs.get(key, key))
    if c.name and c.name not in ("a", "b"):
        return c.name
    spec = session.specs.get(key)
    if spec:
        return _stem(spec)
    return c.motion.name or key.upper()


def character_names(session) -> tuple:
    """Display names of the map's source and target characters ("" for none)."""
    return tuple(display_name(session, k) for k in session.map_sides)


def check_mapping(session, m) -> None:
    """Raise the core's MappingError if ``m`` cannot be the session's map:
    binding (names, many-to-many, crossed ancestry) and, for a morph, the
    meta-skeleton (pairs that nest differently) -- what ``set_map`` checks,
    without building the rig."""
    if is_morph(session):
        from ..core.meta_skeleton import bind_for_morph, build_meta_skeleton, morph_alignment
        bound, side = bind_for_morph(m, session.a.motion.skeleton, session.b.motion.skeleton)
        build_meta_skeleton(morph_alignment(bound), side)
    else:
        from ..core.correspondence import bind_mapping
        src, tgt = skeletons(session)
        bind_mapping(m, src, tgt)


def apply_mapping(session, m) -> None:
    """Make ``m`` the session's map (MappingError if refused; nothing changes then)."""
    session.set_map(m)


def twists(session) -> dict:
    """``{target joint: degrees}`` of the map's twists (empty without a map)."""
    m = mapping(session)
    return dict(m.twist) if m is not None else {}


def set_twist(session, joint: str, degrees: float) -> None:
    session.set_twist(joint, float(degrees))


def character_info(session, key: str) -> dict | None:
    """``{"name", "joints", "frames", "fps", "duration", "mesh", "loop", "skeleton"}`` or None."""
    c = session.character(key)
    if c is None:
        return None
    m = c.motion
    return {"name": display_name(session, key), "joints": m.skeleton.num_joints, "frames": m.num_frames,
            "fps": m.fps, "duration": m.duration, "mesh": c.mesh is not None,
            "loop": bool(getattr(c, "loop", False)), "skeleton": m.skeleton}


UNIT_CHOICES = ("auto", "m", "dm", "cm", "mm", "inch", "cmu")
UP_CHOICES = ("auto", "Y", "Z")


def placement_info(session, key: str) -> dict | None:
    """Character ``key``'s units and up axis: ``{"units", "up"}`` the settings
    (``"auto"`` or a value), ``"unit"``, ``"up_axis"``, ``"scale"`` what they
    resolved to, ``"summary"`` how they were chosen; None when not recorded."""
    p = getattr(session.character(key), "placement", None)
    if p is None:
        return None
    return {"units": p.asked[0], "up": p.asked[1], "unit": p.unit, "up_axis": p.up, "scale": p.scale,
            "summary": p.summary()}


def align_info(session, key: str) -> dict | None:
    """Character ``key``'s alignment pose: ``{"setting"}`` (``"rest"``,
    ``"auto"``, a frame, or None for the map's), ``"frame"`` (the frame used,
    None for the rest pose), ``"note"``, ``"frames"``; None for single clips
    (nothing is aligned)."""
    if not is_morph(session):
        return None
    c = session.character(key)
    return {"setting": c.align_pose, "frame": c.align_frame, "note": c.align_note,
            "frames": c.base_motion.num_frames}


def camera_settings(session) -> dict | None:
    return dict(session.camera or {})


def frame_rate(session) -> float:
    return float(getattr(session, "fps", 30.0))


def overlay_lines(session) -> list:
    """The viewport's text: the time, and what plays (the morph's weight, or
    which figures play a retargeted clip)."""
    lines = [f"t = {session.time:.2f} s"]
    if is_morph(session):
        f_w = session.weight_at(session.time)
        names = [display_name(session, "a"), display_name(session, "b")]
        what = names[0] if f_w <= 0 else names[1] if f_w >= 1 else f"{names[0]} -> {names[1]}"
        lines.append(f"{what}   w = {f_w:.2f}")
    else:
        moved = [f"{display_name(session, c.key)} plays {Path(c.retarget[0]).name}"
                 f"{'#' + c.retarget[1] if c.retarget[1] else ''} retargeted"
                 for c in session.characters if getattr(c, "retarget", None) is not None]
        lines.append(f"preview: {'; '.join(moved)}" if moved else "preview: each character plays its own motion")
    return lines
