"""The constraint stage (issue 13): extra outputs vs null-space descent, known-answer scenarios.

Each scenario is planned once without its constraints (the plain plan, default options),
then the constraint stage (:func:`dcji_pin.planning.state_constraints.enforce`) runs from that plan
on its grid with each method:

* ``imbalanced``: one extra output z = Σ z_i (the default);
* ``imbalanced, one pass``: the same without the second pass that keeps the motion away from
  singular configurations (``singular_keep = 0``);
* ``imbalanced, each``: one extra output per constraint;
* ``nullspace``: −J#e − α (I − J#J) W⁻¹ ∇C.

Per method: success, steps, rollouts, seconds of the stage (best of the repetitions), the
worst slack on the *accurate* motion (DOP853 at rtol 1e-11, sampled 8 times per RK4 step
besides the nodes: the minimum clearance [m] for obstacles, the distance from the nearest
joint limit [rad], u_max − max |u| for input bounds) and the continuous end-point error.

    python -m benchmarks.bench_constraints [--quick] [--docs docs/constraints.md] [--json out.json]

``--docs`` rewrites the page's table between its ``bench_constraints`` markers.
"""

from __future__ import annotations

if __package__ in (None, ""):  # run as a file: python benchmarks/bench_constraints.py
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import argparse
import json
import math
import os
import re
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from benchmarks._runner import Study, Table, e, machine, machine_line, median, num, progress
from dcji_pin.errors import ConstraintViolation, PlanningError
from dcji_pin.motion.continuous import integrate
from dcji_pin.obstacles import Circle, ClearanceFrame, Polygon
from dcji_pin.planning.planner import plan
from dcji_pin.planning.problem import Problem
from dcji_pin.planning.schemes.base import Continuation
from dcji_pin.planning.state_constraints import EnforceOptions, check_feasible, enforce, report
from dcji_pin.robot.system import load

METHODS = (("imbalanced", EnforceOptions()),
           ("imbalanced, one pass", EnforceOptions(singular_keep=0.0)),
           ("imbalanced, each", EnforceOptions(rows="each")),
           ("nullspace", EnforceOptions(method="nullspace")))
RANDOM_SEED = 13
"""The seed of the random obstacles."""
BEGIN, END = "<!-- bench_constraints:begin -->", "<!-- bench_constraints:end -->"


def _box(x0, x1, y0, y1) -> Polygon:
    return Polygon(((x0, y0), (x1, y0), (x1, y1), (x0, y1)))


def _peak(problem: Problem) -> np.ndarray:
    """max_t |u_i(t)| (m,) of the plain plan of ``problem`` (dense samples of P(t) λ)."""
    lam = plan(replace(problem, obstacles=(), joint_limits=False, u_max=None)).lam
    t = np.linspace(0.0, problem.basis.T, 4001)
    return np.abs(problem.basis.functions(t) @ lam.reshape(problem.system.m, -1).T).max(axis=0)


def scenarios() -> dict[str, Problem]:
    """The scenarios of ``tests/planning/test_state_constraints.py``, the joint-input trident snake
    within its limits (the first pass runs into the σ guard, toward a singular
    configuration; the second pass, with the singularity penalty, meets the limits) and a
    joint limit with an obstacle."""
    dd, ts = load("diff_drive"), load("trident_snake_body")
    frames = ([ClearanceFrame(f"wheel_{i}", 0.02) for i in (1, 2, 3)]
              + [ClearanceFrame(f"motor_{i}", 0.012) for i in (1, 2, 3)]
              + [ClearanceFrame(f"link_{i}", 0.004, (0.06, 0.0, 0.0)) for i in (1, 2, 3)])
    return {
        "diff drive parks between two circles":
            Problem.from_system(dd, goal=(1.0, 0.4, 0.0),
                                obstacles=[Circle((0.65, 0.4), 0.15), Circle((1.35, 0.4), 0.15)],
                                clearance_frames=[("base", 0.1)], margin=0.02),
        "trident snake through a 0.3 m gap (9 discs)":
            Problem.from_system(ts, goal=(1.0, 0.0, 0.0),
                                obstacles=[_box(0.0, 0.1, 0.15, 0.6), _box(0.0, 0.1, -0.6, -0.15)],
                                clearance_frames=frames, margin=0.01),
        "trident snake (paper goal) within its joint limits":
            Problem.from_system(ts, joint_limits=True),
        "diff drive, |u_i| <= 0.8 x the plain peak":
            Problem.from_system(dd, u_max=0.8 * _peak(Problem.from_system(dd))),
        "trident snake, joint inputs (paper goal), within its joint limits":
            Problem.from_system(load("trident_snake_joint"), joint_limits=True),
        "trident snake (paper goal), joint limits and a circle":
            Problem.from_system(ts, joint_limits=True, obstacles=[Circle((0.3, 0.25), 0.08)],
                                clearance_frames=[("base", 0.06)]),
    }


