"""The JSON mapping file (DESIGN.md) <-> :class:`~morphplayer.core.correspondence.Mapping`.

Format::

    {"source": "dog.bvh", "target": "man.bvh",
     "pairs": [["Hips", "Hips"], ["Spine", "LowerBack"]],
     "twist": {"LeftHand": 90.0},
     "align_pose": {"source": "auto", "target": 12}}

``pairs`` are ``[source joint, target joint]`` (a joint may be in several:
one-to-many or many-to-one, :mod:`morphplayer.core.correspondence`, which
refuses what does not bind, naming the pair's line); ``twist`` (optional) is degrees
about the target bone axis; ``source``/``target`` (optional) say what the map
was made for.  A ``confidence`` list parallel to ``pairs`` (written by
automatic suggestion) is kept when present.  ``align_pose`` (optional): the
pose each side aligns on, ``"rest"``, ``"auto"`` or a frame index
(:mod:`morphplayer.core.pose_choice`), per side (``"source"``/``"target"``)
or one value for both.  ``limits`` (optional): joint limits of target joints
by hand, ``{"LeftLeg": {"swing": 75, "axis": [x, y, z], "twist": [lo, hi],
"soft": 8}}`` in degrees (:mod:`.map_limits` reads and checks it; those
joints' limits replace the ones derived from the target's own clips).

Errors name the file and the line: JSON syntax errors their own line, a
malformed pair the line the pair starts on (found by re-scanning the text with
``json``'s own decoder, since ``json.loads`` keeps no positions).
"""
from __future__ import annotations

import json
import math
import re
from pathlib import Path

from ..core.correspondence import Mapping
from ..errors import InputError, atomic_write
from .map_limits import check_limits_doc
from .textfile import parse_json, read_small_text

__all__ = ["read_mapfile", "parse_mapfile", "write_mapfile", "format_mapfile"]

MAX_BYTES = 16 << 20  # a map of 100k pairs is ~4 MB; more is not a map


def _line(text: str, pos: int) -> int:
    return text.count("\n", 0, pos) + 1


def _array_item_lines(text: str, key: str) -> list | None:
    """1-based line of each element of the top-level array ``"key": [...]``, or None."""
    m = re.search(r'"' + re.escape(key) + r'"\s*:\s*\[', text)
    if not m:
        return None
    dec = json.JSONDecoder()
    pos, out = m.end(), []
    ws = re.compile(r"[\s,]*")
    # Lines counted from the previous element, not from the file's start:
    # linear in the file (30k pairs took 15 s counted from the start each time).
    line, counted = _line(text, pos), pos
    try:
        while True:
            pos = ws.match(text, pos).end()
            if pos >= len(text) or text[pos] == "]":
                return out
            line += text.count("\n", counted, pos)
            counted = pos
            out.append(line)
            _, pos = dec.raw_decode(text, pos)
    except ValueError:
        return None


def _object_key_lines(text: str, key: str) -> dict:
    """``{member name: line}`` for the top-level object ``"key": {...}`` (best effort)."""
    m = re.search(r'"' + re.escape(key) + r'"\s*:\s*\{', text)
    if not m:
        return {}
    end = text.find("}", m.end())
    out = {}
    for km in re.finditer(r'"((?:[^"\\]|\\.)*)"\s*:', text[m.end():end if end >= 0 else len(text)]):
        try:
            name = json.loads(f'"{km.group(1)}"')
        except ValueError:
            continue
        out.setdefault(name, _line(text, m.end() + km.start()))
    return out


def read_mapfile(path) -> Mapping:
    """Read a mapping file; :class:`InputError` (``FILE:LINE: what``) if malformed."""
    path = Path(path)
    text = read_small_text(path, MAX_BYTES, "mapping file")
    return parse_mapfile(text, path)


