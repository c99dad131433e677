"""BVH reading (writing: :mod:`morphplayer.io.bvh_write`, re-exported here).

Semantics (DESIGN.md):
- a joint's local transform is its translation, then its rotation channels
  composed in the order listed (``Zrotation Yrotation Xrotation`` means
  ``R = Rz @ Ry @ Rx``), in degrees;
- where a joint has position channels they *replace* its OFFSET as its
  translation (Blender's importer does the same); components not listed are
  0, as in Blender;
- any subset and order of channels per joint, 6-channel non-root joints,
  End Sites, LF / CRLF / CR / mixed line ends, tabs, scientific notation.

Parsing is split in two: the small HIERARCHY part goes through a token
stream that keeps line numbers; the MOTION block is parsed in one numpy call
(the fast path), with a per-line column count done on the raw bytes.  When
anything is off, a slow diagnostic pass finds the first bad line so the error
names it exactly.  Errors are :class:`~morphplayer.errors.InputError`
(``FILE:LINE: what``); a header frame count that disagrees with complete data
rows is only a warning (:class:`BVHWarning`), since the data is unambiguous.
"""
from __future__ import annotations

import io
import re
import warnings
from pathlib import Path

import numpy as np

from ..core.skeleton import MAX_DEPTH, Skeleton, SkeletonError
from ..core.motion import DeferredRotations, Motion, MotionError
from ..core.transforms import euler_components
from ..errors import InputError
from .bvh_write import default_channels, format_bvh, identity_rest, write_bvh  # noqa: F401 - the one BVH door

MAX_FRAMES = 1_000_000  # ~2.3 h at 120 fps; more is a broken or hostile file
MAX_JOINTS = 10_000

_POS = {"xposition": 0, "yposition": 1, "zposition": 2}
_ROT = {"xrotation": "X", "yrotation": "Y", "zrotation": "Z"}
_CANON = {"xposition": "Xposition", "yposition": "Yposition", "zposition": "Zposition",
          "xrotation": "Xrotation", "yrotation": "Yrotation", "zrotation": "Zrotation"}


class BVHWarning(UserWarning):
    """Recoverable oddities in a BVH file (e.g. a wrong frame count)."""


# --------------------------------------------------------------------- reading
def _tokens(lines, start, stop):
    """(token, 1-based line) pairs for header lines[start:stop]; braces split out."""
    out = []
    for i in range(start, stop):
        ln = lines[i].replace("{", " { ").replace("}", " } ")
        for tok in ln.split():
            out.append((tok, i + 1))
    return out


def _parse_float(tok, path, line, what):
    try:
        v = float(tok)
    except ValueError:
        raise InputError(path, f"{what}: {tok!r} is not a number", line) from None
    if not np.isfinite(v):
        raise InputError(path, f"{what} is {tok}", line)
    return v