def _worst(problem, lam) -> tuple[float, float, str]:
    """(worst slack on the accurate motion, its continuous end error, which constraint)."""
    motion = integrate(problem.system, problem.basis, problem.c0, lam)
    t = np.linspace(0.0, problem.basis.T, 101)
    traj = motion.sample(problem.system, problem.basis, t)
    entries = report(problem, traj, motion)
    worst = min(entries, key=lambda x: x["slack"])
    return (worst["slack"], float(np.linalg.norm(motion.y_T - problem.goal)), worst["name"])


def run(quick: bool = False) -> Study:
    """The study (``quick``: one repetition)."""
    study = Study("constraints", "The constraint stage: extra outputs vs null-space descent")
    repeats = 1 if quick else 3
    rows, recs = [], []
    for name, problem in scenarios().items():
        progress(f"constraints: {name}")
        t0 = time.perf_counter()
        result = plan(replace(problem, obstacles=(), joint_limits=False, u_max=None))
        plain_s = time.perf_counter() - t0
        plain_slack, _, _ = _worst(problem, result.lam)
        for label, opt in METHODS:
            best, out = math.inf, None
            for _ in range(repeats):
                ctx = Continuation(problem, result.options, None)
                ctx.use_grid(result.steps)
                ctx.e0_norm = float(np.linalg.norm(result.history[0].error))
                t0 = time.perf_counter()
                try:
                    lam, _, rec = enforce(ctx, result.lam, None, opt)
                    out = ("yes", rec["iterations"], rec["rollouts"], lam)
                except (ConstraintViolation, PlanningError) as exc:
                    out = (f"no ({type(exc).__name__})", len(ctx.history), ctx.rollouts, None)
                best = min(best, time.perf_counter() - t0)
            ok, steps, rollouts, lam = out
            slack, err, which = _worst(problem, lam) if lam is not None else (
                math.nan, math.nan, "")
            rows.append([name, label, ok, str(steps), str(rollouts), num(best),
                         num(plain_slack, ".4f"), num(slack, ".4f"), e(err)])
            recs.append({"scenario": name, "method": label, "success": ok == "yes",
                         "steps": steps, "rollouts": rollouts, "seconds": best,
                         "plain_seconds": plain_s, "plain_rollouts": result.rollouts,
                         "plain_worst_slack": plain_slack, "worst_slack": slack,
                         "worst_constraint": which, "continuous_error": err})
    study.add(Table(["scenario", "method", "success", "steps", "rollouts", "seconds",
                     "plain worst slack", "worst slack", "continuous ‖e‖"], rows))
    study.records["runs"] = recs
    random_section(study, 3 if quick else 10)
    return study


def random_obstacles(name: str, n: int, seed: int = RANDOM_SEED):
    """n seeded problems: the model's default problem with one circle across its plain path.

    The circle (radius 0.04–0.1 m) is centred at a random point of the plain plan's base path
    (t uniform in [0.2 T, 0.8 T]), moved sideways by up to half its radius; the base keeps
    clear with radius 0.02 m. Problems whose start or goal is not clear are redrawn.
    """
    system = load(name)
    base = Problem.from_system(system)
    result = plan(base)
    rng = np.random.default_rng(seed)  # the first n of a longer run are the same
    out = []
    while len(out) < n:
        t = rng.uniform(0.2, 0.8) * base.basis.T
        c = np.asarray(result.certificate.motion.dense(t)).reshape(-1)
        ix = [system.robot.coordinate_index(k) for k in ("x", "y")]
        radius = rng.uniform(0.04, 0.1)
        center = c[ix] + rng.uniform(-0.5, 0.5, 2) * radius
        problem = replace(base, obstacles=(Circle(tuple(center), radius),),
                          clearance_frames=(ClearanceFrame("base", 0.02),))
        try:
            check_feasible(problem)
        except ConstraintViolation:
            continue
        out.append(problem)
    return result, out


