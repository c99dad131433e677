"""Reading one input file's bytes safely: the single door every reader uses.

Only regular files are read: a FIFO, a device (``/dev/zero``), a socket or a
folder is refused *before* any byte is read (the file is opened with
``O_NONBLOCK``, so opening a FIFO with no writer cannot block, then checked
with ``fstat`` on the open descriptor, so a swapped path cannot slip past).
The size cap is checked on ``fstat`` before reading, and again while reading
(a file that grows is cut off at the cap, never read whole).  Every failure is
an :class:`~morphplayer.errors.InputError` naming the file in one line.
"""
from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

from ..errors import InputError

# Caps for the file kinds: far above any real file, low enough that a hostile
# one cannot exhaust memory.
MAX_MOTION_BYTES = 1 << 30
MAX_ASSET_BYTES = 2 << 30      # a glTF/GLB, one of its buffers or images, a mesh
# Frames x joints one motion may hold, checked before the arrays are made:
# loading and retargeting keep about SAMPLE_BYTES per sample (rotations,
# translations, world transforms), so the cap bounds memory near 2 GB.
# 1e7 is 100 joints for 55 minutes at 30 fps.
MAX_SAMPLES = 10_000_000
SAMPLE_BYTES = 200


def printable_path(path) -> str:
    """``path`` as text safe to print on one line (a NUL or a newline shown escaped)."""
    s = os.fsdecode(path) if isinstance(path, bytes) else str(path)
    return s.encode("unicode_escape", "backslashreplace").decode("ascii") if any(
        ord(c) < 32 for c in s) else s


def check_path_text(path, owner=None) -> None:
    """Refuse a path holding a NUL (the OS cannot open it; Python raises
    ValueError).  ``owner``: the file that named it, for the message."""
    s = os.fsdecode(path) if isinstance(path, bytes) else str(path)
    if "\x00" in s:
        if owner is not None:
            raise InputError(owner, f"the path {printable_path(s)!s} holds a NUL byte")
        raise InputError(printable_path(s), "the path holds a NUL byte")


def _kind_of(mode: int) -> str:
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def read_input(path, max_bytes: int, kind: str = "file", owner=None, label=None) -> bytes:
    """The bytes of the regular file ``path``, at most ``max_bytes`` of them.

    ``kind`` names the file in messages ("BVH file", "mapping file");
    ``owner`` is the file named in the error (default ``path``) and ``label``
    a prefix for the message (``"buffers[0]: "``) when ``path`` is referenced
    from inside another file.
    """
    check_path_text(path, owner)
    path = Path(path)
    who = owner if owner is not None else path
    pre = label or ""

    def fail(msg):
        raise InputError(who, pre + msg)

    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        fail("no such file" if owner is None else f"{path.name}: no such file")
    except IsADirectoryError:
        fail(f"{'' if owner is None else path.name + ': '}is a folder, not a {kind}")
    except OSError as e:
        why = ("a symbolic link loop (or too many levels of links)" if e.errno == errno.ELOOP
               else e.strerror or str(e))
        fail(f"cannot read{'' if owner is None else ' ' + path.name}: {why}")
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            fail(f"{'' if owner is None else path.name + ': '}is a folder, not a {kind}")
        if not stat.S_ISREG(st.st_mode):
            fail(f"{'' if owner is None else path.name + ' '}is {_kind_of(st.st_mode)}; only regular files are read")
        if st.st_size > max_bytes:
            fail(f"{st.st_size} bytes is more than the {max_bytes} bytes a {kind} may have")
        chunks, total = [], 0
        while True:
            # Read at most one byte past the cap: enough to know it is exceeded.
            b = os.read(fd, min(1 << 24, max_bytes + 1 - total))
            if not b:
                break
            chunks.append(b)
            total += len(b)
            if total > max_bytes:
                fail(f"more than the {max_bytes} bytes a {kind} may have (it grew while read)")
        return b"".join(chunks)
    except OSError as e:
        fail(f"cannot read: {e.strerror or e}")
    finally:
        os.close(fd)
