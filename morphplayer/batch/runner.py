"""Run a :class:`~.jobfile.Job` on Dask distributed.

``scheduler=None``: a ``LocalCluster`` of ``workers`` worker processes (or
threads of this process, ``threads=True``), one task at a time each;
``scheduler="tcp://HOST:PORT"``: a running cluster, whose workers must see
the job's paths (a shared file system) and have morphplayer installed.

The driver (this process) alone reads and writes the manifest and the
reports; workers write the task outputs.  One batch at a time per output
folder (a lock file, freed by the kernel if the run is killed); a killed
run's half-written temporary files are removed when the next one starts.
"""
from __future__ import annotations

import contextlib
import importlib.util
import logging
import sys
import time
from pathlib import Path

from ..errors import InputError, output_folder
from .manifest import Manifest
from .report import summary_doc, write_index, write_summary
from .tasks import FileHashes, expand
from .worker import BatchPlugin, PLUGIN_NAME, one_line, run_tasks

__all__ = ["run_batch", "BatchResult"]


class BatchResult(dict):
    """The summary dict (:mod:`.report`), plus ``exit_code``: 0 when every
    task is ok and matches its golden, else 1."""

    @property
    def exit_code(self) -> int:
        return 0 if self["failed"] == 0 and self["golden_differs"] == 0 else 1


@contextlib.contextmanager
def _lock(folder: Path):
    """Hold ``folder/.batch.lock`` for the run (POSIX ``flock``: released
    when the process dies, so a killed run never blocks the next)."""
    try:
        import fcntl
    except ImportError:   # not POSIX: no lock
        yield
        return
    f = open(folder / ".batch.lock", "a")   # "a": the lock file itself stays as it was
    try:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise InputError(folder, "another morphplayer batch is writing into this folder") from None
        yield
    finally:
        f.close()


def _remove_stale_temps(folder: Path) -> int:
    """Delete atomic-write temporaries (``.NAME.*.tmp``) a killed run left."""
    n = 0
    for p in list(folder.glob(".*.tmp")) + list(folder.glob("*/.*.tmp")):
        with contextlib.suppress(OSError):
            p.unlink()
            n += 1
    return n


@contextlib.contextmanager
def _client(scheduler, workers: int, threads: bool):
    from distributed import Client, LocalCluster
    if scheduler:
        try:
            client = Client(scheduler, timeout="20s")
        except OSError as e:
            raise InputError("--scheduler", f"cannot reach the scheduler at {scheduler}: {e}") from None
        try:
            yield client
        finally:
            client.close()
        return
    # A free port, not 8787: several batches (or a notebook) may run at once.
    # Workers' own logs stay quiet: a task's failure comes back as its record
    # (a worker that dies on one as KilledWorker), and at shutdown a worker
    # may log a heartbeat to the closed scheduler as an ERROR with traceback.
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=not threads,
                      dashboard_address=":0", silence_logs=logging.CRITICAL) as cluster, Client(cluster) as client:
        yield client


def _dashboard(client) -> str | None:
    # Without bokeh the scheduler's HTTP port serves only /health, /metrics...
    if importlib.util.find_spec("bokeh") is None:
        return None
    try:
        return client.dashboard_link
    except Exception:  # noqa: BLE001 -- no dashboard service
        return None


def _say(stream, quiet, msg):
    if not quiet:
        print(f"morphplayer: {msg}", file=stream, flush=True)


