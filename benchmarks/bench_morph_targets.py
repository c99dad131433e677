"""Morph targets in the vertex shader: render cost against the same mesh
without targets, in one run.

    .venv/bin/python benchmarks/bench_morph_targets.py [--frames 40] [--repeat 5] [--targets 9,48]

CesiumMan (3273 vertices) as shipped and copies with ``T`` targets
(``tests/io/morph_files.py``), every weight non-zero (the shader skips zero
weights, so this is the worst case); 640x360 draw + readback on llvmpipe,
the kinds interleaved frame by frame, per frame the median of ``--repeat``;
wall and process CPU time.  The ratio to the plain mesh is the figure.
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--targets", default="9,48")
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
            ws, cs = [], []
            for _ in range(args.repeat):
                t0, c0 = time.perf_counter(), time.process_time()
                r.draw(fr, cam, target)
                target.resolve().read(components=3, alignment=1)
                ws.append(time.perf_counter() - t0)
                cs.append(time.process_time() - c0)
            wall[k].append(np.median(ws) * 1e3)
            cpu[k].append(np.median(cs) * 1e3)
    print(machine())
    base_w, base_c = np.mean(wall["plain"]), np.mean(cpu["plain"])
    for k in kinds:
        w, c = np.mean(wall[k]), np.mean(cpu[k])
        print(f"{k:8s} wall {w:6.1f} ms ({w / base_w:.2f}x)  cpu {c:6.1f} ms ({c / base_c:.2f}x)")
    target.release()
    r.release()
    return 0


if __name__ == "__main__":
    sys.exit(main())
