"""Bounded plans: the memory estimate before any allocation (checked against tracemalloc),
the horizon and goal rules, the time limit and max_rollouts as work (issue 26)."""

from __future__ import annotations

import time
import tracemalloc

import numpy as np
import pytest

import dcji_pin
from dcji_pin.cli import EXIT_USER_ERROR, main
from dcji_pin.errors import (
    MemoryLimit,
    OutOfRange,
    ProblemError,
    RolloutBudget,
    SweepError,
    TimeLimit,
)
from dcji_pin.motion.resources import estimate_plan, parse_bytes, rollout_bytes
from dcji_pin.motion.rollout import Rollout
from dcji_pin.planning.planner import PlannerOptions, Problem, plan
from dcji_pin.planning.scales import T_MAX, check_scales
from dcji_pin.planning.schemes.base import Continuation

JOINT_GOAL = [0.14613, -0.15716, 0.07168]
"""A joint-input trident snake goal that takes 850+ rollouts (27 s on a loaded 2-core
machine; tests/test_robust_planning.py)."""
EXIT_PLANNING_FAILED = 1


def _one_line_error(capfd, argv, code=EXIT_USER_ERROR):
    t0 = time.perf_counter()
    assert main(argv) == code
    seconds = time.perf_counter() - t0
    _, err = capfd.readouterr()
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("dcji-pin: "), err
    assert "Traceback" not in err
    return lines[0], seconds


# ------------------------------------------------------------------ the memory estimate
@pytest.mark.parametrize("model", ["trident_snake_body", "tiago", "car"])
@pytest.mark.parametrize("steps, harmonics", [(100, 2), (800, 2), (400, 12), (150, 40)])
def test_the_estimate_bounds_the_measured_peak_of_a_real_rollout(model, steps, harmonics):
    """tracemalloc's peak of building a rollout and evaluating K, J, R and Ξ lies between
    half the estimate and the estimate: an upper bound within a factor 2. Measured on the
    Python path, whose arrays tracemalloc sees (the compiled kernel's work arrays are C++'s,
    and fewer)."""
    system = dcji_pin.load(model)
    problem = Problem.from_system(system, harmonics=harmonics, lam0="zero")
    lam = 0.01 * np.random.default_rng(1).standard_normal(problem.basis.s)
    tracemalloc.start()
    try:
        rollout = Rollout(system, problem.basis, problem.c0, steps, kernel="python")
        E = rollout.evaluate(lam, jacobian=True, metric=True, sensitivities=True)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert E.Xi is not None and np.all(np.isfinite(E.J))
    estimate = rollout_bytes(system, problem.basis.k, steps, sensitivities=True)
    assert peak <= estimate <= 2.0 * peak, (peak, estimate)


def test_the_plan_estimate_grows_with_every_size():
    system = dcji_pin.load("trident_snake_body")
    base = estimate_plan(system, 5, 100, 6400)
    assert estimate_plan(system, 11, 100, 6400).total > base.total
    assert estimate_plan(system, 5, 200, 6400).rollout > base.rollout
    assert estimate_plan(system, 5, 100, 12800).total > base.total
    assert estimate_plan(system, 5, 100, 6400, optimize=True).total > base.total
    assert base.finest > base.rollout and base.total >= base.finest + base.certification


@pytest.mark.parametrize("args, words", [
    (["--harmonics", "100000"], ["PiB", "s = 600003"]),
    (["--steps", "100000000"], ["TiB", "100000000 steps"]),
])
def test_huge_sizes_are_one_line_memory_errors_at_once(capfd, tmp_path, args, words):
    out = tmp_path / "out"
    line, seconds = _one_line_error(capfd, ["plan", "trident_snake_body", *args,
                                            "--out", str(out), "--quiet"])
    assert "--memory-limit" in line and "estimated" in line and "half of the available" in line
    assert all(w in line for w in words), line
    assert not out.exists() and list(tmp_path.iterdir()) == []
    assert seconds < 3.0  # well under a second on a quiet machine (docs/robustness.md)


