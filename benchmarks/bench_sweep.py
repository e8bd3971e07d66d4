"""Benchmark of ``dcji-pin sweep``: Dask throughput against a serial loop, overhead, memory.

Usage::

    python benchmarks/bench_sweep.py                       # 200 tasks, tables on stdout
    python benchmarks/bench_sweep.py --tasks 40 --memory 200,800   # quick
    python benchmarks/bench_sweep.py --markdown docs/sweep.md      # also write the tables

Sections:

``throughput``
    The same sweep (trident snake, body inputs; random goals, DC and MP; default planner
    options), side by side in one run: a plain serial loop of :func:`dcji_pin.plan` calls,
    then :func:`dcji_pin.studies.sweep.run_sweep` on a LocalCluster of 1 and of 2 single-threaded
    worker processes (into a fresh folder each). Throughput = tasks / wall time of the sweep
    (the cluster's start, timed apart, is not in it). Target: ≥ 1.8 x the serial loop with 2
    workers on a 2-core machine.
``worker environment``
    The 1-worker sweep again on a LocalCluster with Dask's default worker configuration
    (``MALLOC_TRIM_THRESHOLD_`` = 64 KiB, the statistical profiler on; what
    :data:`dcji_pin.studies.sweep.run.LOCAL_CONFIG` changes): the median plan time inside the worker
    and the worker process's CPU seconds per task (all its threads; less sensitive than wall
    time to other work on the machine), each way, against the serial loop.
``ceiling``
    What the machine itself allows: two plain serial loops of plan() in two processes side by
    side (no Dask), each on every other task, started together; their speed-up over the one
    serial loop bounds what any scheduler can reach with 2 workers here (cores shared with
    other work, caches and memory shared between them).
``overhead``
    What the Dask path costs per task beyond planning, on 1 worker: (sweep wall time - serial
    loop wall time) / tasks, against the median plan time (target ≤ 5 %); the worker-side
    part of it (task seconds - plan seconds: the row, the energy's rollout); and what is left
    beyond building the same rows, which the serial loop times apart (the work a serial loop
    producing the sweep's table would do too).
``memory``
    Peak Python memory of the client process (``tracemalloc``: client, scheduler and
    nannies of the LocalCluster live there) against the number of tasks, with a task that
    returns a realistic row (a real plan's row, λ included) without planning, so that
    thousands of tasks take seconds: flat means the results stream to disk.

The machine may be shared: the load average at the start and at the end is recorded.
"""

from __future__ import annotations

import argparse
import logging
import os
import platform
import statistics
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import dcji_pin
from dcji_pin.studies.sweep import parse_sweep, run_sweep
from dcji_pin.studies.sweep.run import BLAS_ENV, connect
from dcji_pin.studies.sweep.summary import write_block
from dcji_pin.studies.sweep.tasks import row_of, run_task

BOX = {"low": [-0.6, -0.6, "-pi"], "high": [0.6, 0.6, "pi"]}
_TEMPLATE: dict = {}