def _parse_hierarchy(path, toks):
    """Token list -> (names, parents, offsets, channels, end_parents, end_offsets)."""
    names, parents, offsets, channels = [], [], [], []
    end_parents, end_offsets = [], []
    pos = 0
    n = len(toks)

    def next_tok(expect=None):
        nonlocal pos
        if pos >= n:
            last = toks[-1][1] if toks else 1
            raise InputError(path, f"file ends inside HIERARCHY (expected {expect or 'more'})", last)
        t, ln = toks[pos]
        pos += 1
        if expect is not None and t.upper() != expect.upper():
            raise InputError(path, f"expected {expect!r}, found {t!r}", ln)
        return t, ln

    t, ln = next_tok()
    if t.upper() != "HIERARCHY":
        raise InputError(path, f"not a BVH file: expected 'HIERARCHY', found {t[:40]!r}", ln)
    # Each stack entry: joint index, or -2 for an End Site block.
    stack: list[int] = []
    t, ln = next_tok("ROOT")
    kind = "ROOT"
    while True:
        if kind in ("ROOT", "JOINT"):
            if pos >= n or toks[pos][0] == "{":
                raise InputError(path, f"{kind} has no name", ln)
            name, nl = next_tok()
            # Names with spaces: join tokens up to the brace on the same line.
            while pos < n and toks[pos][0] != "{" and toks[pos][1] == nl:
                name += " " + toks[pos][0]
                pos += 1
            if name in names:
                raise InputError(path, f"joint name {name!r} is used twice", nl)
            if len(names) >= MAX_JOINTS:
                raise InputError(path, f"more than {MAX_JOINTS} joints", nl)
            if len(stack) >= MAX_DEPTH:
                raise InputError(path, f"hierarchy deeper than {MAX_DEPTH} joints; no real skeleton is", nl)
            next_tok("{")
            parent = stack[-1] if stack else -1
            j = len(names)
            names.append(name)
            parents.append(parent)
            offsets.append(None)
            channels.append(())
            stack.append(j)
            jl = nl
            # OFFSET and CHANNELS, in either order.
            while pos < n and toks[pos][0].upper() in ("OFFSET", "CHANNELS"):
                key, kl = next_tok()
                if key.upper() == "OFFSET":
                    vals = [_parse_float(next_tok()[0], path, kl, f"OFFSET of {name!r}") for _ in range(3)]
                    offsets[j] = vals
                else:
                    cnt_tok, cl = next_tok()
                    try:
                        cnt = int(cnt_tok)
                    except ValueError:
                        raise InputError(path, f"CHANNELS count {cnt_tok!r} of {name!r} is not an integer", cl) from None
                    if not 0 <= cnt <= 6:
                        raise InputError(path, f"joint {name!r} declares {cnt} channels (0 to 6 allowed)", cl)
                    chans = []
                    for _ in range(cnt):
                        c, cl2 = next_tok()
                        if c.lower() not in _CANON:
                            raise InputError(path, f"unknown channel {c!r} on joint {name!r}", cl2)
                        chans.append(_CANON[c.lower()])
                    if len(set(chans)) != len(chans):
                        raise InputError(path, f"joint {name!r} lists a channel twice", cl)
                    channels[j] = tuple(chans)
            if offsets[j] is None:
                raise InputError(path, f"joint {name!r} has no OFFSET", jl)
        elif kind == "END":
            next_tok("{")
            if not stack:
                raise InputError(path, "End Site outside any joint", ln)
            stack.append(-2)
            key, kl = next_tok("OFFSET")
            vals = [_parse_float(next_tok()[0], path, kl, "End Site OFFSET") for _ in range(3)]
            end_parents.append(stack[-2])
            end_offsets.append(vals)
        # What follows: a child, an End Site, or closing braces.
        while True:
            if pos >= n:
                raise InputError(path, "file ends inside HIERARCHY (missing '}' or MOTION)", toks[-1][1])
            t, ln = next_tok()
            tu = t.upper()
            if tu == "}":
                if not stack:
                    raise InputError(path, "unbalanced '}'", ln)
                stack.pop()
                if not stack:
                    if pos < n:
                        t2, l2 = toks[pos]
                        if t2.upper() == "ROOT":
                            raise InputError(path, "several ROOT joints; only one skeleton per file is supported", l2)
                        raise InputError(path, f"unexpected {t2!r} after the hierarchy", l2)
                    return names, parents, offsets, channels, end_parents, end_offsets
                continue
            if stack and stack[-1] == -2:
                raise InputError(path, f"unexpected {t!r} inside End Site", ln)
            if tu == "JOINT":
                kind = "JOINT"
            elif tu == "END":
                nt, nl2 = next_tok()
                if nt.upper() != "SITE":
                    raise InputError(path, f"expected 'End Site', found 'End {nt}'", nl2)
                kind = "END"
            else:
                raise InputError(path, f"unexpected {t!r} in HIERARCHY", ln)
            break


def _diagnose_rows(path, text_lines, first_line, ncols):
    """Slow path: find the first data row that is not ``ncols`` finite numbers."""
    for k, ln in enumerate(text_lines):
        toks = ln.split()
        if not toks:
            continue
        lineno = first_line + k
        for tok in toks:
            try:
                v = float(tok)
            except ValueError:
                raise InputError(path, f"{tok[:40]!r} is not a number", lineno) from None
            if not np.isfinite(v):
                raise InputError(path, f"value {tok} in frame data (NaN/inf is not a pose)", lineno)
        if len(toks) != ncols:
            what = "missing" if len(toks) < ncols else "extra"
            raise InputError(path, f"frame row has {len(toks)} values, expected {ncols} ({what} values)", lineno)
    raise InputError(path, "frame data could not be parsed", first_line)


