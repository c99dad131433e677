"""Batch throughput on Dask (issue 14) and the per-task overheads a cluster
projection needs; not part of the test suite.

    MORPHPLAYER_TEST_DATA=../shared/data python benchmarks/bench_batch.py [--clips N] [--markdown]

1. Tasks per second of a real job (CMU clips onto a glTF character and a BVH
   skeleton: suggest, retarget, BVH, 12-frame 320x180 contact sheet) for 1
   and 2 workers, as processes and as threads, counted from submission to
   the last result (the cluster's start is reported apart).
2. Per-task overheads, measured here: the Dask round trip of an empty task
   (scheduler + worker + messages), the EGL context and Renderer creation a
   worker saves by keeping them, the driver's manifest append (fsync), the
   input hashing, the bytes each task reads and writes; and the task's own
   work, split into stages, on one warm worker state.
3. A projection for 100 nodes from those figures (printed with its
   assumptions): which resource saturates first.
"""
from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.common import DATA, machine  # noqa: E402

CLIPS = ["09_01.bvh", "02_03.bvh", "02_01.bvh", "07_01.bvh", "cmu_12_01_walk.bvh"]
GROUP = 32        # the group size the projection tries
TARGETS = ["corpus/files/quaternius_knight.glb", "corpus/files/makehuman_mhx_walk1.bvh"]


def _job(out, clips):
    from morphplayer.batch.jobfile import job_from_dict
    return job_from_dict({"out": str(out), "size": "320x180", "outputs": ["bvh", "sheet"],
                          "sources": [str(DATA / "bvh" / c) for c in clips],
                          "targets": [str(DATA / t) for t in TARGETS]}, out.parent)


def throughput(tmp: Path, clips, workers: int, threads: bool) -> dict:
    from morphplayer.batch.runner import run_batch
    out = tmp / f"out_{workers}{'t' if threads else 'p'}"
    res = run_batch(_job(out, clips), workers=workers, threads=threads, quiet=True)
    assert res["failed"] == 0, res["failures"]
    shutil.rmtree(out)
    return {"workers": workers, "mode": "threads" if threads else "processes", "tasks": res["ran"],
            "startup_s": res["startup_seconds"], "tasks_per_s": res["tasks_per_second"],
            "wall_s": res["seconds"]}


def _noop(x):
    return x


def dask_overhead(n: int = 2000) -> dict:
    """Per empty task through a LocalCluster of 2 worker processes: the wall
    time, and the CPU time of this process, which holds the scheduler (and the
    client): what one scheduler core spends per task."""
    from distributed import Client, LocalCluster
    import logging
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=":0",
                      silence_logs=logging.CRITICAL) as c, Client(c) as client:
        client.gather(client.map(_noop, range(50), pure=False))       # warm
        t0, c0 = time.perf_counter(), time.process_time()
        client.gather(client.map(_noop, range(n), pure=False))
        dt, dc = time.perf_counter() - t0, time.process_time() - c0
    return {"tasks": n, "per_task_ms": 1e3 * dt / n, "tasks_per_s": n / dt, "scheduler_cpu_ms": 1e3 * dc / n}


def gl_overheads(repeat: int = 5) -> dict:
    from morphplayer.render.context import create_headless_context, describe
    from morphplayer.render.renderer import Renderer
    ts, tr = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        ctx = create_headless_context()
        ts.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        Renderer(ctx).release()
        tr.append(time.perf_counter() - t0)
        gl = describe(ctx)
        ctx.release()
    return {"context_ms": 1e3 * float(np.median(ts)), "renderer_ms": 1e3 * float(np.median(tr)), "gl": gl}


def driver_overheads(tmp: Path, clips) -> dict:
    from morphplayer.batch.manifest import Manifest
    from morphplayer.batch.tasks import FileHashes, expand
    m = Manifest(tmp / "m")
    rec = {"id": "x" * 30, "key": "0" * 64, "status": "ok", "seconds": 0.5, "worker": "host:1",
           "outputs": [{"path": "retarget.bvh", "bytes": 123456, "sha256": "0" * 64}] * 3}
    t0 = time.perf_counter()
    for k in range(200):
        m.append({**rec, "id": f"t{k}"})
    append_ms = 1e3 * (time.perf_counter() - t0) / 200
    m.close()
    job = _job(tmp / "o", clips)
    t0 = time.perf_counter()
    tasks = expand(job, FileHashes())
    expand_ms = 1e3 * (time.perf_counter() - t0) / len(tasks)
    return {"manifest_append_ms": append_ms, "expand_and_hash_ms_per_task": expand_ms}


