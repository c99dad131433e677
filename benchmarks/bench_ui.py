"""Per-frame time of the player UI on the demo scene (not a test: run it).

    .venv/bin/python benchmarks/bench_ui.py [--size 1280x720] [--frames 200] [--root CHECKOUT]
                                            [--startup [ROUNDS] [--before CHECKOUT]]
                                            [--compare CHECKOUT [--rounds N]] [--json]

Draws the whole UI (panels, heat map, the 3D view) offscreen through EGL,
playing the demo morph, and reports the frame time with the GL work
finished each frame (``ctx.finish()``), split into the 3D view (renderer
draw), its FXAA pass, drawing the UI (imgui), the rest (building the UI,
Python) and the session's evaluate (part of the rest; summed per frame), as
wall time and as the CPU time of all the process's threads (llvmpipe's
included: on a shared machine the steadier figure).  ``--root``: time
another checkout's package (e.g. the code before a change) with this script.

``--compare CHECKOUT``: this checkout and another (e.g. ``git archive`` of
the code before a change) alternated in fresh processes, ``--rounds`` times
each (ABAB..., so both see the same load), with the load average at each
run: per-round medians of wall and CPU time, by stage, and their medians.
Then the same number of frames again with one finish at each frame's end
only ("plain": the stages free to overlap, as in the player, whose 3D view
llvmpipe rasterises while Python builds the UI; issue 16).
``--json``: a last line ``{"frame_ms", "frame_cpu_ms", "plain_ms", "plain_cpu_ms", "wall": {stage: ms},
"cpu": {stage: ms}}``.

``--startup``: start-up of ``morphplayer view`` on the demo scene, headless
(the offscreen UI path of ``view --headless``), in fresh processes, with the
compiled kernel (``core/kernels.py``, loading in the background) and without
it (``MORPHPLAYER_KERNELS=0``), alternated: time to import, to open the
scene, the first frame, the worst of the next 119 frames (playing) and when
the kernel was ready.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


_STARTUP = r"""
import json, sys, time
t0 = time.perf_counter()
sys.path.insert(0, sys.argv[1])
from morphplayer.ui.offscreen import OffscreenUI
from morphplayer.resources import assets_dir
try:
    from morphplayer.core import kernels
except ImportError:  # a checkout from before the kernel
    kernels = None
t1 = time.perf_counter()
ui = OffscreenUI((1280, 720))
ok = ui.app.open_scene(assets_dir() / "demo.scene.json")
ui.app.session.play()
t2 = time.perf_counter()
ms, ready = [], None
for k in range(120):
    a = time.perf_counter()
    ui.step(1)
    ui.ctx.finish()
    ms.append(1e3 * (time.perf_counter() - a))
    if kernels and ready is None and kernels.kernel() is not None:
        ready = 1e3 * (time.perf_counter() - t0)
if kernels and ready is None and kernels.wait():
    ready = 1e3 * (time.perf_counter() - t0)
ui.close()
print(json.dumps({"import_ms": 1e3 * (t1 - t0), "open_ms": 1e3 * (t2 - t1), "first_ms": ms[0],
                  "to_first_frame_ms": 1e3 * (t2 - t0) + ms[0], "worst_next_ms": max(ms[1:]),
                  "median_next_ms": sorted(ms[1:])[59], "kernel_ready_ms": ready}))
