"""The one error type for bad input, and atomic file writing.

Every loader raises :class:`InputError` for malformed or unsafe input; the
command line prints ``morphplayer: FILE:LINE: what is wrong`` and exits with
status 2 (DESIGN.md).  ``line`` is 1-based, or None where a line makes no
sense (binary files, JSON paths).
"""
from __future__ import annotations

import contextlib
import errno
import os
import re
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


# Errors of the output device itself (full disk, quota, read-only, I/O):
# raised while writing, they are about the output, never a bug.
_OUTPUT_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EIO, errno.EFBIG, errno.EACCES, errno.EPERM}
# Temporary files are named ``.NAME.PID.RANDOM.tmp`` so a later run can tell
# the orphans of killed runs (their PID is gone) from a live run's.
_TMP_RE = re.compile(r"^\..+\.(\d+)\.[A-Za-z0-9_]+\.tmp$")
_cleaned: set = set()


def temp_name(path) -> str:
    """The prefix of a temporary file for ``path`` (see :func:`clean_orphans`)."""
    return f".{Path(path).name}.{os.getpid()}."


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError, OverflowError):
        return True   # someone else's live process: not ours to judge
    return True


def clean_orphans(folder) -> list:
    """Remove ``.NAME.PID.X.tmp`` files in ``folder`` left by runs that were
    killed (their PID no longer runs); once per folder and process, so writing
    thousands of frames lists the folder once.  Returns the names removed."""
    folder = Path(folder)
    key = os.path.abspath(folder)
    if key in _cleaned:
        return []
    _cleaned.add(key)
    removed = []
    try:
        names = os.listdir(folder)
    except OSError:
        return removed
    for n in names:
        m = _TMP_RE.match(n)
        if m and not _pid_alive(int(m.group(1))):
            with contextlib.suppress(OSError):
                if os.path.isfile(folder / n) and not os.path.islink(folder / n):
                    os.unlink(folder / n)
                    removed.append(n)
    return removed


def output_error(path, e: OSError) -> InputError:
    """The one-line :class:`InputError` for an OSError met while writing ``path``."""
    why = {errno.ENOSPC: "no space left on the device", errno.EDQUOT: "disk quota exceeded",
           errno.EROFS: "the file system is read-only"}.get(e.errno, e.strerror or str(e))
    return InputError(path, f"cannot write: {why}")


def check_output_path(path) -> Path:
    """Refuse, before any work is done, an output path that holds a NUL, is
    an existing folder, lies under a file or in a folder we may not write to.
    Makes nothing.  Returns it as a Path."""
    s = str(path)
    if "\x00" in s:
        raise InputError(s.replace("\x00", "\\0"), "the output path holds a NUL byte")
    path = Path(path)
    if path.is_dir():
        raise InputError(path, "cannot write: is an existing folder (give a file name)")
    anc = path.parent
    while not anc.exists() and anc.parent != anc:
        anc = anc.parent
    if anc.exists() and not anc.is_dir():
        raise InputError(path, f"cannot write: {anc} is a file, not a folder")
    if anc.is_dir() and not os.access(anc, os.W_OK | os.X_OK):
        raise InputError(path, f"cannot write: no permission to write in {anc}")
    return path


def refuse_overwriting(out, inputs, what: str = "input") -> None:
    """InputError when the output ``out`` is one of the ``inputs`` files
    (the same file by inode, through any link or spelling)."""
    out = Path(out)
    if not out.exists():
        return
    for i in inputs:
        if i is None:
            continue
        try:
            same = os.path.samefile(out, i)
        except (OSError, ValueError):
            continue
        if same:
            raise InputError(out, f"is the {what} {i}; refusing to overwrite it (write to another file)")


@contextlib.contextmanager
def atomic_write(path, mode: str = "wb"):
    """Write ``path`` through a temporary file in the same folder, then rename.

    A crash, an exception or Ctrl-C leaves either the old file or none, never a
    partial output (DESIGN.md).  Yields an open file object.  A folder that
    cannot be made or written to, an existing folder at ``path``, a full disk
    or any other error of the device is an :class:`InputError` naming
    ``path``.  Orphan temporary files of killed runs in the folder are removed
    (:func:`clean_orphans`).
    """
    path = check_output_path(path)
    output_folder(path.parent, path)
    clean_orphans(path.parent)
    try:
        fd, tmp = tempfile.mkstemp(prefix=temp_name(path), suffix=".tmp", dir=path.parent)
    except OSError as e:
        raise output_error(path, e) from None
    # mkstemp makes 0600 files; give the result the permissions a plain open()
    # would (0666 less the umask), so outputs are readable like any other file.
    umask = os.umask(0)
    os.umask(umask)
    try:
        os.chmod(tmp, 0o666 & ~umask)
        with os.fdopen(fd, mode) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as e:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if e.errno in _OUTPUT_ERRNOS or isinstance(e, IsADirectoryError):
            raise output_error(path, e) from None
        raise
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def safe_child_path(base_dir, uri: str, owner) -> Path:
    """Resolve ``uri`` relative to ``base_dir``, refusing anything outside it.

    Used for glTF buffer/image URIs and scene-file asset paths: ``../x`` or an
    absolute path must not let a file read (or write) elsewhere on disk.
    """
    base = Path(base_dir).resolve()
    if "\x00" in uri:
        raise InputError(owner, f"path {uri!r} holds a NUL byte")
    if os.path.isabs(uri) or uri.startswith(("/", "\\")) or (len(uri) > 1 and uri[1] == ":"):
        raise InputError(owner, f"path {uri!r} is absolute; only paths inside {base} are allowed")
    try:
        p = (base / uri).resolve()
    except (RuntimeError, OSError) as e:  # Python < 3.13 raises RuntimeError on a link loop
        raise InputError(owner, f"path {uri!r} cannot be resolved: a symbolic link loop ({e})") from None
    if p != base and base not in p.parents:
        raise InputError(owner, f"path {uri!r} escapes the folder {base}")
    return p
