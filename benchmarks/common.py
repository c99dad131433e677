"""Tiny timing helpers shared by the benchmarks (not a test dependency)."""
from __future__ import annotations

import os
import platform
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("MORPHPLAYER_TEST_DATA", ROOT.parent / "shared" / "data"))


def timeit(fn, repeat: int = 15, warmup: int = 2) -> dict:
    """Median / min / p90 wall time of ``fn()`` in milliseconds."""
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    ts = np.array(ts) * 1e3
    return {"median_ms": float(np.median(ts)), "min_ms": float(ts.min()), "p90_ms": float(np.percentile(ts, 90))}


def best(fn, repeats: int, clock=time.perf_counter) -> float:
    """The fastest of ``repeats`` wall times of ``fn()`` (seconds), after one
    warm-up call; ``clock=time.thread_time``: the calling thread's CPU time
    instead (steadier than wall time on a machine shared with other work)."""
    fn()
    ts = []
    for _ in range(repeats):
        t = clock()
        fn()
        ts.append(clock() - t)
    return min(ts)


def alternated(a, b, rounds: int, clock=time.thread_time, warm: int = 2):
    """Milliseconds of ``a`` and ``b`` timed ``rounds`` times each,
    alternated, the order flipped every round (so both see the same load):
    ``(ms_a (rounds,), ms_b (rounds,))``, after ``warm`` untimed rounds
    alike.  Each side is ``(prepare, run)``: ``prepare()`` is not timed and
    its result is ``run``'s argument (fresh inputs a call consumes)."""
    ta, tb = [], []
    for it in range(warm + rounds):
        for (prep, run), ts in (((a, ta), (b, tb)) if it % 2 else ((b, tb), (a, ta))):
            arg = prep()
            t0 = clock()
            run(arg)
            ts.append(clock() - t0)
    return np.array(ta[warm:]) * 1e3, np.array(tb[warm:]) * 1e3


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, numpy {np.__version__}"


def write_json(path, data) -> None:
    """``data`` as indented JSON at ``path``, through a temporary file and a
    rename (no partial file if the run is cut short)."""
    import json
    from pathlib import Path
    tmp = Path(path).with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=1))
    tmp.replace(path)