"""


def startup(rounds: int, before=None) -> int:
    """``before``: another checkout (the code before a change) timed alongside."""
    import json
    import os
    import subprocess
    rows = {"kernel": [], "numpy": []}
    if before is not None:
        rows["before"] = []
    for _ in range(rounds):
        for mode in rows:
            env = dict(os.environ, MORPHPLAYER_KERNELS="1" if mode == "kernel" else "0")
            root = before if mode == "before" else ROOT
            r = subprocess.run([sys.executable, "-c", _STARTUP, str(root)], capture_output=True, text=True, env=env)
            if r.returncode != 0:
                print(r.stderr[-1500:])
                return 1
            rows[mode].append(json.loads(r.stdout.strip().splitlines()[-1]))
    keys = ["import_ms", "open_ms", "first_ms", "to_first_frame_ms", "median_next_ms", "worst_next_ms",
            "kernel_ready_ms"]
    print(f"morphplayer view (headless, demo scene, 1280x720) start-up, median of {rounds} fresh processes:")
    print(f"{'':<10}" + "".join(f"{k[:-3]:>18}" for k in keys))
    for mode, rs in rows.items():
        vals = [np.median([r[k] if r[k] is not None else np.nan for r in rs]) for k in keys]
        print(f"{mode:<10}" + "".join(f"{v:>16.1f}ms" for v in vals))
    return 0


def compare(other: Path, rounds: int, frames: int, size: str) -> int:
    """This checkout against ``other``, alternated (see the module docstring)."""
    import json
    import os
    import subprocess
    rows = {"before": [], "after": []}
    for _ in range(rounds):
        for mode in rows:
            cmd = [sys.executable, __file__, "--json", "--frames", str(frames), "--size", size]
            if mode == "before":
                cmd += ["--root", str(other)]
            load = os.getloadavg()[0]
            r = subprocess.run(cmd, capture_output=True, text=True)
            if r.returncode != 0:
                print(r.stderr[-1500:])
                return 1
            row = json.loads(r.stdout.strip().splitlines()[-1])
            row["load"] = load
            rows[mode].append(row)
    stages = ("3D view", "FXAA", "imgui draw", "UI build+rest")
    print(f"{size}, {frames} frames a run, {rounds} runs each alternated; before = {other}")
    print(f"{'':<8}{'load':>6}{'frame wall':>12}{'frame CPU':>11}{'plain wall':>12}{'plain CPU':>11}"
          + "".join(f"{k:>15}" for k in stages)
          + "   (stages: wall / CPU ms; plain: the frame without a finish after each stage)")
    for mode, rs in rows.items():
        for r in rs + [None]:
            if r is None:   # the medians over the runs
                r = {"load": np.median([x["load"] for x in rs]),
                     "frame_ms": np.median([x["frame_ms"] for x in rs]),
                     "frame_cpu_ms": np.median([x["frame_cpu_ms"] for x in rs]),
                     "plain_ms": np.median([x.get("plain_ms", np.nan) for x in rs]),
                     "plain_cpu_ms": np.median([x.get("plain_cpu_ms", np.nan) for x in rs]),
                     "wall": {k: np.median([x["wall"][k] for x in rs]) for k in stages},
                     "cpu": {k: np.median([x["cpu"][k] for x in rs]) for k in stages}}
                label = f"{mode} med"
            else:
                label = mode
            print(f"{label:<8}{r['load']:>6.2f}{r['frame_ms']:>10.1f}ms{r['frame_cpu_ms']:>9.1f}ms"
                  f"{r.get('plain_ms', np.nan):>10.1f}ms{r.get('plain_cpu_ms', np.nan):>9.1f}ms"
                  + "".join(f"{r['wall'][k]:>8.1f}/{r['cpu'][k]:<6.1f}" for k in stages))
    return 0


def _frames(ui, ctx, n: int):
    """Wall and CPU seconds (all threads) of ``n`` player frames, each
    finished (as a window's swap waits): ``([wall], [cpu])``."""
    wall, cpu = [], []
    for _ in range(n):
        t0, c0 = time.perf_counter(), time.process_time()
        ui.step(1)
        ctx.finish()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return wall, cpu


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--startup", type=int, nargs="?", const=5, default=None, metavar="ROUNDS")
    ap.add_argument("--root", type=Path, default=None, metavar="CHECKOUT",
                    help="time the package of another checkout (e.g. the code before a change)")
    ap.add_argument("--compare", type=Path, default=None, metavar="CHECKOUT")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--before", type=Path, default=None, metavar="CHECKOUT",
                    help="with --startup: also time this checkout (e.g. the code before a change)")
    a = ap.parse_args(argv)
    if a.startup:
        return startup(a.startup, a.before)
    if a.compare is not None:
        return compare(a.compare.resolve(), a.rounds, a.frames, a.size)
    if a.root is not None:  # time another checkout's code with this script
        sys.path.insert(0, str(a.root.resolve()))
        for k in [k for k in sys.modules if k == "morphplayer" or k.startswith("morphplayer.")]:
            del sys.modules[k]
    from morphplayer.render.context import describe
    from morphplayer.render.target import RenderTarget
    from morphplayer.resources import assets_dir
    from morphplayer.ui.offscreen import OffscreenUI
    w, h = (int(x) for x in a.size.lower().split("x"))
    ui = OffscreenUI((w, h))
    app = ui.app
    assert app.open_scene(assets_dir() / "demo.scene.json"), app.last_error
    s = app.session
    try:  # the compiled per-frame kernel, once loaded (the first frames use numpy)
        from morphplayer.core import kernels
        kernels.wait()
    except ImportError:
        pass
    s.play()
    ui.step(10)
    ctx = ui.ctx
    acc = {k: ([], []) for k in ("evaluate", "3D view", "FXAA", "imgui draw")}

    def timed(fn, key, finish=False):
        wall, cpu = acc[key]

        def f(*args, **kw):
            if finish:
                ctx.finish()
            t0, c0 = time.perf_counter(), time.process_time()
            r = fn(*args, **kw)
            if finish:
                ctx.finish()
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
            return r
        return f
    s.evaluate = timed(s.evaluate, "evaluate")
    app.renderer.draw = timed(app.renderer.draw, "3D view", True)
    resolve = RenderTarget.resolve
    fx = timed(lambda t: resolve(t), "FXAA", True)
    RenderTarget.resolve = lambda self: fx(self)
    app.gui.render = timed(app.gui.render, "imgui draw", True)
    start = s.time      # the plain frames below replay the same clip times
    total, total_cpu = _frames(ui, ctx, a.frames)
    RenderTarget.resolve = resolve
    # The same frames without a finish after each stage (only at the frame's
    # end, where a window's swap waits): what the player sees, with llvmpipe's
    # threads free to rasterise while Python runs (the stages above cannot
    # overlap: each is finished before the next starts).
    del s.evaluate, app.renderer.draw, app.gui.render     # the timers above were instance attributes
    s.seek(max(start - 2.0 / 60.0, 0.0))   # two frames to settle, then the same times
    ui.step(2)
    plain, plain_cpu = _frames(ui, ctx, a.frames)
    med = lambda x: 1e3 * float(np.median(x[-a.frames:]))  # noqa: E731
    print(f"{describe(ctx)}; {w}x{h}, {a.frames} frames, demo morph playing, UI on"
          + (f"; code of {a.root}" if a.root else ""))
    print(f"frame  median {med(total):.1f} ms, p95 {1e3 * np.percentile(total, 95):.1f} ms "
          f"({1000 / med(total):.0f} fps); CPU of all threads {med(total_cpu):.1f} ms a frame")
    print(f"frame, stages not finished apart: median {med(plain):.1f} ms, p95 "
          f"{1e3 * np.percentile(plain, 95):.1f} ms; CPU {med(plain_cpu):.1f} ms a frame")
    parts = ("3D view", "FXAA", "imgui draw")
    rest = med(total) - sum(med(acc[k][0]) for k in parts)
    rest_cpu = med(total_cpu) - sum(med(acc[k][1]) for k in parts)
    print(f"  {'median ms':<10}" + "".join(f"{k:>14}" for k in parts + ("UI build+rest", "evaluate")))
    for i, what in ((0, "wall"), (1, "CPU")):
        ev = 1e3 * np.sum(acc["evaluate"][i]) / a.frames
        print(f"  {what:<10}" + "".join(f"{med(acc[k][i]):>14.2f}" for k in parts)
              + f"{(rest, rest_cpu)[i]:>14.2f}{ev:>14.3f}")
    if a.json:
        import json
        print(json.dumps({"frame_ms": med(total), "frame_cpu_ms": med(total_cpu),
                          "plain_ms": med(plain), "plain_cpu_ms": med(plain_cpu),
                          "wall": dict({k: med(acc[k][0]) for k in parts}, **{"UI build+rest": rest}),
                          "cpu": dict({k: med(acc[k][1]) for k in parts}, **{"UI build+rest": rest_cpu})}))
    ui.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
