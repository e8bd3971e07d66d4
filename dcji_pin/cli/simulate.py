"""``dcji-pin simulate RESULT_DIR``: drive the full constrained dynamics with a plan's torques.

Loads the result folder, applies its τ(t) open loop to M q̈ + N = B τ + Aᵀ λ_c, A q̇ = 0
(:func:`dcji_pin.motion.simulate.simulate`) and prints how far the simulated motion strays from the
planned one: the largest ‖c_sim − c_plan‖ over [0, T], the end-point error and the
constraint residual. Exit codes: 0 done; 2 bad input (no such folder, a model without
actuators); 1 the simulation failed.
"""

from __future__ import annotations

import argparse
import sys

from ..errors import NonholonomicSystemError, PlanningError
from ..motion.simulate import BAUMGARTE, simulate_result
from ..results.folder import load_result

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``simulate`` subcommand."""
    p = subparsers.add_parser(
        "simulate", help="simulate a plan's torques on the full constrained dynamics",
        description="Apply a result folder's torques tau(t) open loop to the full constrained "
                    "Lagrangian dynamics (Pinocchio's constrained forward dynamics, DOP853) "
                    "from the plan's start and report the deviation from the planned motion.")
    p.add_argument("result", metavar="RESULT_DIR", help="a result folder of dcji-pin plan")
    p.add_argument("--baumgarte", metavar="BETA", type=float, default=BAUMGARTE,
                   help=f"beta [1/s] of the constraint stabilisation (default: {BAUMGARTE:g})")
    p.add_argument("--segments", metavar="N", type=int, default=1,
                   help="restart from the plan's state N - 1 times (multiple shooting), for "
                        "an unstable open-loop motion; 1: one open-loop run (default: 1)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``dcji-pin simulate``; returns the exit code."""
    result = load_result(args.result)
    try:
        sim = simulate_result(result, args.baumgarte, args.segments)
    except (PlanningError, NonholonomicSystemError) as exc:
        print(f"dcji-pin: simulation failed: {exc}", file=sys.stderr)
        return 1
    print(f"simulated    {result.problem.basis.T:g} s under the plan's torques, open loop "
          f"(DOP853, {sim.evaluations} evaluations, Baumgarte beta = {sim.baumgarte:g} 1/s"
          + (f", {sim.segments} segments from the plan's state" if sim.segments > 1 else "")
          + ")")
    print(f"deviation    max |q_sim - q_plan| = {sim.deviation:.3e}")
    print(f"end point    |q_sim(T) - q_plan(T)| = {sim.end_error:.3e}")
    print(f"constraints  max |A(q) q'| = {sim.constraint_residual:.3e} m/s")
    return 0
