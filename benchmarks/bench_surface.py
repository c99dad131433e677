"""The surface morph: correspondence build time, and its render cost against
the dissolve in the same run.

    .venv/bin/python benchmarks/bench_surface.py [--frames 120] [--repeat 3] [--json OUT]

- ``build``: :func:`morphplayer.core.surface_morph.surface_morph` on the
  built-in dog -> man pair without the disk cache (rays, meta-mesh, the
  partner field's untangling), best of ``--repeat``; ``plain``: the same
  without the untangling (interleaved with it, so the ratio is fair);
  ``untangle``: the difference, the untangling's share (best of each);
  ``cached``: the same read from the cache;
- ``render``: ms per frame of draw + readback at 640x360 (llvmpipe, the
  capture's antialiasing ``auto``), frames spread through the transition
  window (so both surfaces are drawn dithered), ``dissolve`` and ``surface``
  interleaved frame by frame in one process; per frame the median of
  ``--repeat`` runs, then the mean over frames; wall time and the process's
  CPU time (all of llvmpipe's threads: the work done, less sensitive to
  other jobs on a shared machine).  The ratio surface / dissolve is the
  figure (only ratios from one run are compared).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from benchmarks.common import machine  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=120)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    os.environ["MORPHPLAYER_CACHE_DIR"] = tempfile.mkdtemp(prefix="bench_surface_")

    from morphplayer.player.scene import load_session
    from morphplayer.render import RenderTarget, Renderer
    from morphplayer.render.context import create_headless_context
    from morphplayer.player.clip_session import load_clip_scene
    from morphplayer.render.scene import bind_handles, place_characters, scene_camera
    from morphplayer.render.session_frames import META_KEY, measure_session, session_frame, session_meta_mesh
    from morphplayer.resources import assets_dir

    path = assets_dir() / "demo.scene.json"
    s = load_session(path)
    from morphplayer.core import surface_morph as surface_module
    untangle_poses = surface_module._untangle_poses
    builds, build_cpu, plain, plain_cpu = [], [], [], []
    for _ in range(args.repeat):
        t, c = time.perf_counter(), time.process_time()
        sm = session_meta_mesh(s, use_cache=False)
        builds.append(time.perf_counter() - t)
        build_cpu.append(time.process_time() - c)
        surface_module._untangle_poses = lambda rig: None
        t, c = time.perf_counter(), time.process_time()
        session_meta_mesh(s, use_cache=False)
        plain.append(time.perf_counter() - t)
        plain_cpu.append(time.process_time() - c)
        surface_module._untangle_poses = untangle_poses
    session_meta_mesh(s)                                     # writes the cache
    t = time.perf_counter()
    cached = session_meta_mesh(s)
    t_cached = time.perf_counter() - t
    assert cached.cached

    ctx = create_headless_context()
    r = Renderer(ctx)
    target = RenderTarget(ctx, (640, 360), 4, "auto")
    handles = {k: r.add_character(c.mesh) for k, c in zip("ab", s.characters)}
    handles[META_KEY] = r.add_meta_mesh(sm.mesh)
    ground, scale = measure_session(s)
    start, end = s.window
    times = np.linspace(start, end, args.frames + 2)[1:-1]
    cam = scene_camera(load_clip_scene(path, place_characters), target.aspect,
                       [session_frame(s, u, None, ground, scale) for u in np.linspace(0.0, s.duration, 13)])
    frames = {m: [bind_handles(session_frame(s, t, None, ground, scale, morph=m), handles) for t in times]
              for m in ("dissolve", "surface")}

    def one(kind, f):
        w0, c0 = time.perf_counter(), time.process_time()
        r.draw(f, cam.at(f.follow), target)
        target.resolve().read(components=3, alignment=1)
        ctx.finish()
        return time.perf_counter() - w0, time.process_time() - c0

    for k in range(min(5, len(times))):                     # warm up (shader compile, textures)
        one("dissolve", frames["dissolve"][k]), one("surface", frames["surface"][k])
    # Interleaved frame by frame, so load from other jobs hits both alike;
    # per kind the median over repeats of each frame, then the mean over frames.
    wall = {k: np.empty((args.repeat, len(times))) for k in frames}
    cpu = {k: np.empty((args.repeat, len(times))) for k in frames}
    for rep in range(args.repeat):
        for i in range(len(times)):
            for kind in (("dissolve", "surface") if (rep + i) % 2 == 0 else ("surface", "dissolve")):
                wall[kind][rep, i], cpu[kind][rep, i] = one(kind, frames[kind][i])
    best = {k: float(np.median(wall[k], 0).mean() * 1e3) for k in frames}
    cpu_ms = {k: float(np.median(cpu[k], 0).mean() * 1e3) for k in frames}
    res = {"machine": machine(), "build_s": min(builds), "build_cpu_s": min(build_cpu), "plain_s": min(plain), "plain_cpu_s": min(plain_cpu),
           "untangle_s": min(builds) - min(plain), "untangle_cpu_s": min(build_cpu) - min(plain_cpu),
           "cached_s": t_cached,
           "vertices": int(sm.mesh.num_vertices), "triangles": int(len(sm.mesh.triangles)),
           "dissolve_ms": best["dissolve"], "surface_ms": best["surface"],
           "ratio": best["surface"] / best["dissolve"],
           "dissolve_cpu_ms": cpu_ms["dissolve"], "surface_cpu_ms": cpu_ms["surface"],
           "cpu_ratio": cpu_ms["surface"] / cpu_ms["dissolve"], "renderer": ctx.info.get("GL_RENDERER", "")}
    print(f"correspondence build {res['build_s']:.3f} s wall, {res['build_cpu_s']:.3f} s CPU "
          f"(without untangling {res['plain_s']:.3f} s wall, {res['plain_cpu_s']:.3f} s CPU; "
          f"untangling {res['untangle_s']:.3f} s wall, {res['untangle_cpu_s']:.3f} s CPU; "
          f"cached {res['cached_s']:.3f} s), "
          f"{res['vertices']} vertices, {res['triangles']} triangles")
    print(f"640x360 draw+readback: dissolve {res['dissolve_ms']:.2f} ms, surface {res['surface_ms']:.2f} ms, "
          f"ratio {res['ratio']:.3f}; CPU time (all threads) {res['dissolve_cpu_ms']:.2f} / "
          f"{res['surface_cpu_ms']:.2f} ms, ratio {res['cpu_ratio']:.3f}  ({res['renderer']})")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2))
    target.release()
    r.release()
    ctx.release()
    return 0


if __name__ == "__main__":
    sys.exit(main())
