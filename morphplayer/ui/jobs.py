"""Background work for the UI: file loading, video encoding.

The frame loop never waits on file I/O.  A job runs ``work(progress)`` on a
worker thread (``progress(fraction)`` updates the bar the status line shows);
its result is handed to ``on_done`` *on the UI thread*, in
:meth:`Jobs.poll`, which the app calls once per frame, so results are
applied to the Session between two frames and never concurrently with
drawing.  GL work stays on the UI thread (the context is current there).
"""
from __future__ import annotations

import queue
import threading
from concurrent.futures import ThreadPoolExecutor


class Job:
    def __init__(self, label: str):
        self.label = label
        self.progress = 0.0
        self.cancelled = threading.Event()
        self.future = None

    def set_progress(self, fraction: float) -> None:
        self.progress = float(min(max(fraction, 0.0), 1.0))

    def cancel(self) -> None:
        self.cancelled.set()

    @property
    def done(self) -> bool:
        return self.future is not None and self.future.done()


class Jobs:
    def __init__(self, workers: int = 2, report=None):
        self.report = report           # called with exceptions a callback raised
        self._pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="morphplayer-job")
        self._results: queue.Queue = queue.Queue()
        self._running: list[Job] = []

    def submit(self, label: str, work, on_done=None, on_error=None) -> Job:
        """Run ``work(job)`` in the background; ``job.set_progress`` reports
        progress and ``job.cancelled`` asks it to stop."""
        job = Job(label)

        def run():
            try:
                result = work(job)
            except BaseException as e:  # noqa: BLE001 - reported on the UI thread
                self._results.put((job, on_error, e, True))
            else:
                self._results.put((job, on_done, result, False))

        self._running.append(job)
        job.future = self._pool.submit(run)
        return job

    def running(self) -> list:
        return [j for j in self._running if not j.done]

    def poll(self) -> int:
        """Deliver finished jobs' results to their callbacks (UI thread)."""
        n = 0
        while True:
            try:
                job, cb, value, failed = self._results.get_nowait()
            except queue.Empty:
                break
            if job in self._running:
                self._running.remove(job)
            n += 1
            try:
                if cb is not None:
                    cb(value)
                elif failed:
                    raise value
            except Exception as e:  # noqa: BLE001
                if self.report is None:
                    raise
                self.report(e, job.label)
        return n

    def wait(self, timeout: float = 30.0) -> None:
        """Block until every job has finished and been delivered (tests, close)."""
        for j in list(self._running):
            if j.future is not None:
                try:
                    j.future.result(timeout)
                except Exception:  # noqa: BLE001 - delivered by poll
                    pass
        self.poll()

    def shutdown(self) -> None:
        for j in self._running:
            j.cancel()
        self._pool.shutdown(wait=True, cancel_futures=True)
        try:
            self.poll()
        except Exception:  # noqa: BLE001 - closing: nothing left to tell
            pass