def test_the_memory_limit_option_refuses_and_admits(capfd, tmp_path):
    system = dcji_pin.load("trident_snake_body")
    problem = Problem.from_system(system)
    with pytest.raises(MemoryLimit) as info:
        plan(problem, PlannerOptions(memory_limit=1e6))
    assert info.value.option == "memory_limit" and info.value.estimate > 1e6
    assert isinstance(info.value, ProblemError)
    line, _ = _one_line_error(capfd, ["plan", "trident_snake_body", "--memory-limit", "1MiB",
                                      "--out", str(tmp_path / "o"), "--quiet"])
    assert "more than the limit of 1 MiB" in line
    line, _ = _one_line_error(capfd, ["plan", "trident_snake_body", "--memory-limit", "lots",
                                      "--out", str(tmp_path / "o"), "--quiet"])
    assert "memory_limit" in line and "4GiB" in line


def test_parse_bytes():
    assert parse_bytes("2e9") == 2e9
    assert parse_bytes("512MiB") == 512 * 2**20
    assert parse_bytes("4 GB") == 4e9
    for bad in ("", "-1G", "0", "inf", "3 parsecs", "nan"):
        with pytest.raises(ProblemError):
            parse_bytes(bad)
    for bad in (0, -1.0, float("nan"), True, "1G"):
        with pytest.raises(ProblemError):
            PlannerOptions(memory_limit=bad).validate()


# ------------------------------------------------------------------ goals and horizons
@pytest.mark.parametrize("args, field, words", [
    (["--T", "1e300"], "T", "[1e-100, 1e+100]"),
    (["--T", "1e-101"], "T", "third power"),
    (["--goal", "1e308", "0", "0"], "goal", "max |goal_i| * eps <= --tol-continuous"),
])
def test_what_no_plan_can_come_of_is_refused_at_once(capfd, tmp_path, args, field, words):
    line, seconds = _one_line_error(capfd, ["plan", "trident_snake_body", *args,
                                            "--out", str(tmp_path / "o"), "--quiet"])
    assert line.startswith(f"dcji-pin: error: {field}:") and words in line, line
    assert seconds < 3.0 and list(tmp_path.iterdir()) == []


def test_the_scale_rules_follow_the_certified_tolerance():
    c0 = np.zeros(3)
    check_scales(np.array([4e9, 0, 0]), c0, 1.0, 1e-6)
    with pytest.raises(OutOfRange, match="goal"):
        check_scales(np.array([5e9, 0, 0]), c0, 1.0, 1e-6)
    check_scales(np.array([5e9, 0, 0]), c0, 1.0, 1e-3)  # a looser tolerance allows it
    with pytest.raises(OutOfRange, match="q0"):
        check_scales(np.zeros(3), np.array([0, 1e12, 0]), 1.0, 1e-6)
    check_scales(np.zeros(3), c0, T_MAX, 1e-6)
    with pytest.raises(OutOfRange, match="horizon"):
        check_scales(np.zeros(3), c0, 10 * T_MAX, 1e-6)


def test_a_discrete_tol_no_double_meets_still_runs_to_the_iteration_limit():
    """tol = 1e-300 runs a scheme to its iteration limit (tests/test_properties.py does):
    the range rule uses tol_continuous only."""
    from dcji_pin.errors import IterationLimit

    problem = Problem.from_system(dcji_pin.load("trident_snake_body"))
    with pytest.raises(IterationLimit):
        plan(problem, PlannerOptions(scheme="euler", tol=1e-300, max_iterations=3,
                                     restarts=0))


# ------------------------------------------------------------------ time and work
def test_a_time_limit_stops_a_plan_that_takes_longer():
    """JOINT_GOAL takes far more than 2 s on the Python rollout (27 s, 857 rollouts); with
    time_limit = 2 the plan ends with TimeLimit (with the history) about 2 s after its start:
    the plan did not finish."""
    problem = Problem.from_system(dcji_pin.load("trident_snake_joint"), goal=JOINT_GOAL)
    t0 = time.perf_counter()
    with pytest.raises(TimeLimit) as info:
        plan(problem, PlannerOptions(time_limit=2.0, kernel="python"))
    seconds = time.perf_counter() - t0
    err = info.value
    assert err.limit == 2.0 and err.seconds <= 2.5 and seconds < 4.0  # ≤ 2.5 s when quiet
    assert err.result["history"] and np.isfinite(err.error)
    assert "time_limit = 2 s" in str(err)


