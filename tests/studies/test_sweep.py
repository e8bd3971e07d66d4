"""dcji-pin sweep on a real Dask LocalCluster: the same table as a serial loop of plan calls,
resuming after an interruption, a killed worker, the summary's numbers."""

from __future__ import annotations

import json
import os
import signal
import time

import numpy as np
import pytest
from scipy.integrate import solve_ivp

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")
pytest.importorskip("pandas")

import pandas as pd

import dcji_pin
from dcji_pin.errors import DcjiError, SweepError
from dcji_pin.studies.sweep import load, read_manifest, read_sweep, run_sweep, summarize
from dcji_pin.studies.sweep.run import BLAS_ENV

# 2 goals x 2 inverses x 2 iteration limits: the limit 5 makes the homotopy (30 steps) fail
# with IterationLimit, a typed failure that must become a row.
SWEEP = """
model = "trident_snake_body"
inverse = ["dc", "mp"]
batch = {batch}
[goals]
x = [0.2, 0.5, 2]
y = 0.4
theta = "pi/3"
[options]
steps = 40
max_iterations = [2000, 5]
"""
# 8 goals x 2 inverses, all planned
BIG = """
model = "trident_snake_body"
inverse = ["dc", "mp"]
batch = 2
[goals]
random = 8
seed = 3
low = [-0.5, -0.5, -2.0]
high = [0.5, 0.5, 2.0]
[options]
steps = 40
"""


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None, env=dict(BLAS_ENV)) as c:
        yield c


def _sweep(tmp_path, text: str, name: str = "s"):
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return read_sweep(path)


def _serial(task):
    """The plan of a task by a plain call of dcji_pin.plan (no sweep code)."""
    p = task.params
    system = dcji_pin.load(p["model"])
    problem = dcji_pin.Problem.from_system(system, goal=p["goal"], T=p["T"],
                                           harmonics=p["harmonics"])
    try:
        return dcji_pin.plan(problem, dcji_pin.PlannerOptions(inverse=p["inverse"],
                                                              **p["options"]))
    except DcjiError as exc:
        return exc


def _energy_by_ivp(result) -> float:
    """∫ uᵀ F(q) u dt of the plan's controls, re-integrated with DOP853 (independent of R)."""
    problem = result.problem
    system, basis = problem.system, problem.basis
    robot = system.robot
    Lam = result.lam.reshape(system.m, basis.k)

    def rhs(t, z):
        q = robot.q_from_coordinates(z[:-1])
        u = basis.functions(np.array([t]))[0] @ Lam.T
        return np.r_[system.G(q) @ u, u @ system.F(q) @ u]

    sol = solve_ivp(rhs, (0.0, basis.T), np.r_[problem.c0, 0.0], method="DOP853",
                    rtol=1e-10, atol=1e-12)
    return float(sol.y[-1, -1])