def make_sweep(tasks: int, seed: int = 11):
    """A sweep of ``tasks`` plans (tasks/2 random goals x DC, MP) of the body-input snake."""
    return parse_sweep({"name": "bench", "model": "trident_snake_body", "inverse": ["dc", "mp"],
                        "batch": 50, "goals": {"random": max(tasks // 2, 1), "seed": seed,
                                               **BOX}}, "bench.toml")


def serial(sweep) -> tuple[float, list[float], float, float]:
    """Wall time of a plain loop of dcji_pin.plan calls, each plan's seconds, the loop's CPU
    seconds, and the seconds that building the sweep's rows of those plans takes
    (:func:`~dcji_pin.studies.sweep.tasks.row_of`: the energy's rollout; timed apart, not in the
    loop's wall time)."""
    systems = {m: dcji_pin.load(m) for m in {t.params["model"] for t in sweep.tasks}}
    first = sweep.tasks[0].params  # warm-up, untimed
    dcji_pin.plan(dcji_pin.Problem.from_system(systems[first["model"]], goal=first["goal"]))
    times = []
    row_seconds = 0.0
    cpu0 = _cpu_seconds()
    t0 = time.perf_counter()
    for task in sweep.tasks:
        p = task.params
        system = systems[p["model"]]
        problem = dcji_pin.Problem.from_system(system, goal=p["goal"])
        try:
            result = dcji_pin.plan(problem, dcji_pin.PlannerOptions(inverse=p["inverse"]))
            times.append(result.seconds)
        except dcji_pin.DcjiError:
            continue
        t1 = time.perf_counter()
        row_of({"index": task.index, "id": task.id, "params": p}, problem, result)
        row_seconds += time.perf_counter() - t1
    wall = time.perf_counter() - t0 - row_seconds
    return wall, times, _cpu_seconds() - cpu0, row_seconds


_HALF = """
import sys, time, types
sys.path.insert(0, {root!r})
from benchmarks.bench_sweep import make_sweep, serial
sweep = make_sweep({tasks})
half = types.SimpleNamespace(tasks=sweep.tasks[{i}::{n}])
serial(types.SimpleNamespace(tasks=half.tasks[:1]))  # imports and warm-up, untimed
time.sleep(max(0.0, {start_at} - time.time()))
print(serial(half)[0])
"""


def ceiling(tasks: int, processes: int = 2) -> float:
    """Wall time of ``processes`` plain serial loops side by side, each on its share of the
    sweep's tasks, started together after their imports (the slowest one's loop)."""
    import subprocess

    root = str(Path(__file__).resolve().parents[1])
    start_at = time.time() + 20.0  # after every child's imports and warm-up
    procs = [subprocess.Popen([sys.executable, "-c", _HALF.format(
        root=root, tasks=tasks, i=i, n=processes, start_at=start_at)],
        stdout=subprocess.PIPE, text=True, env={**os.environ, **BLAS_ENV})
        for i in range(processes)]
    walls = [float(p.communicate(timeout=3600)[0].strip().splitlines()[-1]) for p in procs]
    return max(walls)


def _cpu_seconds() -> float:
    """User + system CPU seconds of this process so far."""
    t = os.times()
    return t.user + t.system


def dask_default_cluster(workers: int):
    """A LocalCluster as :func:`~dcji_pin.studies.sweep.run.connect` makes it, but with Dask's default
    worker configuration (not :data:`~dcji_pin.studies.sweep.run.LOCAL_CONFIG`)."""
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=None,
                           env=dict(BLAS_ENV),
                           preload=["dcji_pin.studies.sweep.worker_init"], silence_logs=logging.ERROR)
    return Client(cluster, set_as_default=False), cluster


def dask_run(sweep, workers: int, dask_default: bool = False) -> dict:
    """One sweep on a fresh LocalCluster of ``workers`` processes into a temporary folder
    (with Dask's default worker configuration if ``dask_default``)."""
    t0 = time.perf_counter()
    client, cluster = dask_default_cluster(workers) if dask_default else connect(None, workers)
    start = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        seconds, task_seconds = [], []

        def collect(_progress, row):
            seconds.append(row["seconds"])
            task_seconds.append(row["task_seconds"])

        cpu0 = sum(client.run(_cpu_seconds).values())
        t1 = time.perf_counter()
        try:
            report = run_sweep(sweep, Path(tmp) / "out", client=client, progress=False,
                               on_result=collect)
        finally:
            wall = time.perf_counter() - t1
            cpu = sum(client.run(_cpu_seconds).values()) - cpu0
            client.close()
            cluster.close()
    return {"workers": workers, "dask_default": dask_default, "start": start, "wall": wall,
            "cpu": cpu,
            "ran": report.ran, "failed": report.failed, "seconds": seconds,
            "task_seconds": task_seconds}


def fake_task(task: dict) -> dict:
    """A realistic row (a real plan's, λ included) for ``task`` without planning."""
    return {**_TEMPLATE, "index": task["index"], "task_id": task["id"],
            "goal": list(task["params"]["goal"])}


_CLUSTER = """
import sys
from distributed import LocalCluster
from dcji_pin.studies.sweep.run import BLAS_ENV
c = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                 env=dict(BLAS_ENV))
print(c.scheduler_address, flush=True)
sys.stdin.read()
c.close()
"""


