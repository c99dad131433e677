"""Builders of small inputs and the check of the command line's promise.

Shared by the regression tests of the corpus classes (test_regressions.py),
the hypothesis strategies (strategies.py) and the coverage-guided run
(atheris_run.py).  The promise (DESIGN.md): every run ends with exit status 0,
or 2 and exactly one line ``morphplayer: FILE[:LINE]: what`` on stderr; no
traceback, no hang, nothing partial under an output's final name.
"""
from __future__ import annotations

import contextlib
import io
import json
import signal
import sys
import warnings

import numpy as np

ROT = "Zrotation Yrotation Xrotation"
POS = "Xposition Yposition Zposition"


def bvh_text(offsets=((0.0, 0.0, 0.0), (0.0, 1.0, 0.0)), names=None, frames=None, star=True,
             frame_time=1 / 30) -> str:
    """A BVH: a root and ``len(offsets) - 1`` joints, each a child of the root
    (``star``) or of the previous one (a chain), each ending in an End Site.
    ``frames (F, 6 + 3 (J-1))``: channel rows (default 3 zero frames)."""
    J = len(offsets)
    names = names or ["Hips"] + [f"J{i}" for i in range(1, J)]
    out = ["HIERARCHY", f"ROOT {names[0]}", "{", "  OFFSET %r %r %r" % tuple(map(float, offsets[0])),
           f"  CHANNELS 6 {POS} {ROT}"]
    closes = 1
    for j in range(1, J):
        out += [f"  JOINT {names[j]}", "  {", "    OFFSET %r %r %r" % tuple(map(float, offsets[j])),
                f"    CHANNELS 3 {ROT}", "    End Site", "    {", "      OFFSET 0 1 0", "    }"]
        if star:
            out.append("  }")
        else:
            closes += 1
    out += ["}"] * closes
    if frames is None:
        frames = np.zeros((3, 6 + 3 * (J - 1)))
    frames = np.asarray(frames, np.float64)
    out += ["MOTION", f"Frames: {len(frames)}", f"Frame Time: {frame_time!r}"]
    out += [" ".join(repr(float(v)) for v in row) for row in frames]
    return "\n".join(out) + "\n"


def identity_map(names) -> str:
    return json.dumps({"pairs": [[n, n] for n in names]})


class Hang(Exception):
    """A run went past its time limit (raised by :func:`time_limit`)."""


@contextlib.contextmanager
def time_limit(seconds: float):
    """Raise :class:`Hang` in the main thread after ``seconds`` (POSIX);
    a blocking ``open`` of a FIFO is interrupted too."""
    if not hasattr(signal, "SIGALRM"):
        yield
        return

    def on_alarm(signum, frame):
        raise Hang(f"still running after {seconds} s")

    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def run_cli(argv, seconds: float = 60.0) -> tuple[int, list]:
    """Run ``morphplayer argv`` in this process: ``(exit status, stderr lines
    that are not warnings)``.  Any exception other than the ones main()
    turns into an exit status propagates: that is a broken promise."""
    from morphplayer.cli import main
    err, out = io.StringIO(), io.StringIO()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out), time_limit(seconds):
            try:
                rc = main([str(a) for a in argv])
            except SystemExit as e:   # argparse
                rc = e.code if isinstance(e.code, int) else 2
    lines = [ln for ln in err.getvalue().splitlines() if ln and not ln.startswith("morphplayer: warning:")]
    return rc, lines


def check_promise(argv, seconds: float = 60.0, outputs=()) -> tuple[int, list]:
    """:func:`run_cli` and assert the promise: 0, or 2 with one line naming
    something; on failure none of ``outputs`` exists.  Returns (rc, lines)."""
    from pathlib import Path
    rc, lines = run_cli(argv, seconds)
    assert rc in (0, 2), (rc, lines)
    if rc == 2:
        errs = [ln for ln in lines if not ln.startswith("morphplayer: note")]
        assert len(errs) == 1 and errs[0].startswith("morphplayer: "), lines
        for o in outputs:
            assert not Path(o).exists(), f"{o} left behind by a failed run"
    return rc, lines


def main_stderr_is_one_line(text: str) -> bool:
    lines = [ln for ln in text.splitlines() if ln and not ln.startswith("morphplayer: warning:")]
    return len(lines) == 1 and lines[0].startswith("morphplayer: ") and "Traceback" not in text


if __name__ == "__main__":  # pragma: no cover - a manual helper
    sys.stdout.write(bvh_text())
