"""Running a sweep on Dask distributed: the client, the task stream, the progress bar.

The client submits the unfinished tasks of a sweep to a Dask cluster — a running one named
by its scheduler address (``tcp://HOST:PORT``, or ``DASK_SCHEDULER_ADDRESS``), or else a
:class:`~distributed.LocalCluster` with one single-threaded worker process per core and
BLAS threads pinned to 1 — and collects the rows with :func:`~distributed.as_completed`.
At most a few tasks per worker thread are in flight, so the client's memory does not grow
with the number of tasks; rows go to disk one Parquet part per batch (and at least every
``flush_seconds``). A worker that dies loses only its running tasks: the scheduler runs them
again elsewhere. Ctrl-C writes the rows already received and marks the run interrupted.

Each task's key is ``plan-<task id>``, so a task keeps its name on the cluster.
"""

from __future__ import annotations

import gc
import logging
import math
import os
import re
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

from ...errors import SweepError
from ...results.lock import folder_lock
from .store import Store
from .tasks import run_task

if TYPE_CHECKING:
    from .spec import Sweep

__all__ = ["BLAS_ENV", "LOCAL_CONFIG", "Progress", "SweepReport", "connect", "run_sweep"]

BLAS_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
            "VECLIB_MAXIMUM_THREADS": "1", "NUMEXPR_NUM_THREADS": "1"}
"""Set in every local worker process before it starts: one BLAS thread per worker."""
LOCAL_CONFIG = {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
                "distributed.worker.profile.enabled": False}
"""Dask config of the local cluster's workers, set where their nannies are made: glibc's
default malloc trim threshold (Dask's 64 KiB returns freed heap to the system after a plan's
many small NumPy arrays) and no statistical profiler (it samples the task's stack every
10 ms for a dashboard the local cluster does not serve). Each costs a few per cent of a
plan's CPU time (``benchmarks/bench_sweep.py``, section ``worker environment``). A
``MALLOC_TRIM_THRESHOLD_`` in the client's own environment still reaches the workers (Dask's
nannies also leave their pre-spawn variables there)."""
_ADDRESS = re.compile(r"^(tcp|tls|inproc|ws|wss|ucx)://[^\s/]+$")
IN_FLIGHT_PER_THREAD = 4
"""Tasks kept submitted per worker thread (enough to keep workers busy, few in memory)."""


@dataclass
class Progress:
    """The state of a running sweep, as the progress bar and callbacks see it.

    Attributes:
        total: the sweep's tasks.
        skipped: tasks already on disk when the run started.
        done: tasks finished in this run (rows received), including ``failed``.
        failed: of those, tasks whose plan failed (a typed error, or not converged).
        crashed: tasks that raised an untyped exception (a bug): no row, retried next run.
        started: ``time.perf_counter()`` at the start.
    """

    total: int
    skipped: int = 0
    done: int = 0
    failed: int = 0
    crashed: int = 0
    started: float = field(default_factory=time.perf_counter)

    @property
    def todo(self) -> int:
        """Tasks this run was asked to run."""
        return self.total - self.skipped

    @property
    def rate(self) -> float:
        """Tasks per second so far in this run."""
        elapsed = time.perf_counter() - self.started
        return self.done / elapsed if elapsed > 0 else 0.0

    @property
    def eta(self) -> float:
        """Seconds until the remaining tasks are done at the current rate (nan if unknown)."""
        left = self.todo - self.done - self.crashed
        return left / self.rate if self.rate > 0 else math.nan


@dataclass
class SweepReport:
    """What one run of a sweep did.

    Attributes:
        folder: the output folder.
        total: tasks in the sweep.
        skipped: tasks found on disk and not run again.
        ran: tasks finished in this run (rows written).
        failed: of those, failed plans.
        crashed: tasks that raised an untyped exception, with the first one's text.
        status: "complete", "incomplete" (some crashed) or "interrupted".
        seconds: wall time of the run.
        workers: worker threads of the cluster at the start.
        first_crash: the first crash's exception text ("" if none).
    """

    folder: Path
    total: int
    skipped: int
    ran: int
    failed: int
    crashed: int
    status: str
    seconds: float
    workers: int
    first_crash: str = ""