@pytest.fixture(scope="module")
def swept(cluster, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sweep")
    sweep = _sweep(tmp, SWEEP.format(batch=3))
    report = run_sweep(sweep, tmp / "out", scheduler=cluster.scheduler_address, progress=False)
    return sweep, tmp / "out", report


def test_sweep_equals_serial_loop_bit_for_bit(swept):
    sweep, out, report = swept
    assert report.status == "complete" and report.ran == len(sweep.tasks) == 8
    df = load(out)
    assert list(df["index"]) == list(range(8))
    assert len(list((out / "parts").glob("part-*.parquet"))) == 3  # batches of 3, 3, 2
    for task, row in zip(sweep.tasks, df.to_dict("records"), strict=True):
        assert row["task_id"] == task.id
        expected = _serial(task)
        if isinstance(expected, DcjiError):
            assert not row["success"]
            assert row["error_type"] == type(expected).__name__ == "IterationLimit"
            assert row["error_message"] == str(expected)
            assert row["lam"] is None
            continue
        assert row["success"] and pd.isna(row["error_type"])
        assert np.array_equal(np.asarray(row["lam"]), expected.lam)  # bit for bit
        assert row["final_error"] == expected.final_error
        assert row["length"] == expected.metrics["length"]
        assert row["area_lobes"] == expected.metrics["area_lobes"]
        assert row["rollouts"] == expected.rollouts
        assert row["iterations"] == expected.iterations
        assert (row["goal_x"], row["goal_y"], row["goal_theta"]) == tuple(task.params["goal"])
        assert row["continuous_error"] == expected.continuous_error
        assert row["steps"] == expected.steps
        # E = λᵀ R λ against an independent integration of ∫ uᵀ F u dt (RK4, 40 steps)
        assert row["energy"] == pytest.approx(_energy_by_ivp(expected), rel=1e-4)
    assert df["success"].sum() == 4


def test_summary_numbers_from_the_table(swept, tmp_path):
    sweep, out, _ = swept
    numbers = summarize(out, figures=True)
    df = load(out)
    for entry in numbers["by_inverse"]:
        g = df[df["inverse"] == entry["inverse"]]
        assert entry["tasks"] == len(g) == 4
        assert entry["success"] == int(g["success"].sum()) == 2
        assert entry["failures"] == {"IterationLimit": 2}
    # the DC/MP length ratio per goal from serial plans, paired by hand
    ratios = []
    for i in range(0, 8, 4):  # per goal: dc, mp at max_iterations 2000 come first
        dc, mp = _serial(sweep.tasks[i]), _serial(sweep.tasks[i + 1])
        assert sweep.tasks[i].params["inverse"] == "dc"
        ratios.append(dc.metrics["length"] / mp.metrics["length"])
    pairs = numbers["pairs"]["trident_snake_body"]
    assert pairs["pairs"] == 4 and pairs["both_succeeded"] == 2 and pairs["both_failed"] == 2
    assert pairs["length_ratio"]["median"] == pytest.approx(float(np.median(ratios)), rel=1e-12)
    assert pairs["length_ratio"]["below_1"] == np.mean(np.array(ratios) < 1)
    assert json.loads((out / "summary.json").read_text()) == numbers
    text = (out / "summary.md").read_text()
    assert "| trident_snake_body | dc | 4 | 2 | 50.0 % | IterationLimit 2 |" in text
    for name in ("sweep_map_trident_snake_body.png", "sweep_hist_trident_snake_body.png"):
        assert (out / "figures" / name).stat().st_size > 10_000
        assert f"figures/{name}" in text
    # into a docs page, between the markers, keeping the rest
    page = tmp_path / "page.md"
    page.write_text("head\n<!-- sweep-summary:begin -->\nold\n<!-- sweep-summary:end -->\ntail\n")
    summarize(out, docs=page)
    new = page.read_text()
    assert new.startswith("head\n") and new.endswith("tail\n") and "old" not in new
    assert "images/sweep_hist_trident_snake_body.png" in new
    assert (tmp_path / "images" / "sweep_hist_trident_snake_body.png").exists()


def _interrupted(cluster, tmp_path, after: int):
    """(the BIG sweep, its folder) after a run stopped by Ctrl-C once ``after`` rows arrived."""
    sweep = _sweep(tmp_path, BIG)
    out = tmp_path / "out"

    def interrupt(progress, row):
        if progress.done == after:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(sweep, out, scheduler=cluster.scheduler_address, progress=False,
                  on_result=interrupt)
    return sweep, out


def test_resume_refuses_rows_of_other_code(cluster, tmp_path, monkeypatch):
    """A folder started by other code (another fingerprint of the sources) is not resumed."""
    import dcji_pin.studies.sweep.store as store

    sweep, out = _interrupted(cluster, tmp_path, after=2)
    code = read_manifest(out)["code"]
    assert code == store.code_fingerprint() and len(code) == 16
    monkeypatch.setattr(store, "code_fingerprint", lambda: "0123456789abcdef")
    before = sorted(p.name for p in out.rglob("*"))
    with pytest.raises(SweepError, match=f"fingerprint {code}, now 0123456789abcdef"):
        run_sweep(sweep, out, scheduler=cluster.scheduler_address, progress=False)
    assert sorted(p.name for p in out.rglob("*")) == before        # nothing written
    report = run_sweep(sweep, out, scheduler=cluster.scheduler_address, progress=False,
                       allow_code_change=True)
    assert report.ran == len(sweep.tasks) - report.skipped
    assert [r["code"] for r in read_manifest(out)["runs"]] == [code, "0123456789abcdef"]


def test_resume_runs_only_the_missing_tasks(cluster, tmp_path):
    sweep, out = _interrupted(cluster, tmp_path, after=5)
    manifest = read_manifest(out)
    assert manifest["status"] == "interrupted" and manifest["done"] == 5
    first = load(out)
    assert len(first) == 5  # every received row is on disk, none twice
    ran = []
    report = run_sweep(sweep, out, scheduler=cluster.scheduler_address, progress=False,
                       on_result=lambda p, row: ran.append(row["task_id"]))
    assert report.skipped == 5 and report.ran == len(sweep.tasks) - 5 == 11
    assert set(ran) == {t.id for t in sweep.tasks} - set(first["task_id"])
    df = load(out)
    assert sorted(df["task_id"]) == sorted(t.id for t in sweep.tasks)
    assert len(list((out / "parts").glob("part-*.parquet"))) == len(
        list((out / "parts").glob("*")))  # no temporary file left
    kept = df.set_index("task_id").loc[first["task_id"]]
    assert list(kept["worker"]) == list(first["worker"])  # the first run's rows unchanged
    assert read_manifest(out)["status"] == "complete"
    again = run_sweep(sweep, out, scheduler=cluster.scheduler_address, progress=False)
    assert again.ran == 0 and again.skipped == 16


def test_killed_worker_still_gives_a_complete_table(tmp_path):
    from distributed import Client, LocalCluster

    sweep = _sweep(tmp_path, BIG)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None, env=dict(BLAS_ENV)) as cl, \
            Client(cl, set_as_default=False) as client:
        pids = sorted(client.run(os.getpid).values())
        killed = []

        def kill(progress, row):
            if not killed:  # the other worker is busy with its next task right now
                victim = next(p for p in pids if not row["worker"].endswith(f":{p}"))
                os.kill(victim, signal.SIGKILL)
                killed.append(victim)

        report = run_sweep(sweep, tmp_path / "out", client=client, progress=False,
                           on_result=kill)
        time.sleep(0.5)
        new_pids = sorted(client.run(os.getpid).values())
    assert killed and killed[0] not in new_pids  # it died (the nanny started a new one)
    assert report.status == "complete" and report.ran == 16
    df = load(tmp_path / "out")
    assert sorted(df["task_id"]) == sorted(t.id for t in sweep.tasks)
    assert df["success"].all()


def _worker_settings():
    import dask

    return (os.environ.get("MALLOC_TRIM_THRESHOLD_"), os.environ.get("OMP_NUM_THREADS"),
            dask.config.get("distributed.worker.profile.enabled"))


def test_local_cluster_workers_run_with_the_local_config(monkeypatch):
    """connect()'s workers: one BLAS thread, glibc's malloc trim default, no profiler, while
    Dask's defaults (what the config changes) stay as they are outside the cluster."""
    import dask

    # A LocalCluster made earlier in this process with Dask's defaults (the module's
    # fixture) leaves MALLOC_TRIM_THRESHOLD_ in os.environ, and workers inherit the client's
    # environment: the variable is the user's to set, and here it is not set.
    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)
    from dcji_pin.studies.sweep.run import connect

    client, cluster = connect(None, 1)
    try:
        settings = list(client.run(_worker_settings).values())
    finally:
        client.close()
        cluster.close()
    assert settings == [(None, "1", False)]
    assert dask.config.get("distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_") == 65536
    assert dask.config.get("distributed.worker.profile.enabled") is True
