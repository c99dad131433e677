"""``morphplayer --version`` and the help texts of every command."""
import argparse
import re
import sys
from pathlib import Path

import pytest

from morphplayer.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[2]


def _parsers(p, prefix="morphplayer"):
    yield prefix, p
    for a in p._actions:
        if isinstance(a, argparse._SubParsersAction):
            for name, sub in a.choices.items():
                yield from _parsers(sub, f"{prefix} {name}")


def test_version_matches_pyproject(capsys):
    tomllib = pytest.importorskip("tomllib" if sys.version_info >= (3, 11) else "tomli")
    want = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]["version"]
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0 and capsys.readouterr().out.strip() == f"morphplayer {want}"


# A reference to a document or a folder of the source tree: an installed
# package has none of them (README.md, docs/, examples/ stay in the repository).
_FILE_REF = re.compile(r"\b[\w-]+\.md\b|\b(?:docs|examples|assets|shaders|tests|benchmarks)/")


def test_help_texts_point_to_no_file_that_is_not_installed():
    seen = 0
    for name, p in _parsers(build_parser()):
        text = p.format_help()
        seen += 1
        bad = _FILE_REF.findall(text)
        assert not bad, f"{name} --help mentions {bad}, which an installed package does not have"
    assert seen >= 8