def _fmt_seconds(x: float) -> str:
    if not math.isfinite(x):
        return "--:--"
    x = round(x)
    h, rest = divmod(x, 3600)
    return f"{h}:{rest // 60:02d}:{rest % 60:02d}" if h else f"{rest // 60:02d}:{rest % 60:02d}"


class ProgressBar:
    """A one-line progress bar on a stream (redrawn with \\r on a terminal; otherwise one
    line every ``interval`` seconds)."""

    def __init__(self, stream: TextIO, width: int = 30, interval: float | None = None):
        self.stream = stream
        self.width = width
        self.tty = bool(getattr(stream, "isatty", lambda: False)())
        self.interval = interval if interval is not None else (0.2 if self.tty else 10.0)
        self._last = -math.inf

    def line(self, p: Progress) -> str:
        """The bar's text for ``p``."""
        finished = p.skipped + p.done
        frac = finished / p.total if p.total else 1.0
        fill = round(frac * self.width)
        return (f"[{'#' * fill}{'.' * (self.width - fill)}] {finished}/{p.total} "
                f"done ({p.failed} failed{f', {p.crashed} crashed' if p.crashed else ''}"
                f"{f', {p.skipped} from disk' if p.skipped else ''})  {p.rate:.2f} tasks/s  "
                f"ETA {_fmt_seconds(p.eta)}")

    def __call__(self, p: Progress, final: bool = False) -> None:
        now = time.perf_counter()
        if not final and now - self._last < self.interval:
            return
        self._last = now
        end = "\n" if final or not self.tty else ""
        self.stream.write(("\r" if self.tty else "") + self.line(p) + end)
        self.stream.flush()


def connect(scheduler: str | None = None, workers: int | None = None):
    """A Dask client: to the scheduler at ``scheduler`` (or ``DASK_SCHEDULER_ADDRESS``), or
    else to a new LocalCluster of ``workers`` (default: one per core) single-threaded worker
    processes with one BLAS thread each (and :data:`LOCAL_CONFIG`). Returns (client, cluster
    or None).

    Raises:
        SweepError: the address is malformed or no scheduler answers there.
    """
    import dask
    from distributed import Client, LocalCluster

    address = scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS") or None
    if address is not None:
        if not _ADDRESS.match(address):
            raise SweepError(address, "scheduler", "expected an address like tcp://HOST:PORT")
        try:
            client = Client(address, timeout="5s", set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise SweepError(address, "scheduler", f"no Dask scheduler answers: "
                                                   f"{type(exc).__name__}: {exc}") from None
        return client, None
    n = workers or os.cpu_count() or 1
    if n < 1:
        raise SweepError(str(n), "workers", "must be >= 1")
    with dask.config.set(LOCAL_CONFIG):  # read by each Nanny as it is made, here
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=None, env=dict(BLAS_ENV),
                               preload=["dcji_pin.studies.sweep.worker_init"],
                               silence_logs=logging.ERROR)
    return Client(cluster, set_as_default=False), cluster