def random_section(study: Study, n: int) -> None:
    """Seeded circles across the plain path: successes and rollouts of each method."""
    rows, recs = [], []
    for name in ("diff_drive", "trident_snake_body"):
        progress(f"constraints: {n} random obstacles, {name}")
        result, problems = random_obstacles(name, n)
        for label, opt in METHODS:
            ok, rollouts, seconds = 0, [], []
            for problem in problems:
                ctx = Continuation(problem, result.options, None)
                ctx.use_grid(result.steps)
                t0 = time.perf_counter()
                try:
                    lam, _, rec = enforce(ctx, result.lam, None, opt)
                except (ConstraintViolation, PlanningError):
                    continue
                seconds.append(time.perf_counter() - t0)
                slack, err, _ = _worst(problem, lam)
                if slack >= 0 and err <= result.options.tol_continuous:
                    ok += 1
                    rollouts.append(rec["rollouts"])
            rows.append([name, label, f"{ok}/{n}", num(median(rollouts), ".0f"),
                         str(max(rollouts)) if rollouts else "—", num(median(seconds))])
            recs.append({"model": name, "method": label, "successes": ok, "n": n,
                         "rollouts": rollouts, "seconds": seconds})
    study.add(f"### One random circle across the plain path\n\n{n} seeded problems per model "
              f"(`random_obstacles`, seed {RANDOM_SEED}): the default problem and one circle "
              f"of radius 0.04–0.1 m centred near a random point of the plain plan's base path; "
              f"the base keeps 0.02 m + the 0.02 m margin clear. A success keeps clear on the "
              f"accurate motion and ends within tol_continuous of y_d; 'rollouts' are the "
              f"stage's, median and max over the successes.",
              Table(["model", "method", "successes", "median rollouts", "max rollouts",
                     "median seconds"], rows))
    study.records["random"] = recs
    rows, recs = [], []
    for name in ("diff_drive", "trident_snake_body", "trident_snake_joint", "car"):
        progress(f"constraints: {n} random obstacles through plan(), {name}")
        _, problems = random_obstacles(name, n)
        ok, rollouts, seconds, failures = 0, [], [], {}
        for problem in problems:
            t0 = time.perf_counter()
            try:
                result = plan(problem)
            except PlanningError as exc:
                failures[type(exc).__name__] = failures.get(type(exc).__name__, 0) + 1
                continue
            seconds.append(time.perf_counter() - t0)
            slack, err, _ = _worst(problem, result.lam)
            if slack >= 0 and err <= result.options.tol_continuous:
                ok += 1
                rollouts.append(result.rollouts)
        rows.append([name, f"{ok}/{n}", num(median(rollouts), ".0f"),
                     str(max(rollouts)) if rollouts else "—", num(median(seconds)),
                     ", ".join(f"{k} {v}" for k, v in failures.items()) or "—"])
        recs.append({"model": name, "successes": ok, "n": n, "rollouts": rollouts,
                     "seconds": seconds, "failures": failures})
    study.add("### The same through `plan()`\n\nThe whole planner on the same kind of "
              "problems, for four models: the plain plan, the constraint stage, the "
              "certification (refining the RK4 grid as needed) and the check on the accurate "
              "motion. A success keeps clear on the accurate motion and ends within "
              "tol_continuous; 'rollouts' and 'seconds' are the whole plan's; a failure is "
              "the planner's typed error.",
              Table(["model", "successes", "median rollouts", "max rollouts",
                     "median seconds", "failures"], rows))
    study.records["plan"] = recs


def _write_docs(path: Path, study: Study, command: str, m: dict) -> None:
    text = path.read_text(encoding="utf-8")
    if BEGIN not in text or END not in text:
        raise SystemExit(f"{path}: no {BEGIN} ... {END} markers")
    body = "\n\n".join([f"`{command}` wrote this table (best of the repetitions; do not edit "
                        f"it by hand).", machine_line(m),
                        *[b.markdown() if isinstance(b, Table) else b for b in study.blocks]])
    new = re.sub(re.escape(BEGIN) + ".*?" + re.escape(END),
                 lambda _: f"{BEGIN}\n{body}\n{END}", text, flags=re.S)
    path.write_text(new, encoding="utf-8")


def main(argv=None) -> int:
    """``python -m benchmarks.bench_constraints``."""
    parser = argparse.ArgumentParser(prog="benchmarks.bench_constraints")
    parser.add_argument("--quick", action="store_true", help="one repetition")
    parser.add_argument("--docs", type=Path, help="rewrite the table in this page")
    parser.add_argument("--json", type=Path, help="write the records here")
    args = parser.parse_args(argv)
    command = " ".join(["python -m benchmarks.bench_constraints",
                        *(sys.argv[1:] if argv is None else argv)])
    m = machine()
    t0 = time.perf_counter()
    study = run(args.quick)
    study.seconds = time.perf_counter() - t0
    m["loadavg_end"] = list(os.getloadavg()) if hasattr(os, "getloadavg") else []
    print(study.text())
    if args.docs:
        _write_docs(args.docs, study, command, m)
    if args.json:
        args.json.write_text(json.dumps({"machine": m, **study.records}, indent=1,
                                        default=float) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