def test_time_limit_on_the_command_line_writes_nothing(capfd, tmp_path, monkeypatch):
    monkeypatch.setenv("DCJI_PIN_KERNEL", "python")   # the plan takes 27 s on this path
    out = tmp_path / "out"
    line, seconds = _one_line_error(
        capfd, ["plan", "trident_snake_joint", "--goal", *map(str, JOINT_GOAL),
                "--time-limit", "1", "--out", str(out), "--quiet"], EXIT_PLANNING_FAILED)
    assert "planning failed: time limit reached" in line and "no result written" in line
    assert not out.exists() and seconds < 4.0


def test_the_accurate_integration_looks_at_the_clock(monkeypatch):
    from dcji_pin.motion.continuous import integrate
    from dcji_pin.motion.deadline import Deadline

    system = dcji_pin.load("trident_snake_body")
    problem = Problem.from_system(system)
    lam = np.full(problem.basis.s, 0.1)
    integrate(system, problem.basis, problem.c0, lam, deadline=Deadline(60.0))
    with pytest.raises(TimeLimit, match="accurate integration"):
        integrate(system, problem.basis, problem.c0, lam, deadline=Deadline(1.0, 0.0))


def test_max_rollouts_counts_work_on_refined_grids():
    """On a grid 8 times the base grid every rollout counts 8: max_rollouts = 40 stops after
    5 rollouts there; the reported count stays the plain number of rollouts."""
    problem = Problem.from_system(dcji_pin.load("trident_snake_body"))
    ctx = Continuation(problem, PlannerOptions(max_rollouts=40), None)
    ctx.use_grid(800)
    lam = problem.lam0 + 0.1
    with pytest.raises(RolloutBudget) as info:
        for i in range(40):
            ctx.evaluate(lam, i)
    assert ctx.rollouts == 5 and info.value.rollouts == 5 and ctx.work == 40
    assert "40 rollouts' worth of work on refined grids (5 rollouts" in str(info.value)


# ------------------------------------------------------------------ sweeps
def _sweep_file(tmp_path, extra: str, harmonics: str = ""):
    from dcji_pin.studies.sweep import read_sweep

    path = tmp_path / "s.toml"
    path.write_text(f'model = "trident_snake_body"\n{harmonics}\n[goals]\nx = 0.2\ny = 0.1\n'
                    f'theta = 0.3\n[options]\nsteps = 40\n{extra}\n')
    return read_sweep(path)


def test_a_sweep_refuses_a_task_too_big_before_anything_runs(tmp_path):
    pytest.importorskip("distributed")
    with pytest.raises(SweepError) as info:
        _sweep_file(tmp_path, "", "harmonics = [2, 100000]")
    assert info.value.key == "options.memory_limit" and "harmonics = 100000" in str(info.value)
    with pytest.raises(SweepError, match=r"options\.memory_limit"):
        _sweep_file(tmp_path, "memory_limit = 1000.0")
    with pytest.raises(SweepError, match="MAX_TASKS"):
        _sweep_file(tmp_path, "seed = " + str(list(range(2000))) + "\ntol = "
                    + str([10.0 ** -k for k in range(4, 9)] * 200))


def test_a_sweep_with_a_time_limit_records_the_failures_and_goes_on(tmp_path):
    pytest.importorskip("distributed")
    pytest.importorskip("pyarrow")
    from distributed import Client, LocalCluster

    from dcji_pin.studies.sweep import load, read_sweep, run_sweep

    path = tmp_path / "t.toml"
    path.write_text('model = "trident_snake_joint"\n[goals]\nx = [0.14613, 0.5, 2]\n'
                    'y = -0.15716\ntheta = 0.07168\n[options]\ntime_limit = 1.0\n')
    sweep = read_sweep(path)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        report = run_sweep(sweep, tmp_path / "out", client=client, progress=False)
    assert report.status == "complete" and report.crashed == 0 and report.ran == 2
    df = load(tmp_path / "out")
    assert len(df) == 2
    slow = df[np.isclose(df["goal"].map(lambda g: g[0]), 0.14613)].iloc[0]
    assert not slow["success"] and slow["error_type"] == "TimeLimit"
    assert "time_limit = 1 s" in slow["error_message"]


