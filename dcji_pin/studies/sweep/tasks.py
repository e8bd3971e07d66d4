"""One task of a sweep: one plan → one row of the table.

:func:`run_task` runs on a Dask worker (or in a plain loop): it loads the model (once per
process), plans with :func:`dcji_pin.plan`, and returns a flat row. A planner failure that
dcji-pin names (a :class:`~dcji_pin.errors.DcjiError`: SingularJacobian, Diverged,
IterationLimit, a system singular along the motion, ...) is a result, recorded with its type
and message; any other exception is a bug and propagates (the sweep reports it and does not
write a row, so that a rerun tries the task again).
"""

from __future__ import annotations

import functools
import json
import math
import os
import socket
import time

from ...errors import DcjiError, PlanBudget
from ...motion.rollout import Rollout
from ...planning.planner import PlannerOptions, PlanResult, Problem, plan
from ...robot.system import System, load
from ...spec import GlobalOptions
from .columns import ROW_FIELDS

__all__ = ["ROW_FIELDS", "energy", "problem_of", "row_of", "run_task"]



@functools.lru_cache(maxsize=16)
def _system(model: str) -> System:
    """The model's system, loaded once per process."""
    return load(model)


def problem_of(params: dict) -> Problem:
    """The :class:`~dcji_pin.planning.planner.Problem` of a task's parameters."""
    route = GlobalOptions(**params["global"]) if "global" in params else None
    return Problem.from_system(_system(params["model"]), goal=params["goal"], T=params["T"],
                               harmonics=params["harmonics"], global_route=route)


def options_of(params: dict) -> PlannerOptions:
    """The :class:`~dcji_pin.planning.planner.PlannerOptions` of a task's parameters."""
    return PlannerOptions.from_dict({**params["options"], "inverse": params["inverse"]})


def energy(result: PlanResult) -> float:
    """E = ∫₀ᵀ uᵀ F(q) u dt = λᵀ R(λ) λ of a plan [J·s for SI inputs], with R(λ) the DCJI
    metric of one rollout on the plan's certified grid (``result.steps`` RK4 steps;
    F = Gᵀ M G: twice the kinetic energy)."""
    problem = result.problem
    rollout = Rollout(problem.system, problem.basis, problem.c0, int(result.steps))
    R = rollout.evaluate(result.lam, jacobian=False, metric=True).R
    return float(result.lam @ R @ result.lam)


def _worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def row_of(task: dict, problem: Problem | None = None, result: PlanResult | None = None,
           error: DcjiError | None = None, task_seconds: float = math.nan) -> dict:
    """The table row of a task from its problem and its plan (``result``) or its typed
    failure (``error``)."""
    params = task["params"]
    row = {"index": task["index"], "task_id": task["id"], "model": params["model"],
           "inverse": params["inverse"], "goal": [float(g) for g in params["goal"]],
           "output_names": ",".join(_system(params["model"]).output_map.names),
           "T": params["T"], "harmonics": params["harmonics"],
           "s": None, "options": _options_text(params["options"]), "success": False,
           "error_type": None, "error_message": None, "final_error": math.nan,
           "continuous_error": None, "steps": None, "length": math.nan,
           "area_signed": math.nan, "area_lobes": math.nan, "energy": math.nan,
           "rollouts": None, "iterations": None, "seconds": math.nan,
           "task_seconds": float(task_seconds), "lam": None, "worker": _worker_name()}
    if problem is not None:
        basis = problem.basis
        row.update(T=basis.T, s=basis.s,
                   harmonics=getattr(basis, "harmonics", getattr(basis, "degree", None)))
    if result is not None:
        row.update(
            success=result.success, final_error=result.final_error,
            rollouts=result.rollouts, iterations=result.iterations, seconds=result.seconds,
            lam=[float(x) for x in result.lam],
            **{k: float(v) for k, v in result.metrics.items()})
        try:
            row["energy"] = energy(result)
        except DcjiError:  # e.g. a grid too coarse for the metric: no energy, still a plan
            pass
        row["continuous_error"] = float(result.continuous_error)
        row["steps"] = int(result.steps)
        if not result.success:
            row["error_type"] = "NotConverged"
            row["error_message"] = (f"final error {result.final_error:.3e} >= tol "
                                    f"{result.options.tol:.1e}")
    if error is not None:
        # the plan-wide budget keeps the name the tables have always had
        row["error_type"] = ("RolloutBudget" if isinstance(error, PlanBudget)
                             else type(error).__name__)
        row["error_message"] = str(error)
        history = getattr(error, "result", None)
        history = history.get("history") if isinstance(history, dict) else None
        if history:
            row["iterations"] = history[-1].iteration
            row["rollouts"] = history[-1].rollouts
            row["final_error"] = float(history[-1].error)
    return row


def _options_text(options: dict) -> str:
    return json.dumps(options, sort_keys=True, separators=(",", ":"))


def run_task(task: dict) -> dict:
    """Plan one task ({"index", "id", "params"}, see :class:`.spec.Task`) and return its row.

    Raises:
        Exception: anything that is not a :class:`~dcji_pin.errors.DcjiError` (a bug).
    """
    t0 = time.perf_counter()
    problem = None
    try:
        problem = problem_of(task["params"])
        result = plan(problem, options_of(task["params"]))
    except DcjiError as exc:
        return row_of(task, problem, error=exc, task_seconds=time.perf_counter() - t0)
    row = row_of(task, problem, result)
    row["task_seconds"] = time.perf_counter() - t0
    return row
