"""Per-frame cost of the live morph, beside three.js's AnimationMixer crossfade.

    .venv/bin/python benchmarks/bench_session.py [--frames 600] [--three-dir /tmp/threebench]
                                                 [--no-three] [--json [OUT.json]]

``--json``: the last line printed is one JSON object of per-character
medians in microseconds, ``{"ours": {"1": us, "100": us, "1000": us},
"three": {...}, "ours_numpy": {...}}`` (with a path, the full results are
written there too).

Ours: the built-in dog -> human scene (``assets/demo.scene.json``; meshes
3002 / 3502 vertices, 31 + 31 joints, 38 meta joints).  Per frame
:meth:`Session.evaluate` samples both clips, retargets them into the meta
frames, blends, runs FK and makes both characters' skinning matrices.

- ``evaluate(t)``: one character, times sweeping the timeline at 60 Hz
  (most frames are outside the window, where the work is the same: nothing
  is skipped when ``w`` is 0 or 1) and, separately, times inside the window.
- ``evaluate_batch(times, out=last)``: N characters, each its own clock
  (spread over the timeline), N = 1, 100, 1000: the time for the whole crowd
  per frame, reusing the previous frame's output arrays as a renderer would.

three.js (same run, node): an AnimationMixer per skeleton with two actions
crossfading (``crossFadeTo`` kept in progress, so both clips are sampled and
blended every frame), ``mixer.update(dt)`` then ``updateMatrixWorld(true)``,
on CMU 02_01 / 02_03 (walk / run, 31 joints -- plus the 7 End Site bones
three's BVHLoader adds, which it animates too).
It computes less than we do (one skeleton, no retargeting, no meta-skeleton,
no skinning matrices), so the comparison is generous to it.

Ours is timed twice in the same run: the compiled kernel
(:mod:`morphplayer.core.kernels`, waited for before timing; its load time
and the first frame before it is ready are reported) and the numpy paths
(``kernels.numpy_only()``), the kernel's fallback and reference.

Figures are medians and 99th percentiles over the frames; on a shared machine
they are noisy (other processes steal cores): rerun and compare medians.
"""
from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from common import DATA, ROOT, machine

sys.path.insert(0, str(ROOT))  # this checkout's package, not another install's
from morphplayer.resources import assets_dir  # noqa: E402


def per_frame(fn, frames: int, warmup: int = 20) -> dict:
    for k in range(warmup):
        fn(k)
    ts = np.empty(frames)
    for k in range(frames):
        t = time.perf_counter()
        fn(k)
        ts[k] = time.perf_counter() - t
    ts *= 1e3
    return {"median_ms": float(np.median(ts)), "p99_ms": float(np.percentile(ts, 99)), "frames": frames}


def ours(frames: int) -> dict:
    from morphplayer.core import kernels
    from morphplayer.player import load_session
    t0 = time.perf_counter()
    s = load_session(assets_dir() / "demo.scene.json")
    kernels.warm_up()  # the kernel loads in the background, as the player starts it
    t1 = time.perf_counter()
    s.evaluate(0.0)
    t2 = time.perf_counter()
    kernels.wait()
    out = {"meta_joints": s.meta.num_joints,
           "joints": [s.a.motion.skeleton.num_joints, s.b.motion.skeleton.num_joints],
           "load_ms": 1e3 * (t1 - t0), "first_frame_ms": 1e3 * (t2 - t1),
           "kernel_ready_ms": 1e3 * (time.perf_counter() - t0), "kernel": kernels.status()}
    out.update(timed(s, frames))
    with kernels.numpy_only():
        out["numpy"] = timed(s, frames)
    return out