# ------------------------------------------------------------------ huge results
def _view_folder(tmp_path, duration: float):
    import json

    from dcji_pin.motion.trajectory import Trajectory

    robot = dcji_pin.load("trident_snake_body").robot
    folder = tmp_path / "plan"
    folder.mkdir()
    t = np.linspace(0.0, duration, 11)
    Trajectory(t=t, c=np.zeros((11, robot.nv)), u=np.zeros((11, 3)),
               coordinate_names=tuple(robot.coordinate_names),
               input_names=("u1", "u2", "u3")).to_csv(folder / "trajectory.csv")
    (folder / "results.json").write_text(json.dumps(
        {"model": "trident_snake_body", "trajectory": "trajectory.csv", "goal": [0, 0, 0]}))
    return folder


def test_the_viewer_refuses_a_motion_of_too_many_keyframes(capfd, tmp_path):
    folder = _view_folder(tmp_path, 1e7)
    page = tmp_path / "page.html"
    line, seconds = _one_line_error(capfd, ["view", str(folder), "--html", str(page)])
    assert "keyframes at --fps 30" in line and "lower --fps" in line
    assert not page.exists() and seconds < 3.0


def test_a_trajectory_too_big_for_memory_is_refused_before_it_is_read(capfd, tmp_path,
                                                                       monkeypatch):
    from dcji_pin import load_result
    from dcji_pin.motion import resources

    folder = _view_folder(tmp_path, 1.0)
    monkeypatch.setattr(resources, "available_memory", lambda: 2000)
    with pytest.raises(MemoryLimit, match="trajectory"):
        load_result(folder)
    line, _ = _one_line_error(capfd, ["view", str(folder), "--html", str(tmp_path / "p.html")])
    assert "--memory-limit" in line and "half of the available memory" in line
    monkeypatch.undo()
    line, _ = _one_line_error(capfd, ["view", str(folder), "--html", str(tmp_path / "p.html"),
                                      "--memory-limit", "100"])
    assert "more than the limit of 100 B; read it on a machine with more memory" in line


# ------------------------------------------------------------------ plans a robot cannot follow
def test_a_plan_too_fast_to_follow_is_flagged_and_u_max_forbids_it(capfd, tmp_path):
    import json

    from dcji_pin import load_result

    out = tmp_path / "fast"
    assert main(["plan", "trident_snake_body", "--T", "0.01", "--out", str(out), "--quiet",
                 "--no-plots"]) == 0
    summary = capfd.readouterr().out
    flag = [line for line in summary.splitlines() if line.startswith("flag ")]
    assert len(flag) == 1 and "exceeds flag_speed = 100" in flag[0] and "u_max" in flag[0]
    saved = json.loads((out / "results.json").read_text())
    speed = saved["conditioning"]["speed_max"]
    assert speed > 1000 and saved["flags"] and str(round(speed)) in saved["flags"][0]
    # our own check of the speed: ‖G(q(c)) u‖ at the saved samples of the accurate motion
    loaded = load_result(out)
    system, traj = loaded.problem.system, loaded.trajectory
    cdot = [system.G(system.robot.q_from_coordinates(c)) @ u
            for c, u in zip(traj.c, traj.u, strict=True)]
    assert np.linalg.norm(cdot, axis=1).max() == pytest.approx(speed, rel=1e-6)
    assert load_result(out).flags == saved["flags"]
    assert main(["plan", "trident_snake_body", "--T", "0.01", "--flag-speed", "inf",
                 "--out", str(out), "--quiet", "--no-plots"]) == 0
    assert "flag " not in capfd.readouterr().out
    assert json.loads((out / "results.json").read_text())["flags"] == []
    line, _ = _one_line_error(capfd, ["plan", "trident_snake_body", "--T", "0.01", "--u-max",
                                      "30", "--out", str(tmp_path / "b"), "--quiet"],
                              EXIT_PLANNING_FAILED)
    assert "input bounds" in line and not (tmp_path / "b").exists()


def test_a_plan_on_a_very_fine_grid_is_flagged():
    from dataclasses import replace

    problem = Problem.from_system(dcji_pin.load("trident_snake_body"))
    result = plan(problem, PlannerOptions(steps=12))
    assert result.success and result.steps > 12 and result.flags == []  # below 32 x 12
    ratio = result.steps / 12
    flagged = replace(result, options=replace(result.options, flag_grid=ratio))
    assert len(flagged.flags) == 1 and f"grid of {result.steps} RK4 steps" in flagged.flags[0]
    assert replace(result, options=replace(result.options, flag_grid=ratio * 1.01)).flags == []