def stages(tmp: Path, clips) -> dict:
    """The work of one task on a warm worker state, per stage (median over tasks)."""
    from morphplayer.batch.tasks import expand
    from morphplayer.batch.worker import WorkerState, run_task
    tasks = expand(_job(tmp / "s", clips))
    state = WorkerState()
    t0 = time.perf_counter()
    state.context()
    cold_ctx = time.perf_counter() - t0
    for t in tasks[:2]:
        run_task(t, state)                      # warm: imports, characters, shaders' first compile
    shutil.rmtree(tmp / "s")
    total, read, wrote = [], [], []
    for t in tasks:
        r = run_task(t, state)
        assert r["status"] == "ok", r["error"]
        total.append(r["seconds"])
        read.append(Path(t.a.split("#")[0]).stat().st_size)   # the target: once per worker (cached)
        wrote.append(sum(o["bytes"] for o in r["outputs"]))
    # the stages of one representative pair, timed apart
    from morphplayer.batch.sheet import motion_scene, render_sheet
    from morphplayer.batch.work import suggested_map
    from morphplayer.io.retarget_run import retarget_loaded
    from morphplayer.io.bvh import format_bvh
    t = tasks[0]
    st = {}
    t0 = time.perf_counter(); WorkerState().load(t.a); st["load clip (cold)"] = time.perf_counter() - t0
    t0 = time.perf_counter(); WorkerState().load(t.b); st["load target (cold)"] = time.perf_counter() - t0
    src, *_ = state.load(t.a)
    tgt, asset, place, mesh = state.load(t.b)
    t0 = time.perf_counter(); mp = suggested_map(src, tgt, t.a, t.b, False); st["map suggest"] = time.perf_counter() - t0
    t0 = time.perf_counter(); done = retarget_loaded(src, tgt, place, mp, [None, None], (t.a, t.b))
    st["retarget"] = time.perf_counter() - t0
    t0 = time.perf_counter(); format_bvh(done.motion); st["format BVH"] = time.perf_counter() - t0
    ctx = state.context()
    with ctx:
        t0 = time.perf_counter()
        render_sheet(ctx, motion_scene(t.b, done.canonical, mesh), tmp / "sheet.png", (320, 180), 12)
        st["contact sheet (12 frames)"] = time.perf_counter() - t0
    state.close()
    return {"task_s_median": float(np.median(total)), "task_s_mean": float(np.mean(total)),
            "bytes_read": float(np.mean(read)), "bytes_written": float(np.mean(wrote)),
            "cold_context_s": cold_ctx, "stages_s": st, "pair": t.id}


def project(tp: dict, over: dict, nodes: int = 100, cores: int = 32) -> list:
    """Demand of ``nodes`` x ``cores`` workers at the measured task time,
    against what each shared resource serves."""
    workers = nodes * cores
    task_s = over["stages"]["task_s_mean"]
    demand = workers / task_s                                    # tasks/s the workers could do
    sched = 1e3 / over["dask"]["scheduler_cpu_ms"]               # one scheduler core, busy only with us
    driver = 1e3 / over["driver"]["manifest_append_ms"]          # hashing is done before the run
    io = over["stages"]["bytes_read"] + over["stages"]["bytes_written"]
    rows = [("workers' demand", demand, f"{workers} workers / {task_s:.3g} s per task"),
            ("Dask scheduler, 1 pair a task", sched,
             f"1 / {over['dask']['scheduler_cpu_ms']:.3g} ms scheduler+client CPU per task (measured)"),
            (f"Dask scheduler, --group {GROUP}", GROUP * sched, f"{GROUP} pairs per Dask task"),
            ("driver's manifest", driver, f"1 / {over['driver']['manifest_append_ms']:.3g} ms a record "
             f"(hashing before the run: {over['driver']['expand_and_hash_ms_per_task'] * 100:.0f} s for 100k pairs)"),
            ("shared file system at 1 GB/s", 1e9 / io, f"{io / 1e6:.2f} MB read (the clip) + written per task"),
            ("EGL contexts", float("inf"), "one per worker for its life: "
             f"{over['gl']['context_ms']:.0f} ms once, never per task")]
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clips", type=int, default=4, help="CMU clips in the job (x2 targets = tasks)")
    ap.add_argument("--markdown", action="store_true")
    a = ap.parse_args()
    clips = CLIPS[:a.clips]
    if not all((DATA / "bvh" / c).exists() for c in clips):
        print(f"needs the real data in {DATA} (MORPHPLAYER_TEST_DATA)", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        tp = [throughput(tmp, clips, w, th) for th in (False, True) for w in (1, 2)]
        over = {"dask": dask_overhead(), "gl": gl_overheads(), "driver": driver_overheads(tmp, clips),
                "stages": stages(tmp, clips)}
    rows = project(tp, over)
    import os
    print(f"machine: {machine()}; GL: {over['gl']['gl']}; load average {os.getloadavg()[0]:.1f}")
    print("\n| workers | kind | tasks | cluster start (s) | tasks/s | wall (s) |\n|---|---|---|---|---|---|")
    for r in tp:
        print(f"| {r['workers']} | {r['mode']} | {r['tasks']} | {r['startup_s']:.2f} | {r['tasks_per_s']:.3f} | "
              f"{r['wall_s']:.2f} |")
    s = over["stages"]
    print(f"\nper task (warm worker, in-process, {s['pair']} stages): mean {s['task_s_mean']:.3f} s, "
          f"median {s['task_s_median']:.3f} s; reads {s['bytes_read'] / 1e3:.0f} kB, "
          f"writes {s['bytes_written'] / 1e3:.0f} kB")
    for k, v in s["stages_s"].items():
        print(f"  {k:28s} {1e3 * v:8.1f} ms")
    print(f"\nDask empty-task round trip: {over['dask']['per_task_ms']:.3f} ms ({over['dask']['tasks_per_s']:.0f}/s, "
          f"2 worker processes; scheduler+client CPU {over['dask']['scheduler_cpu_ms']:.3f} ms a task); EGL context {over['gl']['context_ms']:.1f} ms, Renderer "
          f"{over['gl']['renderer_ms']:.1f} ms (first context of a process: {1e3 * s['cold_context_s']:.0f} ms); "
          f"manifest append {over['driver']['manifest_append_ms']:.3f} ms, expand+hash "
          f"{over['driver']['expand_and_hash_ms_per_task']:.3f} ms per task")
    print("\n100 nodes x 32 cores projection (tasks/s each resource serves):\n| resource | tasks/s | from |\n|---|---|---|")
    for name, rate, why in rows:
        print(f"| {name} | {'unbounded' if rate == float('inf') else f'{rate:,.0f}'} | {why} |")
    limit = min([r for r in rows[1:] if "--group" not in r[0]], key=lambda r: r[1])
    print(f"\nfirst to saturate: {limit[0]} ({limit[1]:,.0f} tasks/s against a demand of {rows[0][1]:,.0f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
