"""Reading small UTF-8 JSON/text files (map files, scene files) with one-line errors."""
from __future__ import annotations

import json
from pathlib import Path

from ..errors import InputError


def read_small_text(path, max_bytes: int, kind: str) -> str:
    """The text of ``path`` (UTF-8, BOM allowed); InputError naming the file
    when it is missing, a folder, unreadable, over ``max_bytes`` or not UTF-8.
    ``kind`` names the file in messages ("mapping file", "scene file")."""
    from .readfile import read_input
    path = Path(path)
    raw = read_input(path, max_bytes, kind)
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise InputError(path, f"not UTF-8 text (byte {e.start})") from None


def parse_json(text: str, path):
    """``json.loads`` with InputError naming the file and the line."""
    if not text.strip():
        # json says "Expecting value" here, which reads as a syntax slip.
        raise InputError(path, "file is empty (expected a JSON object)", 1)
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise InputError(path, f"not valid JSON: {e.msg}", e.lineno) from None
    except RecursionError:
        raise InputError(path, "not valid JSON: nested too deeply") from None