def read_bvh(path, *, name: str | None = None) -> Motion:
    """Load a BVH file as a :class:`Motion` (its ``.skeleton`` is the skeleton)."""
    from .readfile import MAX_MOTION_BYTES, MAX_SAMPLES, SAMPLE_BYTES, read_input
    path = Path(path)
    raw = read_input(path, MAX_MOTION_BYTES, "BVH file")
    if raw.startswith(b"\xef\xbb\xbf"):
        raw = raw[3:]  # a UTF-8 byte order mark (Windows editors write one): not content
    # Before parsing allocates: lines after MOTION bound the frames, lines
    # opening with JOINT/ROOT before it bound the joints (one C-speed pass each).
    m = re.search(rb"(?mi)^[ \t]*MOTION[ \t]*\r?$", raw)
    head_end = m.start() if m else len(raw)
    rows = raw.count(b"\n", head_end) + 1
    joints = len(re.findall(rb"(?mi)^[ \t]*(?:JOINT|ROOT)\b", raw[:head_end]))
    if rows * joints > MAX_SAMPLES:
        raise InputError(path, f"up to {rows} frames x {joints} joints = {rows * joints} samples, more than the "
                               f"{MAX_SAMPLES} (frames x joints) this tool holds "
                               f"(about {rows * joints * SAMPLE_BYTES / 1e9:.1f} GB)")
    try:
        return parse_bvh(raw, path, name=name)
    except MotionError as e:   # values that parse but are no motion (beyond MAX_COORD)
        raise InputError(path, str(e)) from None


def parse_bvh(raw: bytes, path="<bvh>", *, name: str | None = None) -> Motion:
    """Parse BVH bytes; ``path`` is only used in messages."""
    if b"\r" in raw and b"\r\n" not in raw:
        raw = raw.replace(b"\r", b"\n")  # classic-Mac line ends
    # Split off header lines one at a time (the header is small; the frame
    # data may be megabytes and is never split into Python strings on the
    # fast path).
    lines: list[str] = []
    pos = 0
    motion_idx = None
    while pos < len(raw):
        nl = raw.find(b"\n", pos)
        end = len(raw) if nl < 0 else nl
        lines.append(raw[pos:end].decode("utf-8", errors="replace"))
        pos = end + 1
        stripped = lines[-1].strip()
        if motion_idx is None and stripped.upper() == "MOTION":
            motion_idx = len(lines) - 1
        if motion_idx is not None and len(lines) >= motion_idx + 3:
            break
    if motion_idx is None:
        if not raw.strip():
            raise InputError(path, "file is empty", 1)
        first = next((ln.strip() for ln in lines if ln.strip()), "")
        if first.split()[0].upper() != "HIERARCHY" if first else True:
            raise InputError(path, f"not a BVH file: expected 'HIERARCHY', found {first[:40]!r}", 1)
        raise InputError(path, "file ends before its MOTION section (truncated?)", len(lines))
    body = raw[pos:] if pos < len(raw) else b""
    toks = _tokens(lines, 0, motion_idx)
    if not toks:
        raise InputError(path, "no HIERARCHY before MOTION", motion_idx + 1)
    names, parents, offsets, channels, end_parents, end_offsets = _parse_hierarchy(path, toks)

    def header_value(idx, key):
        if idx >= len(lines):
            raise InputError(path, f"file ends before '{key}:'", idx)
        ln = lines[idx].strip()
        if not ln.lower().replace(" ", "").startswith(key.lower().replace(" ", "") + ":"):
            raise InputError(path, f"expected '{key}:', found {ln[:40]!r}", idx + 1)
        return ln.split(":", 1)[1].strip()

    fv = header_value(motion_idx + 1, "Frames")
    try:
        nframes = int(fv)
    except ValueError:
        raise InputError(path, f"Frames: {fv!r} is not an integer", motion_idx + 2) from None
    if nframes < 0:
        raise InputError(path, f"Frames: {nframes} is negative", motion_idx + 2)
    if nframes > MAX_FRAMES:
        raise InputError(path, f"Frames: {nframes} is more than the {MAX_FRAMES} frames this tool accepts", motion_idx + 2)
    tv = header_value(motion_idx + 2, "Frame Time")
    try:
        frame_time = float(tv)
    except ValueError:
        raise InputError(path, f"Frame Time: {tv!r} is not a number", motion_idx + 3) from None
    if not (np.isfinite(frame_time) and frame_time > 0):
        raise InputError(path, f"Frame Time: {tv} must be a positive number of seconds", motion_idx + 3)

    ncols = sum(len(c) for c in channels)
    if ncols == 0:
        raise InputError(path, "no joint has channels", motion_idx + 1)
    first_data = motion_idx + 4  # 1-based line number of the first data row
    values = None
    if body and not body.isspace():
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                values = np.loadtxt(io.BytesIO(body), dtype=np.float64, ndmin=2, comments=None)
        except ValueError:
            values = None
        if values is not None and (values.shape[1] != ncols or not np.isfinite(values).all()):
            values = None
        if values is None:
            _diagnose_rows(path, body.decode("latin-1").split("\n"), first_data, ncols)
    rows = 0 if values is None else values.shape[0]
    if rows == 0:
        raise InputError(path, f"header says {nframes} frames but there is no frame data", motion_idx + 2)
    if rows != nframes:
        warnings.warn(f"{path}:{motion_idx + 2}: header says {nframes} frames, the file holds {rows}; using {rows}",
                      BVHWarning, stacklevel=2)
    try:
        skel = Skeleton(names, parents, np.array(offsets), None, np.array(end_parents, np.int64),
                        np.array(end_offsets).reshape(-1, 3), tuple(channels))
    except SkeletonError as e:
        raise InputError(path, str(e), 1) from None
    return _channels_to_motion(skel, values, 1.0 / frame_time, name or Path(str(path)).stem)


