"""The map file's optional ``limits`` entry: joint limits given by hand.

Format (degrees; every key of a joint optional)::

    "limits": {
      "LeftLeg":  {"swing": 75, "axis": [0, -0.5, 0.87], "twist": [-5, 5], "soft": 8},
      "LeftArm":  {"swing": 100}
    }

Each member names a joint of the map's *target* (the skeleton the motion is
retargeted onto): ``swing`` the half-angle of the cone the bone may point in
(0 < swing <= 180), about ``axis`` -- a direction in the joint's own frame,
the one its child offsets are given in (default: the bone's rest
direction); ``twist`` ``[lo, hi]`` the turn about the bone, relative to the
rest pose (-180 <= lo <= hi <= 180); ``soft`` the soft margin past both
(default 10, 0 < soft <= 90): a rotation past the range approaches
``range + soft`` smoothly (:mod:`morphplayer.core.joint_limits`).  A joint
given here replaces the limits derived from the target's own clips; the
others keep theirs.

Errors name the file and the line of the joint's entry (or of ``"limits"``).
"""
from __future__ import annotations

import json
import math
import re

from ..errors import InputError
from .textfile import parse_json, read_small_text

__all__ = ["read_map_limits", "parse_map_limits", "check_limits_doc"]

_KEYS = ("swing", "axis", "twist", "soft")
_MAX_BYTES = 16 << 20  # as io.mapfile's: the same files


def _line(text: str, pos: int) -> int:
    return text.count("\n", 0, pos) + 1


def _member_lines(text: str, key: str) -> tuple:
    """``(line of "key", {member: line})`` for the top-level object ``"key": {...}``
    (members found with json's own decoder, so nested objects are skipped whole)."""
    m = re.search(r'"' + re.escape(key) + r'"\s*:\s*', text)
    if not m:
        return None, {}
    key_line = _line(text, m.start())
    pos = m.end()
    if pos >= len(text) or text[pos] != "{":
        return key_line, {}
    dec = json.JSONDecoder()
    ws = re.compile(r"[\s,]*")
    out = {}
    pos += 1
    try:
        while True:
            pos = ws.match(text, pos).end()
            if pos >= len(text) or text[pos] == "}":
                return key_line, out
            name, end = dec.raw_decode(text, pos)
            out.setdefault(name, _line(text, pos))
            colon = re.compile(r"\s*:\s*").match(text, end)
            _, pos = dec.raw_decode(text, colon.end())
    except (ValueError, AttributeError):
        return key_line, out


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def check_limits_doc(doc: dict, text: str, path) -> dict:
    """The checked ``limits`` entry of a parsed map ``doc`` (``{joint: {key:
    value}}`` with floats, ``{}`` when absent); :class:`InputError` ``FILE:LINE``
    for anything malformed."""
    if "limits" not in doc:
        return {}
    v = doc["limits"]
    key_line, lines = _member_lines(text, "limits")
    if not isinstance(v, dict):
        raise InputError(path, f'"limits" must be an object {{"joint": {{"swing": deg, "twist": [lo, hi]}}}}, '
                               f"found {type(v).__name__}", key_line)
    out = {}
    for name, e in v.items():
        ln = lines.get(name, key_line)

        def bad(what):
            raise InputError(path, f"limits for {name!r}: {what}", ln)
        if not name:
            bad("empty joint name")
        if not isinstance(e, dict):
            bad(f"must be an object with {', '.join(_KEYS)}, found {json.dumps(e)[:40]}")
        unknown = [k for k in e if k not in _KEYS]
        if unknown:
            bad(f"unknown key {unknown[0]!r} (keys: {', '.join(_KEYS)})")
        spec = {}
        if "swing" in e:
            s = e["swing"]
            if not (_number(s) and 0 < s <= 180):
                bad(f'"swing" must be a cone half-angle in degrees, 0 < swing <= 180, found {json.dumps(s)[:40]}')
            spec["swing"] = float(s)
        if "axis" in e:
            a = e["axis"]
            if not (isinstance(a, list) and len(a) == 3 and all(_number(x) for x in a)
                    and any(x != 0 for x in a)):
                bad(f'"axis" must be a non-zero direction [x, y, z], found {json.dumps(a)[:40]}')
            spec["axis"] = [float(x) for x in a]
        if "twist" in e:
            t = e["twist"]
            if not (isinstance(t, list) and len(t) == 2 and all(_number(x) for x in t)
                    and -180 <= t[0] <= t[1] <= 180):
                bad(f'"twist" must be [lo, hi] degrees with -180 <= lo <= hi <= 180, found {json.dumps(t)[:40]}')
            spec["twist"] = [float(x) for x in t]
        if "soft" in e:
            s = e["soft"]
            if not (_number(s) and 0 < s <= 90):
                bad(f'"soft" must be degrees, 0 < soft <= 90, found {json.dumps(s)[:40]}')
            spec["soft"] = float(s)
        if "swing" not in spec and "twist" not in spec:
            bad('gives neither "swing" nor "twist"')
        out[name] = spec
    return out


def parse_map_limits(text: str, path="<map>") -> dict:
    """The checked ``limits`` of mapping-file text (see module docstring)."""
    doc = parse_json(text, path)
    return check_limits_doc(doc, text, path) if isinstance(doc, dict) else {}


def read_map_limits(path) -> dict:
    """The checked ``limits`` of a mapping file (``{}`` when it has none)."""
    return parse_map_limits(read_small_text(path, _MAX_BYTES, "mapping file"), path)


def limit_lines(path) -> dict:
    """``{joint: line}`` of a mapping file's ``limits`` members (messages)."""
    return _member_lines(read_small_text(path, _MAX_BYTES, "mapping file"), "limits")[1]