def run_batch(job, scheduler: str | None = None, workers: int = 2, threads: bool = False,
              quiet: bool = False, retry_failed: bool = False, stream=None, group: int = 1) -> BatchResult:
    """Run every task of ``job`` not done already; write the manifest,
    ``summary.json`` and ``index.html`` in ``job.out``; return the summary.

    ``group``: tasks per Dask task (1: one each).  On a large cluster the
    scheduler's cost per task is the limit (BENCHMARKS.md); groups divide it,
    at the price of coarser balancing and of a killed run redoing a group."""
    if not 1 <= int(group) <= 10_000:
        raise InputError("--group", f"{group} tasks per group is outside 1 .. 10000")
    stream = stream or sys.stderr
    t_start = time.perf_counter()
    out = output_folder(job.out)
    tasks = expand(job, FileHashes())
    with _lock(out):
        _remove_stale_temps(out)
        manifest = Manifest(out)
        records, skipped = {}, set()
        for t in tasks:
            rec = manifest.done(t, retry_failed)
            if rec is not None:
                records[t.id] = rec
                skipped.add(t.id)
        todo = [t for t in tasks if t.id not in skipped]
        meta = {"workers": 0, "scheduler": None, "dashboard": None}
        t_run = time.perf_counter()
        if todo:
            try:
                with _client(scheduler, workers, threads) as client:
                    _run_on(client, todo, tasks, skipped, records, manifest, meta, quiet, stream, t_run, group)
            finally:
                manifest.close()
        elif not quiet:
            _say(stream, quiet, f"all {len(tasks)} tasks are done already (manifest {manifest.path})")
        meta.update(seconds=round(time.perf_counter() - t_start, 3))
        meta.setdefault("startup_seconds", None)
        meta.setdefault("tasks_per_second", None)
        doc = BatchResult(summary_doc(tasks, records, skipped, meta))
        write_summary(out, doc)
        index = write_index(out, doc)
    for f in doc["failures"]:
        _say(stream, quiet, f"failed {f['id']}: {f['error']}")
    for g in doc["golden_failures"]:
        _say(stream, quiet, f"differs {g['id']}: {g['message']}")
    _say(stream, quiet, f"{doc['tasks']} tasks: {doc['ok']} ok, {doc['failed']} failed, "
                        f"{doc['golden_differs']} differ from the golden, {doc['skipped']} done before; "
                        f"{index}")
    return doc


def _run_on(client, todo, tasks, skipped, records, manifest, meta, quiet, stream, t_run, group):
    from distributed import as_completed
    client.register_plugin(BatchPlugin(), name=PLUGIN_NAME)
    info = client.scheduler_info()
    meta.update(workers=len(info.get("workers", {})), scheduler=info.get("address"), dashboard=_dashboard(client))
    _say(stream, quiet, f"{len(todo)} of {len(tasks)} tasks to run on {meta['workers']} workers "
                        f"({meta['scheduler']}); dashboard: "
                        + (meta["dashboard"] or "off (pip install bokeh to have one)"))
    t_submit = time.perf_counter()
    meta["startup_seconds"] = round(t_submit - t_run, 3)   # cluster start, plugin setup
    # Groups of `group` tasks in job order (a clip's targets together: the
    # worker's cache loads the clip once); the scheduler sees one task a group.
    groups = [todo[k:k + group] for k in range(0, len(todo), group)]
    futures = client.map(run_tasks, groups, pure=False,
                         key=[f"morphplayer-{g[0].id}-{g[0].key[:12]}-{len(g)}" for g in groups])
    by_key = {f.key: g for f, g in zip(futures, groups)}
    from tqdm import tqdm
    with tqdm(total=len(tasks), initial=len(skipped), unit="task", file=stream, disable=quiet,
              dynamic_ncols=True, smoothing=0.1,
              mininterval=0.1 if getattr(stream, "isatty", lambda: False)() else 10.0) as bar:
        for fut in as_completed(futures):
            g = by_key[fut.key]
            try:
                recs = fut.result()
            except Exception as e:  # noqa: BLE001 -- the worker died on it (KilledWorker) or could not run it
                recs = [{"id": t.id, "key": t.key, "kind": t.kind, "status": "failed", "outputs": [],
                         "error": one_line(e), "golden": None, "seconds": None, "worker": None} for t in g]
            for t, rec in zip(g, recs):
                manifest.append(rec)
                records[t.id] = rec
                if rec["status"] != "ok":
                    bar.write(f"morphplayer: failed {t.id}: {rec['error']}", file=stream)
            bar.update(len(g))
            fut.release()
    # Throughput of the tasks themselves (from submission): what scales with workers.
    meta["tasks_per_second"] = round(len(todo) / max(time.perf_counter() - t_submit, 1e-9), 4)