def _channels_to_motion(skel: Skeleton, values: np.ndarray, fps: float, name: str) -> Motion:
    """Channel matrix ``(F, C)`` -> Motion; rotations grouped by axis order.

    Translations are taken now; the Euler -> quaternion conversion is
    *deferred* to the first read of ``local_rot`` (see
    :class:`~morphplayer.core.motion.DeferredRotations`): ``values`` is
    already checked finite, so the conversion cannot fail later.

    The Euler maths runs on contiguous channel rows and writes component-major
    into one ``(4, J, F)`` block, then a single transpose makes the C-order
    ``(F, J, 4)`` array (about a third faster than stacking per-group results
    and scattering them).  Keeping the block itself as a transposed view would
    save that copy and FK's own, but retargeting gathers along joints and ran
    2.6x slower on it.
    """
    F = values.shape[0]
    J = skel.num_joints
    trans = None
    root_pos = np.broadcast_to(skel.offsets[0], (F, 3)).copy()
    groups: dict[str, tuple[list, list]] = {}
    col = 0
    for j, chans in enumerate(skel.channels):
        rot_axes, rot_cols, pos_cols = "", [], []
        for c in chans:
            lc = c.lower()
            if lc in _ROT:
                rot_axes += _ROT[lc]
                rot_cols.append(col)
            else:
                pos_cols.append((_POS[lc], col))
            col += 1
        if rot_axes:
            g = groups.setdefault(rot_axes, ([], []))
            g[0].append(j)
            g[1].append(rot_cols)
        if pos_cols:
            t = np.zeros((F, 3))
            for axis, c in pos_cols:
                t[:, axis] = values[:, c]
            if j == 0:
                root_pos = t
            else:
                if trans is None:
                    trans = np.broadcast_to(skel.offsets, (F, J, 3)).copy()
                trans[:, j] = t
    if trans is not None:
        trans[:, 0] = root_pos

    def rotations() -> np.ndarray:
        block = np.empty((4, J, F))
        unrotated = np.ones(J, bool)
        vt = np.ascontiguousarray(values.T)  # (C, F): one contiguous row per channel
        for axes, (joints, cols) in groups.items():
            ang = vt[np.asarray(cols).T]     # (k, n, F)
            unrotated[joints] = False
            if joints[-1] - joints[0] + 1 == len(joints):  # a run: write straight into the block
                euler_components(axes, ang, out=block[:, joints[0]:joints[-1] + 1])
            else:
                block[:, joints] = euler_components(axes, ang)
        block[:, unrotated] = np.array([1.0, 0.0, 0.0, 0.0])[:, None, None]  # identity
        # Frame-major, C order: what retargeting and sampling gather from fastest
        # (np.take along joints); a strided view here made retarget 2.6x slower.
        return np.ascontiguousarray(block.transpose(2, 1, 0))

    return Motion(skel, fps, DeferredRotations((F, J, 4), rotations), root_pos, trans, name)


load_bvh = read_bvh
save_bvh = write_bvh
