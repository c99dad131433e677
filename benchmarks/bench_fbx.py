"""FBX through Blender: reading (converted once, then cached) and writing,
against the same work in glTF, in one run.

    MORPHPLAYER_BPY_PATH=DIR .venv/bin/python benchmarks/bench_fbx.py [--repeat 3]

Reading: ``load_motion_and_asset`` of an FBX with an empty cache (Blender
converts it: a child process, bpy's start included) and again with the
conversion cached, next to reading the GLB it came from.  Files: the fox
(Fox.glb written as FBX by Blender here) and assimp's ``huesitos.fbx`` where
``assimp-testmodels`` is installed.  Writing: ``retarget`` of CMU 02_01 onto
the fox and ``transition`` Fox#Walk -> CesiumMan, ``-o .glb`` and
``-o .fbx`` interleaved.  Best of ``--repeat`` wall times; the load average
is printed with the figures.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.common import DATA, machine  # noqa: E402


def _wall(fn) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    from morphplayer.cli import main as cli
    from morphplayer.io import fbx
    from morphplayer.io.load import load_motion_and_asset
    if fbx.blender() is None:
        print("Blender (bpy) not found: set MORPHPLAYER_BPY_PATH or MORPHPLAYER_BPY_PYTHON", file=sys.stderr)
        return 2
    work = Path(tempfile.mkdtemp(prefix="bench-fbx-"))
    os.environ["MORPHPLAYER_CACHE_DIR"] = str(work / "cache")
    fox_glb = DATA / "gltf" / "Fox.glb"
    fox_fbx = fbx.gltf_to_fbx(fox_glb, work / "fox.fbx")
    reads = [("Fox (24 joints, 1728 vertices, 3 clips)", fox_fbx, fox_glb)]
    hues = Path(os.environ.get("MORPHPLAYER_ASSIMP_MODELS", "/usr/share/assimp/models")) / "FBX" / "huesitos.fbx"
    if hues.is_file():
        reads.append(("assimp huesitos.fbx (11 joints, 128 vertices)", hues, None))
    print(f"{machine()}; load average {os.getloadavg()[0]:.2f} at start")
    print("| file | first read (converts) | cached read | the GLB itself |\n| --- | --- | --- | --- |")
    for label, f, glb in reads:
        first, cached, direct = [], [], []
        for k in range(args.repeat):
            os.environ["MORPHPLAYER_CACHE_DIR"] = str(work / f"cache{k}")   # empty: converts
            first.append(_wall(lambda: load_motion_and_asset(f)))
            cached.append(_wall(lambda: load_motion_and_asset(f)))
            if glb is not None:
                direct.append(_wall(lambda: load_motion_and_asset(glb)))
        d = f"{min(direct) * 1e3:.0f} ms" if direct else "-"
        print(f"| {label} | {min(first):.2f} s | {min(cached) * 1e3:.0f} ms | {d} |")
    maps = ROOT / "tests" / "data"
    jobs = {
        "retarget 02_01 (344 frames) onto Fox": lambda o: cli(
            ["retarget", str(DATA / "bvh" / "02_01.bvh"), "--onto", str(fox_glb), "--map",
             str(maps / "map_cmu_fox.json"), "-o", str(o), "--quiet"]),
        "transition Fox#Walk -> CesiumMan (59 frames, both meshes)": lambda o: cli(
            ["transition", f"{fox_glb}#Walk", str(DATA / "gltf" / "CesiumMan.glb"), "--map",
             str(maps / "map_fox_cesiumman.json"), "-o", str(o), "--quiet"]),
    }
    print("\n| command | -o .glb | -o .fbx | .fbx / .glb |\n| --- | --- | --- | --- |")
    for label, job in jobs.items():
        t = {".glb": [], ".fbx": []}
        for _ in range(args.repeat):
            for ext in t:
                out = work / f"out{ext}"
                t[ext].append(_wall(lambda: job(out)))
        g, f = min(t[".glb"]), min(t[".fbx"])
        print(f"| {label} | {g:.2f} s | {f:.2f} s | {f / g:.1f} |")
    print(f"\nload average {os.getloadavg()[0]:.2f} at the end")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
