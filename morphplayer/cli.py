"""Command line: ``morphplayer SUBCOMMAND ...`` (DESIGN.md lists them).

Each subcommand lives in ``morphplayer/commands/<name>.py`` with
``register(subparsers)`` that adds its parser and sets ``func``.  Bad input
anywhere raises :class:`~morphplayer.errors.InputError`, printed here as one
line ``morphplayer: FILE:LINE: what is wrong`` with exit status 2.
"""
from __future__ import annotations

import argparse
import importlib
import sys
import warnings

from . import __version__
from .errors import InputError

# Subcommand modules, in the order --help lists them.
COMMANDS = ["info", "map", "retarget", "transition", "render", "batch", "view", "demo"]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="morphplayer",
        description="Retarget motion between different skeletons and morph one character into another.")
    p.add_argument("--version", action="version", version=f"morphplayer {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMANDS:
        try:
            mod = importlib.import_module(f"morphplayer.commands.{name}")
        except ModuleNotFoundError as e:
            if e.name == f"morphplayer.commands.{name}":
                continue  # not built yet in this checkout
            raise
        mod.register(sub)
    return p


def _warning_line(message, category, filename, lineno, file=None, line=None):
    print(f"morphplayer: warning: {message}", file=sys.stderr)


def main(argv=None) -> int:
    warnings.showwarning = _warning_line
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except InputError as e:
        print(f"morphplayer: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # `morphplayer info x.bvh | head`: the reader left; not an error.
        sys.stderr.close()
        return 0
    except OSError as e:
        if not e.filename:
            raise
        # A file the system refuses (a name too long, a vanished folder):
        # about the input or output named, so one line like any bad input.
        from .io.readfile import printable_path
        print(f"morphplayer: {printable_path(e.filename)}: {e.strerror or e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("morphplayer: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
