"""The cached sky (issue 16, render/ground.py ``Ground.sky_cache``): the
player at 1280x720 playing the demo, UI on, frames alternated in pairs in
one process with the cache on and off.  Prints medians of the plain frame
(one ``ctx.finish()`` at its end, as a swap) and of ``Renderer.draw`` with a
finish around it (the view's own cost), wall / CPU of all threads, ms, and
how often the sky image was redrawn while playing.

    python benchmarks/bench_sky_cache.py [--frames 120] [--size 1280x720]
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=120, help="frames per variant")
    ap.add_argument("--size", default="1280x720")
    a = ap.parse_args(argv)
    from morphplayer.render.context import describe
    from morphplayer.resources import assets_dir
    from morphplayer.ui.offscreen import OffscreenUI
    w, h = (int(x) for x in a.size.lower().split("x"))
    ui = OffscreenUI((w, h))
    app = ui.app
    assert app.open_scene(assets_dir() / "demo.scene.json"), app.last_error
    try:
        from morphplayer.core import kernels
        kernels.wait()
    except ImportError:
        pass
    app.session.play()
    ui.step(10)
    ctx, g = ui.ctx, app.renderer.ground
    draw = app.renderer.draw
    res = {v: {"plain": ([], []), "draw": ([], [])} for v in (True, False)}
    cur = {}

    def timed_draw(*args, **kw):
        ctx.finish()
        t0, c0 = time.perf_counter(), time.process_time()
        r = draw(*args, **kw)
        ctx.finish()
        cur["draw"] = (time.perf_counter() - t0, time.process_time() - c0)
        return r

    redraws0 = g.sky_redraws
    for i in range(4 * a.frames):
        v = (i // 2) % 2 == 0          # pairs: on on off off ...
        split = i >= 2 * a.frames       # the second half: the view's draw finished apart
        g.sky_cache = v
        app.renderer.draw = timed_draw if split else draw
        t0, c0 = time.perf_counter(), time.process_time()
        ui.step(1)
        ctx.finish()
        if split:
            res[v]["draw"][0].append(cur["draw"][0])
            res[v]["draw"][1].append(cur["draw"][1])
        else:
            res[v]["plain"][0].append(time.perf_counter() - t0)
            res[v]["plain"][1].append(time.process_time() - c0)
    app.renderer.draw = draw
    med = lambda x: 1e3 * float(np.median(x))  # noqa: E731
    print(f"{describe(ctx)}; {w}x{h}, {a.frames} frames a variant each, demo playing, UI on; "
          f"load {os.getloadavg()[0]:.2f}")
    for v in (True, False):
        p, d = res[v]["plain"], res[v]["draw"]
        print(f"sky cache {'on ' if v else 'off'}: plain frame {med(p[0]):.2f} / {med(p[1]):.2f} ms, "
              f"Renderer.draw {med(d[0]):.2f} / {med(d[1]):.2f} ms (wall / CPU)")
    print(f"sky image redrawn {g.sky_redraws - redraws0} times in {2 * a.frames} cached frames")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