def parse_mapfile(text: str, path="<map>") -> Mapping:
    """Parse mapping-file text; ``path`` is used in messages and kept on the Mapping."""
    doc = parse_json(text, path)
    if not isinstance(doc, dict):
        raise InputError(path, f"expected a JSON object with \"pairs\", found {type(doc).__name__}", 1)
    if "pairs" not in doc:
        raise InputError(path, 'no "pairs" list (expected {"pairs": [["source joint", "target joint"], ...]})', 1)
    pairs = doc["pairs"]
    key_line = _line(text, max(text.find('"pairs"'), 0))
    if not isinstance(pairs, list):
        raise InputError(path, f'"pairs" must be a list of [source, target] pairs, found {type(pairs).__name__}',
                         key_line)
    lines = _array_item_lines(text, "pairs")
    if lines is not None and len(lines) != len(pairs):
        lines = None  # a duplicated "pairs" key or odd layout: better no lines than wrong ones
    out = []
    for k, p in enumerate(pairs):
        ln = lines[k] if lines else key_line
        if not (isinstance(p, list) and len(p) == 2 and all(isinstance(x, str) for x in p)):
            raise InputError(path, f"pair {k + 1} must be [\"source joint\", \"target joint\"], "
                                   f"found {json.dumps(p)[:60]}", ln)
        if not p[0] or not p[1]:
            raise InputError(path, f"pair {k + 1} has an empty joint name", ln)
        out.append((p[0], p[1]))
    twist = doc.get("twist", {}) or {}
    twist_lines = _object_key_lines(text, "twist")
    if not isinstance(twist, dict):
        raise InputError(path, f'"twist" must be an object {{"joint": degrees}}, found {type(twist).__name__}',
                         _line(text, max(text.find('"twist"'), 0)))
    for name, deg in twist.items():
        if isinstance(deg, bool) or not isinstance(deg, (int, float)) or not math.isfinite(deg):
            raise InputError(path, f"twist for {name!r} must be a finite number of degrees, found {deg!r}",
                             twist_lines.get(name))
    hints = {}
    for key in ("source", "target"):
        v = doc.get(key)
        if v is not None and not isinstance(v, str):
            raise InputError(path, f'"{key}" must be a file name (string), found {type(v).__name__}',
                             _line(text, max(text.find(f'"{key}"'), 0)))
        hints[key] = v
    align = _align_pose(doc, text, path)
    check_limits_doc(doc, text, path)  # refused here, in every command; read by map_limits
    conf = doc.get("confidence")
    if conf is not None:
        if not (isinstance(conf, list) and len(conf) == len(out)
                and all(isinstance(c, (int, float)) and not isinstance(c, bool) and 0 <= c <= 1 for c in conf)):
            raise InputError(path, f'"confidence" must list one number in 0..1 per pair ({len(out)})',
                             _line(text, max(text.find('"confidence"'), 0)))
    return Mapping(tuple(out), dict(twist), hints["source"], hints["target"],
                   tuple(conf) if conf is not None else None, str(path), tuple(lines) if lines else None,
                   twist_lines, align)


def _align_pose(doc, text, path):
    """The optional ``align_pose`` entry -> ``{"source"|"target": setting}`` or None."""
    if "align_pose" not in doc:
        return None
    from ..core.pose_choice import parse_align_pose
    v = doc["align_pose"]
    line = _line(text, max(text.find('"align_pose"'), 0))
    items = v.items() if isinstance(v, dict) else (("source", v), ("target", v))
    out = {}
    for side, val in items:
        if side not in ("source", "target"):
            raise InputError(path, f'"align_pose" keys are "source" and "target", not {side!r}', line)
        if isinstance(val, bool) or not isinstance(val, (str, int)):
            raise InputError(path, f'"align_pose" {side}: must be "rest", "auto" or a frame index, '
                                   f'found {json.dumps(val)[:40]}', line)
        try:
            out[side] = parse_align_pose(val)
        except ValueError as e:
            raise InputError(path, f'"align_pose" {side}: {e}', line) from None
    return out


def format_mapfile(mapping: Mapping) -> str:
    """Mapping-file text: one pair a line, so people can edit and diff it."""
    parts = ["{"]
    if mapping.source is not None:
        parts.append(f'  "source": {json.dumps(mapping.source)},')
    if mapping.target is not None:
        parts.append(f'  "target": {json.dumps(mapping.target)},')
    body = ",\n".join(f"    [{json.dumps(a)}, {json.dumps(b)}]" for a, b in mapping.pairs)
    parts.append('  "pairs": [' + ("\n" + body + "\n  " if body else "") + "]")
    if mapping.twist:
        parts[-1] += ","
        parts.append('  "twist": ' + json.dumps({k: float(v) for k, v in mapping.twist.items()}))
    if mapping.align_pose:
        parts[-1] += ","
        parts.append('  "align_pose": ' + json.dumps(dict(mapping.align_pose)))
    if mapping.confidence is not None:
        parts[-1] += ","
        parts.append('  "confidence": [' + ", ".join(f"{c:.3f}" for c in mapping.confidence) + "]")
    parts.append("}")
    return "\n".join(parts) + "\n"


def write_mapfile(path, mapping: Mapping) -> None:
    """Write ``mapping`` as a mapping file, atomically."""
    text = format_mapfile(mapping)
    with atomic_write(path, "w") as f:
        f.write(text)
