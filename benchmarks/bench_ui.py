"""Per-frame time of the player UI on the demo scene (not a test: run it).

    .venv/bin/python benchmarks/bench_ui.py [--size 1280x720] [--frames 200]

Draws the whole UI (panels, heat map, the 3D view) offscreen through EGL,
playing the demo morph, and reports the frame time with the GL work
finished each frame (``ctx.finish()``), split into the session's evaluate,
the 3D view (renderer draw + FXAA), building the UI and drawing it.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main(argv=None) -> int:
    from morphplayer.render.context import describe
    from morphplayer.resources import assets_dir
    from morphplayer.ui.offscreen import OffscreenUI
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--frames", type=int, default=200)
    a = ap.parse_args(argv)
    w, h = (int(x) for x in a.size.lower().split("x"))
    ui = OffscreenUI((w, h))
    app = ui.app
    assert app.open_scene(assets_dir() / "demo.scene.json"), app.last_error
    s = app.session
    s.play()
    ui.step(10)
    ctx = ui.ctx
    t_eval, t_3d, t_gui = [], [], []
    ev, draw, gui = s.evaluate, app.renderer.draw, app.gui.render

    def timed(fn, acc, finish=False):
        def f(*args, **kw):
            if finish:
                ctx.finish()
            t0 = time.perf_counter()
            r = fn(*args, **kw)
            if finish:
                ctx.finish()
            acc.append(time.perf_counter() - t0)
            return r
        return f
    s.evaluate = timed(ev, t_eval)
    app.renderer.draw = timed(draw, t_3d, True)
    app.gui.render = timed(gui, t_gui, True)
    total = []
    for _ in range(a.frames):
        t0 = time.perf_counter()
        ui.step(1)
        ctx.finish()
        total.append(time.perf_counter() - t0)
    ms = lambda x: 1e3 * np.asarray(x)  # noqa: E731
    tot = ms(total)
    ev_per_frame = ms(t_eval).sum() / a.frames
    d3 = ms(t_3d)
    g = ms(t_gui)
    build = tot - d3[-a.frames:] - g[-a.frames:]
    print(f"{describe(ctx)}; {w}x{h}, {a.frames} frames, demo morph playing, UI on")
    print(f"frame  median {np.median(tot):.1f} ms, p95 {np.percentile(tot, 95):.1f} ms "
          f"({1000 / np.median(tot):.0f} fps)")
    print(f"  3D view (renderer + FXAA) median {np.median(d3):.1f} ms; session.evaluate "
          f"{ev_per_frame:.2f} ms/frame; imgui draw {np.median(g):.1f} ms; "
          f"UI build + rest {np.median(build):.1f} ms")
    ui.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