def run_sweep(sweep: Sweep, out: str | Path, scheduler: str | None = None,
              workers: int | None = None, client=None, batch: int | None = None,
              flush_seconds: float = 30.0, progress: bool | TextIO = True,
              on_result: Callable[[Progress, dict], None] | None = None,
              task_fn: Callable[[dict], dict] = run_task,
              allow_code_change: bool = False) -> SweepReport:
    """Run the unfinished tasks of ``sweep`` and stream their rows into ``out``.

    Args:
        sweep: a parsed sweep (:func:`.spec.read_sweep`).
        out: the output folder (created; reopened to resume).
        scheduler: a Dask scheduler address; default ``DASK_SCHEDULER_ADDRESS``, else a
            LocalCluster.
        workers: worker processes of the LocalCluster (default: one per core).
        client: an existing :class:`distributed.Client` to use instead (not closed here).
        batch: rows per Parquet part (default: the sweep file's ``batch``).
        flush_seconds: write a part at least this often while rows arrive.
        progress: draw a progress bar on stderr (True), on a given stream, or not (False).
        on_result: called in the client with the progress and each row as it arrives.
        task_fn: the function a worker runs per task (:func:`.tasks.run_task`).
        allow_code_change: resume a folder whose rows were planned by other code (another
            :func:`.store.code_fingerprint`); refused by default.

    Raises:
        SweepError: the output folder holds something else (or rows of other code), or the
            scheduler is unreachable
            (both checked before anything is written).
        FolderLocked: another sweep is writing the folder (:mod:`dcji_pin.results.lock`).
        KeyboardInterrupt: after writing the rows received and marking the run interrupted.
    """
    with folder_lock(out):  # one sweep writes a folder at a time (FolderLocked)
        return _run_locked(sweep, out, scheduler, workers, client, batch, flush_seconds,
                           progress, on_result, task_fn, allow_code_change)


def _run_locked(sweep, out, scheduler, workers, client, batch, flush_seconds, progress,
                on_result, task_fn, allow_code_change) -> SweepReport:
    """:func:`run_sweep` while it holds the folder's lock."""
    from distributed import as_completed

    store = Store(out, sweep, allow_code_change)  # checks the folder before anything is written
    finished = store.finished()
    todo = [t for t in sweep.tasks if t.id not in finished]
    failed_before = sum(not ok for ok in finished.values())
    own = client is None
    cluster = None
    if own:
        client, cluster = connect(scheduler, workers)
    batch = batch or sweep.batch
    state = Progress(len(sweep.tasks), skipped=len(sweep.tasks) - len(todo))
    stream = sys.stderr if progress is True else (progress or None)
    bar = ProgressBar(stream) if stream is not None else None
    status = "interrupted"
    first_crash = ""
    rows: list[dict] = []
    written = 0
    last_flush = time.perf_counter()
    threads = sum(client.nthreads().values()) or 1

    def flush() -> None:
        nonlocal rows, written, last_flush
        if rows:
            store.write_part(rows)
            written += len(rows)
            rows = []
            gc.collect()  # the futures' reference cycles: keep the client's memory flat
        last_flush = time.perf_counter()
        store.update(done=len(finished) + written, failed=failed_before + state.failed)

    queue = iter(todo)

    def submit():
        task = next(queue, None)
        if task is None:
            return None
        payload = {"index": task.index, "id": task.id, "params": task.params}
        return client.submit(task_fn, payload, key=f"plan-{task.id}", pure=False)

    try:
        store.create({"scheduler": client.scheduler.address, "threads": threads,
                      "todo": len(todo)})
        first = [f for f in (submit() for _ in range(IN_FLIGHT_PER_THREAD * threads))
                 if f is not None]
        futures = as_completed(first, loop=client.loop)
        for future in futures:
            if future.status == "error":
                state.crashed += 1
                if not first_crash:
                    exc = future.exception()
                    first_crash = f"{future.key}: {type(exc).__name__}: {exc}"
            else:
                row = future.result()
                state.done += 1
                state.failed += not row["success"]
                rows.append(row)
                if on_result is not None:
                    on_result(state, row)
            future.release()
            nxt = submit()
            if nxt is not None:
                futures.add(nxt)
            if len(rows) >= batch or time.perf_counter() - last_flush >= flush_seconds:
                flush()
            if bar is not None:
                bar(state)
        status = "incomplete" if state.crashed else "complete"
    finally:
        if store.manifest is not None:
            flush()
            store.update(status=status, run_ended=time.strftime("%Y-%m-%dT%H:%M:%SZ",
                                                                time.gmtime()),
                         run_ran=state.done, run_crashed=state.crashed, run_status=status)
        if bar is not None:
            bar(state, final=True)
        if own:
            client.close()
            if cluster is not None:
                cluster.close()
    return SweepReport(store.folder, state.total, state.skipped, state.done, state.failed,
                       state.crashed, status, time.perf_counter() - state.started, threads,
                       first_crash)
