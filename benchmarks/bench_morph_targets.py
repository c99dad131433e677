"""Morph targets in the vertex shader: render cost against the same mesh
without targets, in one run.

    .venv/bin/python benchmarks/bench_morph_targets.py [--frames 40] [--repeat 5] [--targets 9,48]
                                                       [--surface-targets 9]

CesiumMan (3273 vertices) as shipped and copies with ``T`` targets
(``tests/io/morph_files.py``), every weight non-zero (the shader skips zero
weights, so this is the worst case); 640x360 draw + readback on llvmpipe,
the kinds interleaved frame by frame, per frame the median of ``--repeat``;
wall and process CPU time.  The ratio to the plain mesh is the figure.

The surface morph (issue 15): Fox -> CesiumMan (copies with
``--surface-targets`` targets each, Fox's Walk and CesiumMan's clip
animating them) as one meta-mesh inside the window, against the same
meta-mesh without its targets (same geometry, same frames, interleaved):
each vertex carries both sides' deltas, so ``TA + TB`` targets are blended.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from benchmarks.common import DATA, machine  # noqa: E402


def time_draw(r, fr, cam, target, repeat):
    """Median wall and CPU milliseconds of drawing ``fr`` and reading it back."""
    ws, cs = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        r.draw(fr, cam, target)
        target.resolve().read(components=3, alignment=1)
        ws.append(time.perf_counter() - t0)
        cs.append(time.process_time() - c0)
    return np.median(ws) * 1e3, np.median(cs) * 1e3


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--targets", default="9,48")
    ap.add_argument("--surface-targets", type=int, default=9, help="targets on each side of the surface morph (0: skip)")
    args = ap.parse_args(argv)
    from morphplayer.render import Camera, CharacterDraw, Frame, RenderTarget, Renderer
    from morphplayer.render.context import create_headless_context
    from morphplayer.core.skinning import pose_skinning_matrices
    from morphplayer.io.gltf import read_gltf
    from tests.io.morph_files import morph_copy

    src = DATA / "gltf" / "CesiumMan.glb"
    tmp = Path(tempfile.mkdtemp(prefix="bench_morph_"))
    kinds = {"plain": read_gltf(src)}
    for T in (int(x) for x in args.targets.split(",")):
        morph_copy(src, tmp / f"m{T}.glb", T=T, animate=False)
        kinds[f"T={T}"] = read_gltf(tmp / f"m{T}.glb")
    ctx = create_headless_context()
    r = Renderer(ctx)
    target = RenderTarget(ctx, (640, 360), 4)
    handles = {k: r.add_character(a.mesh) for k, a in kinds.items()}
    motion = next(iter(kinds["plain"].animations.values()))
    mesh = kinds["plain"].mesh
    frames = np.linspace(0, motion.num_frames - 1, args.frames).round().astype(int)
    skins = pose_skinning_matrices(mesh, motion.local_rot[frames], motion.root_pos[frames],
                                   None if motion.local_pos is None else motion.local_pos[frames])
    cam = Camera(target=(0.0, 0.6, 0.0), distance=2.5)
    wall = {k: [] for k in kinds}
    cpu = {k: [] for k in kinds}
    for i in range(len(frames)):
        for k, a in kinds.items():
            mw = None if a.mesh.morph is None else np.full(a.mesh.morph.count, 0.5)
            fr = Frame([CharacterDraw(handles[k], skins[i], morph_weights=mw)], [], scale=1.2)
            w_ms, c_ms = time_draw(r, fr, cam, target, args.repeat)
            wall[k].append(w_ms)
            cpu[k].append(c_ms)
    print(machine())
    base_w, base_c = np.mean(wall["plain"]), np.mean(cpu["plain"])
    for k in kinds:
        w, c = np.mean(wall[k]), np.mean(cpu[k])
        print(f"{k:8s} wall {w:6.1f} ms ({w / base_w:.2f}x)  cpu {c:6.1f} ms ({c / base_c:.2f}x)")
    if args.surface_targets > 0:
        surface(r, target, tmp, args)
    target.release()
    r.release()
    return 0


def surface(r, target, tmp, args) -> None:
    """The surface meta-mesh with and without its targets (module docstring)."""
    from dataclasses import replace

    from morphplayer.io.mapfile import read_mapfile
    from morphplayer.player.scene import load_character
    from morphplayer.player.session import Session
    from morphplayer.render import Camera
    from morphplayer.render.scene import bind_handles
    from morphplayer.render.session_frames import META_KEY, session_frame, session_meta_mesh
    from tests.io.morph_files import morph_copy

    T = args.surface_targets
    fox, man = tmp / "fox.glb", tmp / "man.glb"
    morph_copy(DATA / "gltf" / "Fox.glb", fox, T=T, anim=1, prefix="fox")
    morph_copy(DATA / "gltf" / "CesiumMan.glb", man, T=T)
    s = Session(load_character(f"{fox}#Walk", units="cm"), load_character(str(man), key="b"),
                read_mapfile(ROOT / "tests" / "data" / "map_fox_cesiumman.json"))
    t0 = time.perf_counter()
    mm = session_meta_mesh(s, use_cache=False).mesh
    build = time.perf_counter() - t0
    kinds = {"surface": r.add_meta_mesh(replace(mm, morph=None, morph_split=0)),
             f"surface T={T}+{T}": r.add_meta_mesh(mm)}
    start, end = s.window
    times = np.linspace(start, end, args.frames + 2)[1:-1]
    wall = {k: [] for k in kinds}
    cpu = {k: [] for k in kinds}
    for t in times:
        f = session_frame(s, float(t), morph="surface")
        cam = Camera(target=tuple(float(x) for x in f.follow), distance=3.0)
        for k, h in kinds.items():
            fr = bind_handles(f, {META_KEY: h})
            if k == "surface":
                fr.characters[0].morph_weights = None
            else:   # every weight non-zero: the worst case, as above
                fr.characters[0].morph_weights = np.full(2 * T, 0.5)
            w_ms, c_ms = time_draw(r, fr, cam, target, args.repeat)
            wall[k].append(w_ms)
            cpu[k].append(c_ms)
    print(f"surface morph Fox -> CesiumMan, {mm.num_vertices} meta vertices (meta-mesh built in {build:.1f} s)")
    base_w, base_c = np.mean(wall["surface"]), np.mean(cpu["surface"])
    for k in kinds:
        w, c = np.mean(wall[k]), np.mean(cpu[k])
        print(f"{k:18s} wall {w:6.1f} ms ({w / base_w:.2f}x)  cpu {c:6.1f} ms ({c / base_c:.2f}x)")


if __name__ == "__main__":
    sys.exit(main())
