"""dcji-pin against Crocoddyl on the unicycle: time per plan, end-point error, energy.

The peer a user would pick for a wheeled robot's parking manoeuvre is Crocoddyl
(``crocoddyl.ActionModelUnicycle``: explicit-Euler unicycle steps, cost
½ (w_x² ‖x‖² + w_u² ‖u‖²) per step; FDDP). Both plan the same ten goals from the origin: the
parallel-parking goal (0, 0.4, 0) and nine seeded goals with |x|, |y| ≤ 0.6 m, |θ| ≤ π, over
T = 10 s:

* Crocoddyl: N = 100 and 1000 Euler steps of dt = T / N, running weights (w_x, w_u) = (0, 1)
  (only the controls are penalised on the way), terminal weights w_x = 1e2, 1e3, 1e4 on the
  pose relative to the goal (the start is put in the goal's frame, where the model's target is
  the origin; a unicycle's motion is the same in any frame). FDDP from zero controls, at most
  500 iterations; one solve before the timed ones warms it up. (On the parallel-parking goal
  zero controls are a stationary point of its problem — at rest the unicycle's linearisation
  has no sideways motion — so FDDP stops there after one iteration, 0.4 m off.) With the
  shooting problem's default threads (OpenMP, one per core) and, for weight 1e3, on one thread.
* dcji-pin: ``diff_drive_unicycle`` (the URDF differential drive with inputs (v, ω)),
  ``plan()`` with the default options (the DCJI homotopy, certified to 1e-6 on the continuous
  system), on the compiled kernel and on the Python path.

Each plan's controls are then run on the continuous unicycle, computed here independently of
both: Crocoddyl's piecewise-constant (v, ω) by exact arcs, dcji-pin's u(t) = P(t) λ by DOP853
(rtol 1e-12) on ẋ = v cos θ, ẏ = v sin θ, θ̇ = ω. 'end-point error' is ‖(x, y, θ)(T) − y_d‖;
'energy' is ∫ uᵀu dt (exact for the piecewise-constant controls, Simpson on 20 001 points for
dcji-pin's). Times are per plan (perf_counter), all in one run, interleaved goal by goal.

    python -m benchmarks.bench_peer [--quick] [--markdown out.md] [--json out.json]
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

if __package__ in (None, ""):  # run as a file: python benchmarks/bench_peer.py
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np
from scipy.integrate import simpson, solve_ivp

from benchmarks._runner import Study, Table, e, main_for, median, num, progress, system
from dcji_pin.errors import DcjiError
from dcji_pin.planning.planner import PlannerOptions, Problem, plan

T = 10.0
PARKING = (0.0, 0.4, 0.0)
SEED = 27
BOX = (0.6, 0.6, math.pi)
MODEL = "diff_drive_unicycle"
TARGET_SPEED = 1.0
"""Median certified dcji-pin plan / median Crocoddyl plan (weight 1e3, 100 steps): ≤ 1."""
TARGET_ACCURACY = 1000.0
"""Crocoddyl's median end-point error / dcji-pin's (same plans): ≥ 1000."""


def goals(n: int = 10) -> list[np.ndarray]:
    """The parallel-parking goal and n − 1 seeded goals in the box."""
    rng = np.random.default_rng(SEED)
    hi = np.array(BOX)
    return [np.array(PARKING)] + [rng.uniform(-hi, hi) for _ in range(n - 1)]


def unicycle_arcs(us: np.ndarray, dt: float) -> np.ndarray:
    """The end pose (3,) of piecewise-constant (v, ω) (N, 2) from the origin, exact arcs."""
    x = y = th = 0.0
    for v, w in us:
        th1 = th + w * dt
        if abs(w * dt) > 1e-9:
            x += v / w * (math.sin(th1) - math.sin(th))
            y -= v / w * (math.cos(th1) - math.cos(th))
        else:  # a straight step (the arc's limit, to second order)
            x += v * dt * math.cos(th + 0.5 * w * dt)
            y += v * dt * math.sin(th + 0.5 * w * dt)
        th = th1
    return np.array([x, y, th])


def unicycle_smooth(u_of_t, T_: float) -> np.ndarray:
    """The end pose (3,) of smooth controls u(t) = (v, ω) from the origin, DOP853."""
    def rhs(t, z):
        v, w = u_of_t(t)
        return [v * math.cos(z[2]), v * math.sin(z[2]), w]
    sol = solve_ivp(rhs, (0.0, T_), [0.0, 0.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-14)
    return sol.y[:, -1]


def crocoddyl_plan(goal: np.ndarray, steps: int, weight: float,
                   threads: int | None = None) -> dict:
    """One FDDP plan of Crocoddyl's unicycle to ``goal``: time, iterations, error, energy.
    ``threads``: the shooting problem's ``nthreads`` (None: Crocoddyl's default)."""
    import crocoddyl

    dt = T / steps
    c, s = math.cos(goal[2]), math.sin(goal[2])
    x0 = np.array([-(c * goal[0] + s * goal[1]), s * goal[0] - c * goal[1], -goal[2]])
    running = crocoddyl.ActionModelUnicycle()
    running.dt, running.costWeights = dt, np.array([0.0, 1.0])
    terminal = crocoddyl.ActionModelUnicycle()
    terminal.dt, terminal.costWeights = dt, np.array([weight, 0.0])
    problem = crocoddyl.ShootingProblem(x0, [running] * steps, terminal)
    if threads is not None:
        problem.nthreads = threads
    solver = crocoddyl.SolverFDDP(problem)
    t0 = time.perf_counter()
    converged = solver.solve([x0] * (steps + 1), [np.zeros(2)] * steps, 500)
    seconds = time.perf_counter() - t0
    us = np.array(solver.us)
    end = unicycle_arcs(us, dt)
    return {"goal": goal.tolist(), "steps": steps, "weight": weight,
            "threads": int(problem.nthreads), "default_threads": threads is None,
            "seconds": seconds,
            "iterations": int(solver.iter), "converged": bool(converged),
            "error": float(np.linalg.norm(end - goal)), "energy": float((us ** 2).sum() * dt)}


def dcji_plan(goal: np.ndarray, kernel: str) -> dict:
    """One certified dcji-pin plan of diff_drive_unicycle to ``goal``."""
    problem = Problem.from_system(system(MODEL), goal=goal, T=T)
    t0 = time.perf_counter()
    try:
        result = plan(problem, PlannerOptions(kernel=kernel))
    except DcjiError as exc:
        return {"goal": goal.tolist(), "kernel": kernel, "seconds": time.perf_counter() - t0,
                "failure": type(exc).__name__}
    seconds = time.perf_counter() - t0
    basis, m = problem.basis, problem.system.m
    Lam = result.lam.reshape(m, basis.k)
    end = unicycle_smooth(lambda t: basis.functions(np.array([t]))[0] @ Lam.T, T)
    t = np.linspace(0.0, T, 20001)
    u = basis.functions(t) @ Lam.T
    return {"goal": goal.tolist(), "kernel": kernel, "seconds": seconds,
            "iterations": int(result.iterations), "rollouts": int(result.rollouts),
            "steps": int(result.certificate.steps), "certified": result.continuous_error,
            "error": float(np.linalg.norm(end - goal)),
            "energy": float(simpson((u ** 2).sum(axis=1), x=t)), "failure": None}


def run(quick: bool) -> Study:
    """The study (quick: three goals, 100 steps, weight 1e3 only)."""
    import crocoddyl  # noqa: F401 - the `bench` extra; fails here with its name if missing

    study = Study("peer", "Against Crocoddyl: parking a unicycle")
    gs = goals(3 if quick else 10)
    configs = [(100, 1e3, None), (100, 1e3, 1)]
    if not quick:
        configs = ([(n, w, None) for n in (100, 1000) for w in (1e2, 1e3, 1e4)]
                   + [(100, 1e3, 1), (1000, 1e3, 1)])
    crocoddyl_plan(gs[0], 100, 1e3)  # the first solve's warm-up (library loading, allocation)
    dcji_plan(gs[0], "auto")
    croc: dict = {c: [] for c in configs}
    ours: dict = {"auto": [], "python": []}
    for i, g in enumerate(gs):
        progress(f"peer: goal {i}")
        for c in configs:
            croc[c].append(crocoddyl_plan(g, *c))
        for k in ours:
            ours[k].append(dcji_plan(g, k))
    rows = []
    for (n, w, threads), recs in croc.items():
        rows.append([f"Crocoddyl FDDP, {n} Euler steps, terminal weight {w:.0e}, "
                     f"{recs[0]['threads']} thread(s)"
                     + (" (its default)" if threads is None else ""),
                     f"{sum(r['converged'] for r in recs)}/{len(recs)}",
                     num(1e3 * median([r["seconds"] for r in recs]), ".1f"),
                     num(1e3 * max(r["seconds"] for r in recs), ".1f"),
                     num(median([r["iterations"] for r in recs]), ".0f"),
                     e(median([r["error"] for r in recs])), e(max(r["error"] for r in recs)),
                     num(median([r["energy"] for r in recs]), ".4f")])
    for k, recs in ours.items():
        ok = [r for r in recs if r["failure"] is None]
        label = "compiled kernel" if k == "auto" else "Python path"
        rows.append([f"dcji-pin {MODEL}, DCJI homotopy, certified ({label})",
                     f"{len(ok)}/{len(recs)}",
                     num(1e3 * median([r["seconds"] for r in ok]), ".1f"),
                     num(1e3 * max((r["seconds"] for r in ok), default=math.nan), ".1f"),
                     num(median([r["rollouts"] for r in ok]), ".0f") + " rollouts",
                     e(median([r["error"] for r in ok])),
                     e(max((r["error"] for r in ok), default=math.nan)),
                     num(median([r["energy"] for r in ok]), ".4f")])
    ref = croc[(100, 1e3, None)]
    one = croc[(100, 1e3, 1)]
    ok = [r for r in ours["auto"] if r["failure"] is None]
    t_croc, t_ours = median([r["seconds"] for r in ref]), median([r["seconds"] for r in ok])
    err_croc, err_ours = median([r["error"] for r in ref]), median([r["error"] for r in ok])
    speed, accuracy = t_ours / t_croc, err_croc / err_ours
    met = len(ok) == len(gs) and speed <= TARGET_SPEED and accuracy >= TARGET_ACCURACY
    t_one = median([r["seconds"] for r in one])
    kernel_ratio = (median([r["seconds"] for r in ours["python"] if r["failure"] is None])
                    / t_ours)
    study.add(f"{len(gs)} goals (the parallel-parking goal {PARKING} and seeded goals with "
              f"|x|, |y| ≤ 0.6 m, |θ| ≤ π), T = {T:.0f} s, from the origin; see "
              f"`benchmarks/bench_peer.py` for both set-ups. Times are medians over the goals "
              f"(the max beside); 'iterations' are FDDP's, or dcji-pin's rollouts; the errors "
              f"are those of each plan's controls on the continuous unicycle, integrated "
              f"independently of both planners (exact arcs, DOP853); energy ∫ uᵀu dt "
              f"[m²/s, rad²/s mixed].",
              Table(["planner", "converged", "median ms", "max ms", "iterations",
                     "end-point error median", "max", "energy median"], rows),
              f"dcji-pin on the Python path takes {kernel_ratio:.1f}× as long as on the "
              f"compiled kernel (medians, same goals, same run). Crocoddyl's default "
              f"shooting problem runs on as many OpenMP threads as the machine has cores "
              f"({ref[0]['threads']} here); on one thread its median plan (weight 1e3, 100 "
              f"steps) takes {1e3 * t_one:.2f} ms, {t_ours / t_one:.0f}× less than dcji-pin's "
              f"— on a shared machine the threads' synchronisation dominates its default's "
              f"time. The target compares with the default, as a user would run it.",
              study.target("the median certified dcji-pin plan no slower than Crocoddyl's "
                           "median (weight 1e3, 100 steps), with an end-point error ≥ 1000× "
                           "smaller", met,
                           f"time ratio {speed:.2f} ({1e3 * t_ours:.1f} ms against "
                           f"{1e3 * t_croc:.1f} ms), error ratio {accuracy:.1e}"))
    study.records.update(crocoddyl=[r for recs in croc.values() for r in recs],
                         dcji=ours, target={"time_ratio": speed, "error_ratio": accuracy,
                                            "met": met})
    return study


if __name__ == "__main__":
    main_for(run, "bench_peer")