def memory_run(counts: list[int]) -> list[tuple[int, float, float]]:
    """Peak client memory for each task count, against a cluster in another process (so
    that only the client is measured: ``--scheduler`` as on a real cluster)."""
    import subprocess

    proc = subprocess.Popen([sys.executable, "-c", _CLUSTER], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True)
    try:
        address = proc.stdout.readline().strip()
        out = []
        for count in counts:
            sweep = make_sweep(count, seed=5)
            with tempfile.TemporaryDirectory() as tmp:
                tracemalloc.start()
                t0 = time.perf_counter()
                report = run_sweep(sweep, Path(tmp) / "out", scheduler=address, progress=False,
                                   task_fn=fake_task)
                wall = time.perf_counter() - t0
                peak = tracemalloc.get_traced_memory()[1]
                tracemalloc.stop()
            out.append((report.ran, peak / 2**20, report.ran / wall))
        return out
    finally:
        proc.stdin.close()
        proc.wait(timeout=60)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tasks", type=int, default=200, help="tasks of the throughput sweep")
    parser.add_argument("--memory", default="250,1000,3000",
                        help="task counts of the memory section (comma-separated)")
    parser.add_argument("--markdown", type=Path,
                        help="write the tables to FILE (between <!-- bench-sweep:begin/end --> "
                             "when FILE has them)")
    args = parser.parse_args(argv)
    load0 = os.getloadavg()
    sweep = make_sweep(args.tasks)
    n = len(sweep.tasks)
    print(f"{n} tasks; {os.cpu_count()} cores; load average {load0[0]:.2f}", file=sys.stderr)
    t_serial, plan_times, cpu_serial, t_rows = serial(sweep)
    runs = [dask_run(sweep, w) for w in (1, 2)]
    dask_defaults = dask_run(sweep, 1, dask_default=True)
    t_ceiling = ceiling(args.tasks)
    median_plan = statistics.median(plan_times)
    rows = [("serial loop of plan()", 1, "-", t_serial, n / t_serial, 1.0)]
    for r in runs:
        rows.append(("dcji-pin sweep, LocalCluster", r["workers"], f"{r['start']:.1f}",
                     r["wall"], r["ran"] / r["wall"], t_serial / r["wall"]))
    one = runs[0]
    overhead = (one["wall"] - t_serial) / n
    beyond_rows = (one["wall"] - t_serial - t_rows) / n
    worker_side = statistics.median(t - s for t, s in zip(one["task_seconds"], one["seconds"],
                                                          strict=True))
    env_rows = [("serial loop of plan()", median_plan, cpu_serial / n, t_serial),
                *[(name, statistics.median(r["seconds"]), r["cpu"] / n, r["wall"])
                  for name, r in (("LocalCluster, dcji-pin's worker configuration", one),
                                  ("LocalCluster, Dask's default configuration", dask_defaults))]]
    # memory: a real row as the template, then N fake tasks on 2 workers
    real = run_task({"index": 0, "id": "x", "params": sweep.tasks[0].params})
    _TEMPLATE.update(real)
    memory = memory_run([int(c) for c in args.memory.split(",") if c])
    load1 = os.getloadavg()
    lines = [
        f"`python benchmarks/bench_sweep.py --tasks {args.tasks} --memory {args.memory}` on "
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}; load average {load0[0]:.2f} at the start, "
        f"{load1[0]:.2f} at the end (a shared machine: other work competes for the cores).",
        "", f"Throughput, {n} tasks (trident_snake_body, random goals, DC and MP):", "",
        "| path | workers | cluster start [s] | wall [s] | tasks/s | speed-up vs serial |",
        "|---|---:|---:|---:|---:|---:|",
        *[f"| {a} | {b} | {c} | {d:.1f} | {e:.2f} | {f:.2f} |" for a, b, c, d, e, f in rows],
        f"| ceiling: 2 plain serial loops side by side (no Dask) | 2 | - | {t_ceiling:.1f} | "
        f"{n / t_ceiling:.2f} | {t_serial / t_ceiling:.2f} |",
        "", "Plan time inside a worker (1 worker, the same tasks; CPU: the worker process, all "
            "threads, or the serial loop's process):", "",
        "| path | median plan [s] | vs serial loop | CPU per task [s] | vs serial loop | "
        "wall [s] |", "|---|---:|---:|---:|---:|---:|",
        *[f"| {a} | {m:.4f} | {m / median_plan:.2f} | {c:.4f} | {c / env_rows[0][2]:.2f} | "
          f"{w:.1f} |" for a, m, c, w in env_rows],
        "", "Overhead of the Dask path per task (1 worker):", "",
        "| median plan [s] | (sweep - serial) / tasks [s] | share of the median plan | "
        "worker-side row + energy [s] | the row in the serial loop [s] | beyond the row [s] | "
        "share of the median plan |", "|---:|---:|---:|---:|---:|---:|---:|",
        f"| {median_plan:.4f} | {overhead:.4f} | {100 * overhead / median_plan:.1f} % | "
        f"{worker_side:.4f} | {t_rows / n:.4f} | {beyond_rows:.4f} | "
        f"{100 * beyond_rows / median_plan:.1f} % |",
        "", "Peak Python memory of the client (tracemalloc; the cluster of 2 workers in "
            "another process, reached by its address) against the tasks (a task that returns "
            "a real plan's row without planning):", "",
        "| tasks | peak [MiB] | tasks/s |", "|---:|---:|---:|",
        *[f"| {c} | {mib:.1f} | {rate:.0f} |" for c, mib, rate in memory],
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.markdown is not None:
        page = args.markdown
        if page.exists() and "<!-- bench-sweep:begin -->" in page.read_text():
            write_block(page, "bench-sweep", text)
        else:
            page.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
