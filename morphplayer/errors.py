"""The one error type for bad input, and atomic file writing.

Every loader raises :class:`InputError` for malformed or unsafe input; the
command line prints ``morphplayer: FILE:LINE: what is wrong`` and exits with
status 2 (DESIGN.md).  ``line`` is 1-based, or None where a line makes no
sense (binary files, JSON paths).
"""
from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path


class InputError(Exception):
    """Bad input: names the file and, where known, the line."""

    def __init__(self, path, message: str, line: int | None = None):
        self.path = str(path) if path is not None else None
        self.line = line
        self.message = message
        super().__init__(str(self))

    def __str__(self) -> str:
        where = self.path or "<input>"
        if self.line is not None:
            where = f"{where}:{self.line}"
        return f"{where}: {self.message}"


def output_folder(folder, owner=None) -> Path:
    """Create the output folder ``folder`` (and its parents) if missing; an
    :class:`InputError` naming ``owner`` (default: the folder) where it cannot
    be (a file in the way, no permission)."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        anc = folder
        while not anc.exists() and anc.parent != anc:
            anc = anc.parent
        why = (f"{anc} is a file, not a folder" if anc.exists() and not anc.is_dir() else
               f"cannot make the folder {e.filename or folder}: {e.strerror or e}")
        raise InputError(owner if owner is not None else folder, f"cannot write: {why}") from None
    return folder


@contextlib.contextmanager
def atomic_write(path, mode: str = "wb"):
    """Write ``path`` through a temporary file in the same folder, then rename.

    A crash, an exception or Ctrl-C leaves either the old file or none, never a
    partial output (DESIGN.md).  Yields an open file object.  A folder that
    cannot be made or written to is an :class:`InputError` naming ``path``.
    """
    path = Path(path)
    output_folder(path.parent, path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as e:
        raise InputError(path, f"cannot write: {e.strerror or e}") from None
    # mkstemp makes 0600 files; give the result the permissions a plain open()
    # would (0666 less the umask), so outputs are readable like any other file.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        with os.fdopen(fd, mode) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def safe_child_path(base_dir, uri: str, owner) -> Path:
    """Resolve ``uri`` relative to ``base_dir``, refusing anything outside it.

    Used for glTF buffer/image URIs and scene-file asset paths: ``../x`` or an
    absolute path must not let a file read (or write) elsewhere on disk.
    """
    base = Path(base_dir).resolve()
    if os.path.isabs(uri) or uri.startswith(("/", "\\")) or (len(uri) > 1 and uri[1] == ":"):
        raise InputError(owner, f"path {uri!r} is absolute; only paths inside {base} are allowed")
    p = (base / uri).resolve()
    if p != base and base not in p.parents:
        raise InputError(owner, f"path {uri!r} escapes the folder {base}")
    return p