def timed(s, frames: int) -> dict:
    out = {}
    dur, (w0, w1) = s.duration, s.window
    out["evaluate"] = per_frame(lambda k: s.evaluate((k / 60.0) % dur), frames)
    out["evaluate_window"] = per_frame(lambda k: s.evaluate(w0 + (k / 60.0) % (w1 - w0)), frames)
    out["batch"] = {}
    for n in (1, 100, 1000):
        base = np.linspace(0.0, dur, n, endpoint=False)
        f = max(20, frames // max(1, n // 50))
        box = [None]

        def frame(k, base=base, box=box):  # a renderer reuses last frame's arrays (out=)
            box[0] = s.evaluate_batch((base + k / 60.0) % dur, out=box[0])
        out["batch"][str(n)] = per_frame(frame, f, warmup=5)
    return out


def three_js(three_dir: Path, frames: int) -> list:
    if not shutil.which("node"):
        print("three.js: node not found, comparison skipped")
        return []
    if not (three_dir / "node_modules" / "three").exists():
        if not shutil.which("npm"):
            print("three.js: npm not found, comparison skipped")
            return []
        three_dir.mkdir(parents=True, exist_ok=True)
        print(f"three.js: installing 'three' into {three_dir} ...", flush=True)
        r = subprocess.run(["npm", "install", "--no-audit", "--no-fund", "--prefix", str(three_dir), "three"],
                           capture_output=True, text=True)
        if r.returncode != 0:
            print(f"three.js: npm install failed, comparison skipped\n{r.stderr[-400:]}")
            return []
    a, b = DATA / "bvh" / "02_01.bvh", DATA / "bvh" / "02_03.bvh"
    if not (a.exists() and b.exists()):
        print(f"three.js: {a} / {b} not found (set MORPHPLAYER_TEST_DATA), comparison skipped")
        return []
    script = three_dir / "bench_session_three.mjs"
    shutil.copyfile(ROOT / "benchmarks" / "bench_session_three.mjs", script)
    with tempfile.NamedTemporaryFile("w", suffix=".json", dir=three_dir, delete=False) as f:
        json.dump({"clip_a": str(a), "clip_b": str(b), "counts": [1, 100, 1000], "frames": frames,
                   "dt": 1 / 60}, f)
        job = f.name
    try:
        r = subprocess.run(["node", str(script), job], capture_output=True, text=True, cwd=three_dir)
    finally:
        Path(job).unlink(missing_ok=True)
    if r.returncode != 0:
        print(f"three.js: node failed, comparison skipped\n{r.stderr[-600:]}")
        return []
    ver = json.loads((three_dir / "node_modules" / "three" / "package.json").read_text())["version"]
    node = subprocess.run(["node", "--version"], capture_output=True, text=True).stdout.strip()
    rows = [json.loads(line) for line in r.stdout.splitlines() if line.startswith("{")]
    for row in rows:
        row["three"] = ver
        row["node"] = node
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=600)
    ap.add_argument("--three-dir", type=Path, default=Path(tempfile.gettempdir()) / "threebench")
    ap.add_argument("--no-three", action="store_true")
    ap.add_argument("--json", nargs="?", const="", default=None, metavar="OUT.json",
                    help="print per-character medians (us) as JSON on the last line; a path: full results too")
    args = ap.parse_args()
    if not (assets_dir() / "demo.scene.json").exists():
        sys.exit("bench_session: assets/demo.scene.json not found (python -m morphplayer.assetgen.build)")
    res = {"machine": machine(), "ours": ours(args.frames)}
    res["three"] = [] if args.no_three else three_js(args.three_dir, args.frames)
    o = res["ours"]
    print(f"machine: {res['machine']}")
    print(f"scene: built-in dog -> human, {o['joints'][0]} + {o['joints'][1]} joints, {o['meta_joints']} meta joints")
    print(f"{'what':<44}{'N':>6}{'median':>11}{'p99':>11}{'per char':>11}")

    def row(what, n, r):
        print(f"{what:<44}{n:>6}{r['median_ms'] * 1e3:>9.1f}us{r['p99_ms'] * 1e3:>9.1f}us"
              f"{r['median_ms'] * 1e3 / n:>9.2f}us")
    k = o["kernel"]
    print(f"kernel: {k['status']} (on-disk cache: {k['cached']}), ready {o['kernel_ready_ms']:.0f} ms after "
          f"the load began (load {o['load_ms']:.0f} ms); first frame {o['first_frame_ms']:.2f} ms")
    for tag, oo in (("", o), (" [numpy]", o["numpy"])):
        row("Session.evaluate(t), timeline" + tag, 1, oo["evaluate"])
        row("Session.evaluate(t), inside the window" + tag, 1, oo["evaluate_window"])
        for n, r in oo["batch"].items():
            row("Session.evaluate_batch(times)" + tag, int(n), r)
    for t in res["three"]:
        row(f"three.js {t['three']} mixer crossfade ({t['joints']} joints)", t["n"], t)
    print("targets: evaluate no slower than three.js's; the crowd ahead of it")
    if args.json is not None:
        if args.json:
            Path(args.json).write_text(json.dumps(res, indent=1))

        def per_char(oo):
            d = {"1": oo["evaluate"]["median_ms"] * 1e3}
            d.update({n: r["median_ms"] * 1e3 / int(n) for n, r in oo["batch"].items() if n != "1"})
            return d
        three = {str(t["n"]): t["median_ms"] * 1e3 / t["n"] for t in res["three"]}
        print(json.dumps({"ours": per_char(o), "three": three, "ours_numpy": per_char(o["numpy"])}))


if __name__ == "__main__":
    main()
