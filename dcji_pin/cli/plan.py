"""``dcji-pin plan MODEL``: plan a motion of any model file and write its result folder.

MODEL is a model file (a path, or a bundled model's name such as ``trident_snake_body``).
Every field of the problem defaults to the model file's ``[problem]`` table; the options
override them. While it plans, one line per iteration goes to stderr (iteration, ‖e‖, step,
rollouts, elapsed seconds; none with ``--quiet``). At the end the summary (final error,
iterations, rollouts, seconds, metrics) and, last, the result folder's path go to stdout.
The folder (default ``results/<model name>``) is written by
:func:`dcji_pin.display.result_plots.save_plan`.

Exit codes: 0 success; 2 bad input (unknown model, a goal of the wrong size or not finite,
T <= 0, harmonics < 0, a basis smaller than the output, an option out of range, an output
folder that is not a result folder) — checked before planning; 1 the planner failed
(SingularJacobian, Diverged, IterationLimit, or the system turned singular along the motion);
130 Ctrl-C. Each failure is one line on stderr, and no result folder is written.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path

from ..display.result_plots import save_plan
from ..errors import (
    FrameNotFound,
    NonholonomicSystemError,
    OptionFrameNotFound,
    PlanningError,
    ProblemError,
)
from ..model_file import parse_number
from ..motion.limit_violations import format_violations
from ..motion.resources import parse_bytes
from ..motion.rest import REST
from ..obstacles import Circle, Polygon
from ..planning.optimize import METHODS as OPTIMIZE_METHODS
from ..planning.optimize import OptimizeOptions
from ..planning.options import OBJECTIVES, OPTIMIZE_STARTS, SCHEMES
from ..planning.planner import IterationRecord, PlannerOptions, Problem, check_bounds, plan
from ..planning.state_constraints import METHODS as CONSTRAINT_METHODS
from ..planning.state_constraints import EnforceOptions
from ..planning.state_constraints import report as state_report
from ..planning.torques import summary_line
from ..results.folder import check_output_folder
from ..results.lock import folder_lock
from ..robot.system import load
from . import one_line
from .route import add_global_arguments, global_from_args, strategy_line

__all__ = ["EXIT_PLANNING_FAILED", "format_summary", "register", "run"]

EXIT_PLANNING_FAILED = 1
BASES = ("trig", "legendre")

# argparse takes "-1" for a value but "-pi/2", "-inf" or "-1e-3" for an unknown option; a
# value of --goal may be any of them. This matcher (per parser) tells argparse they are values.
_NEGATIVE_VALUE = re.compile(r"^-\s*(?:\.?\d|pi|inf|nan)", re.IGNORECASE)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``plan`` subcommand."""
    p = subparsers.add_parser(
        "plan", help="plan a motion of a model file's robot and write a result folder",
        description="Plan a motion with a Jacobian inverse in the endogenous configuration "
                    "space (defaults from the model file's [problem]) and write a result "
                    "folder: results.json, trajectory.csv and plots. Progress goes to stderr, "
                    "the summary and the folder's path to stdout.")
    p._negative_number_matcher = _NEGATIVE_VALUE  # values like -pi/2 (see _NEGATIVE_VALUE)
    p.add_argument("model", metavar="MODEL",
                   help="model file (path, or a bundled name such as trident_snake_body)")
    p.add_argument("--goal", nargs="+", metavar="Y",
                   help="the output y_d, r values (numbers or expressions like pi/2, -3pi/4); "
                        "default: problem.goal")
    p.add_argument("--inverse", default="dc", metavar="{dc,mp,damped}",
                   help="Jacobian inverse: dc (dynamically consistent), mp (Moore-Penrose), "
                        "damped (default: dc)")
    p.add_argument("--T", dest="T", metavar="T", help="horizon [s] (default: problem.T)")
    p.add_argument("--harmonics", metavar="K",
                   help="trig: harmonics per input; legendre: highest degree "
                        "(default: problem.basis.harmonics)")
    p.add_argument("--basis", metavar="{trig,legendre}",
                   help="basis family (default: problem.basis.family)")
    p.add_argument("--raw-basis", action="store_true",
                   help="raw (not orthonormal) basis functions")
    p.add_argument("--scheme", default="homotopy", metavar="{" + ",".join(SCHEMES) + "}",
                   help="continuation scheme (default: homotopy)")
    p.add_argument("--gamma-dtheta", metavar="X",
                   help=f"euler: the step γΔθ (default: {PlannerOptions.gamma_dtheta})")
    p.add_argument("--tol", metavar="TOL",
                   help=f"stop when ‖e‖ < TOL (default: {PlannerOptions.tol:g})")
    p.add_argument("--steps", metavar="N",
                   help=f"RK4 steps of every rollout (default: {PlannerOptions.steps})")
    p.add_argument("--tol-continuous", metavar="TOL",
                   help="the certified end point: the controls, integrated on the continuous "
                        "system by an independent accurate integrator, land within TOL of "
                        f"the goal (default: {PlannerOptions.tol_continuous:g})")
    p.add_argument("--steps-max", metavar="N",
                   help="the finest RK4 grid the certification may refine to "
                        f"(default: {PlannerOptions.steps_max}, or --steps if larger)")
    p.add_argument("--refine", metavar="{auto,newton,replan}",
                   help="on a refined grid: Newton steps from the current plan, the whole "
                        "scheme again, or auto: a replan when the grid was far off "
                        "(default: auto)")
    p.add_argument("--max-iterations", metavar="N",
                   help=f"iteration limit (default: {PlannerOptions.max_iterations})")
    p.add_argument("--on-singular", default="raise", metavar="{raise,damp}",
                   help="on a singular mobility matrix: raise (fail) or damp (switch to the "
                        "damped inverse) (default: raise)")
    p.add_argument("--restarts", metavar="N",
                   help="alternatives to try when the straight path fails: bent paths "
                        "through corners of the output box, moving starts, random waypoints "
                        f"(default: {PlannerOptions.restarts})")
    p.add_argument("--rest-perturbation", metavar="X",
                   help="the start-at-rest rule: perturb a singular λ0 by X·N(0, I); 0: off "
                        f"(default: {PlannerOptions.rest_perturbation:g})")
    p.add_argument("--seed", metavar="N",
                   help="seed of the start-at-rest rule and the waypoints "
                        f"(default: {PlannerOptions.seed})")
    p.add_argument("--optimize", metavar="{" + ",".join(OBJECTIVES) + "}",
                   help="after reaching the goal, lower this running cost among the plans "
                        "that reach it (energy: ∫ uᵀ F(q) u dt), the end point kept "
                        "(default: none)")
    p.add_argument("--optimize-start", metavar="{" + ",".join(OPTIMIZE_STARTS) + "}",
                   help="where --optimize starts: plan (the certified plan of the inverse; "
                        "the summary shows its cost before the optimum's) or lam0 (the SQP "
                        "from λ0 itself, without the plain plan: fewer rollouts; the plan "
                        f"after a failure) (default: {PlannerOptions.optimize_start})")
    p.add_argument("--optimize-method", metavar="{" + ",".join(OPTIMIZE_METHODS) + "}",
                   help="with --optimize: the optimiser's method "
                        f"(OptimizeOptions.method; default: {OptimizeOptions.method})")
    p.add_argument("--constraint-method", metavar="{" + ",".join(CONSTRAINT_METHODS) + "}",
                   help="the state-constraint stage's method (EnforceOptions.method; "
                        f"default: {EnforceOptions.method})")
    p.add_argument("--coarse-steps", metavar="N",
                   help="with --optimize: the RK4 steps of the coarse grid where the plan and "
                        "most of the optimisation run before it ends on --steps; 0: all on "
                        "--steps (default: ⌈steps/4⌉, at least twice the basis functions per "
                        "input, even)")
    p.add_argument("--obstacle", action="append", nargs="+", metavar="ARG",
                   help="an obstacle in the XY plane [m] (repeatable): 'circle X Y R' or "
                        "'polygon x1 y1 x2 y2 x3 y3 ...' (convex); default: "
                        "problem.obstacles")
    p.add_argument("--clearance-frame", action="append", nargs=2, metavar=("FRAME", "RADIUS"),
                   help="a robot disc that keeps clear of the obstacles (repeatable; 'base' "
                        "is the planar base); default: problem.clearance_frames, else the "
                        "base with radius 0")
    p.add_argument("--margin", metavar="M",
                   help="the clearance kept beyond 0 [m] (also from joint limits [rad], and "
                        "as a fraction of u_max below input bounds) (default: problem.margin "
                        "or 0.02)")
    p.add_argument("--joint-limits", action="store_true",
                   help="plan within the URDF's joint limits")
    p.add_argument("--u-max", nargs="+", metavar="U",
                   help="input bounds |u_i| <= U_i, one per input or one for all "
                        "(default: problem.u_max)")
    add_global_arguments(p)
    p.add_argument("--effort-limits", action="store_true",
                   help="plan within the actuators' effort limits |tau_i| <= the URDF's "
                        "<limit effort> (or --effort-max)")
    p.add_argument("--effort-max", nargs="+", metavar="TAU",
                   help="effort bounds, one per actuator, in place of the URDF's "
                        "(default: problem.effort_max)")
    p.add_argument("--rest", metavar="{" + ",".join(REST) + "}",
                   help="rest-to-rest: plan with u(0) = 0 (start), u(T) = 0 (end) or both, "
                        "exactly (with the trig basis all three are the same); default: "
                        "problem.rest or none")
    p.add_argument("--memory-limit", metavar="BYTES",
                   help="refuse a plan whose memory, estimated from its sizes before "
                        "anything is allocated, exceeds BYTES (e.g. 4GiB, 512MB, 2e9) "
                        "(default: half of the available memory)")
    p.add_argument("--time-limit", metavar="SECONDS",
                   help="stop the plan with TimeLimit after SECONDS of wall-clock time, "
                        "nothing written (default: none)")
    p.add_argument("--flag-speed", metavar="V",
                   help="flag a plan whose peak coordinate speed exceeds V (m/s and rad/s "
                        f"together) (default: {PlannerOptions.flag_speed:g})")
    p.add_argument("--flag-grid", metavar="X",
                   help="flag a plan whose final RK4 grid has at least X * steps steps "
                        f"(default: {PlannerOptions.flag_grid:g})")
    p.add_argument("--out", metavar="DIR",
                   help="result folder (default: results/<model name>)")
    p.add_argument("--no-plots", action="store_true", help="write no plots")
    p.add_argument("--svg", action="store_true", help="write every plot as SVG too (slower)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=run)


# ---------------------------------------------------------------------- parsing
def _number(text: str | None, field: str) -> float | None:
    """A float from a number or a π expression; None stays None. Non-finite values pass."""
    if text is None:
        return None
    try:
        return parse_number(text, field)
    except ValueError:
        pass
    try:
        return float(text)  # also "nan", "inf", which the checks downstream name
    except ValueError:
        raise ProblemError(field, text, "expected a number or an expression like pi/2") \
            from None


def _integer(text: str | None, field: str, minimum: int | None = None) -> int | None:
    if text is None:
        return None
    try:
        value = int(text)
    except ValueError:
        raise ProblemError(field, text, "expected an integer") from None
    if minimum is not None and value < minimum:
        raise ProblemError(field, value, f"must be >= {minimum}")
    return value


def _choice(value: str | None, field: str, options: tuple[str, ...]) -> str | None:
    if value is not None and value not in options:
        raise ProblemError(field, value, f"must be one of {', '.join(options)}")
    return value


def _options(args: argparse.Namespace) -> PlannerOptions:
    """The options the flags ask for; :meth:`PlannerOptions.validate` checks the values."""
    changes: dict = {"inverse": args.inverse, "scheme": args.scheme,
                     "on_singular": args.on_singular}
    for name in ("optimize", "optimize_start", "refine"):
        if getattr(args, name, None) is not None:
            changes[name] = getattr(args, name)
    for name in ("tol", "gamma_dtheta", "tol_continuous", "rest_perturbation", "time_limit",
                 "flag_speed", "flag_grid"):
        x = _number(getattr(args, name, None), name)
        if x is not None:
            changes[name] = x
    for name in ("steps", "max_iterations", "steps_max", "restarts", "seed", "coarse_steps"):
        n = _integer(getattr(args, name, None), name)
        if n is not None:
            changes[name] = n
    if getattr(args, "memory_limit", None) is not None:
        changes["memory_limit"] = parse_bytes(args.memory_limit, "memory_limit")
    if "steps_max" not in changes and isinstance(changes.get("steps"), int):
        changes["steps_max"] = max(PlannerOptions.steps_max, changes["steps"])
    method = getattr(args, "optimize_method", None)
    if method is not None:
        changes["minimize"] = OptimizeOptions(method=method)
    method = getattr(args, "constraint_method", None)
    if method is not None:
        changes["enforce"] = EnforceOptions(method=method)
    return PlannerOptions(**changes).validate()


def problem_from_args(args: argparse.Namespace):
    """The system and the problem the arguments ask for.

    Raises:
        ModelError and subclasses: the model cannot be loaded.
        ProblemError: a value is out of range (named by its field).
        OptionFrameNotFound: a ``--clearance-frame`` frame the robot does not have.
    """
    system = load(args.model)
    goal = None
    if args.goal is not None:
        goal = [_number(g, f"goal[{i}]") for i, g in enumerate(args.goal)]
    T = _number(args.T, "T")
    if T is not None and not (math.isfinite(T) and T > 0):
        raise ProblemError("T", T, "the horizon must be a finite number > 0")
    harmonics = _integer(args.harmonics, "harmonics", 0)
    family = _choice(args.basis, "basis", BASES)
    normalized = False if args.raw_basis else None
    constraints: dict = {}
    if getattr(args, "obstacle", None):
        constraints["obstacles"] = [_obstacle(o, i) for i, o in enumerate(args.obstacle)]
    if getattr(args, "clearance_frame", None):
        constraints["clearance_frames"] = [
            (f, _number(r, f"clearance_frames[{i}].radius"))
            for i, (f, r) in enumerate(args.clearance_frame)]
    if getattr(args, "margin", None) is not None:
        constraints["margin"] = _number(args.margin, "margin")
    if getattr(args, "joint_limits", False):
        constraints["joint_limits"] = True
    if getattr(args, "effort_limits", False):
        constraints["effort_limits"] = True
    if getattr(args, "effort_max", None):
        constraints["effort_max"] = [_number(x, f"effort_max[{i}]")
                                     for i, x in enumerate(args.effort_max)]
    rest = _choice(getattr(args, "rest", None), "rest", REST)
    if rest is not None:
        constraints["rest"] = rest
    if getattr(args, "u_max", None):
        constraints["u_max"] = [_number(u, f"u_max[{i}]") for i, u in enumerate(args.u_max)]
    constraints["global_route"] = global_from_args(args, system)
    try:
        problem = Problem.from_system(system, goal=goal, T=T, harmonics=harmonics,
                                      family=family, normalized=normalized, **constraints)
    except FrameNotFound as exc:  # a frame of --clearance-frame (the only frames given here)
        if "clearance_frames" not in constraints:
            raise
        i = next(i for i, (f, _) in enumerate(args.clearance_frame) if f == exc.name)
        raise OptionFrameNotFound(exc.name, exc.frames, "--clearance-frame",
                                  args.clearance_frame[i], i + 1) from None
    return system, problem


def _obstacle(words: list[str], i: int):
    """An obstacle from ``--obstacle circle X Y R`` or ``--obstacle polygon x1 y1 ...``."""
    field = f"obstacle[{i}]"
    kind, values = words[0], [_number(w, field) for w in words[1:]]
    if kind == "circle":
        if len(values) != 3:
            raise ProblemError(field, words, "expected: circle X Y R")
        return Circle((values[0], values[1]), values[2])
    if kind == "polygon":
        if len(values) < 6 or len(values) % 2:
            raise ProblemError(field, words, "expected: polygon x1 y1 x2 y2 x3 y3 ... "
                                             "(at least 3 vertices)")
        return Polygon(tuple(zip(values[0::2], values[1::2], strict=True)))
    raise ProblemError(field, words, "the type must be circle or polygon")


# ---------------------------------------------------------------------- output
def _progress_line(rec: IterationRecord) -> str:
    return (f"iteration {rec.iteration:4d}  |e| = {rec.error:.3e}  step {rec.step:.3g}  "
            f"rollouts {rec.rollouts:5d}  {rec.time:8.2f} s")


def format_summary(result, model_name: str) -> str:
    """The summary printed after a plan (a :class:`~dcji_pin.planning.planner.PlanResult`)."""
    problem = result.problem
    names = problem.system.output_map.names
    goal = ", ".join(f"{n} = {v:.6g}" for n, v in zip(names, problem.goal, strict=True))
    reached = "reached" if result.success else "NOT reached"
    lines = [
        f"model        {model_name}",
        f"goal         {goal}",
        f"inverse      {result.options.inverse}, scheme {result.options.scheme}, "
        f"basis {problem.basis.family} (s = {problem.basis.s}"
        + (f", at rest: {problem.basis.rest}" if hasattr(problem.basis, "rest") else "")
        + f"), T = {problem.basis.T:g} s, "
        f"{result.steps} RK4 steps" + (f" (refined from {result.options.steps})"
                                       if result.steps != result.options.steps else ""),
        f"final error  {result.final_error:.3e} (tol {result.options.tol:.1e}): {reached}",
        f"continuous   {result.continuous_error:.3e} (tol_continuous "
        f"{result.options.tol_continuous:.1e}; the controls integrated by DOP853 at rtol "
        f"{result.certificate.rtol:.0e})",
        f"iterations   {result.iterations}",
        f"rollouts     {result.rollouts}",
        f"seconds      {result.seconds:.3f}",
    ]
    units = {"length": "m", "area_signed": "m²", "area_lobes": "m²"}
    if result.metrics:
        lines.append("metrics      " + ", ".join(
            f"{k} = {v:.6g}" + (f" {units[k]}" if k in units else "")
            for k, v in result.metrics.items()))
    for event in result.events:
        lines.append(f"event        {event}")
    for flag in result.flags:
        lines.append(f"flag         {flag}")
    for line in format_violations(result.limit_violations):
        lines.append(f"limits       {line}")
    path = result.strategy.get("path")
    if path in ("waypoint", "restart"):
        what = (f"a bent path through the {result.strategy['alternative']} "
                f"{', '.join(f'{v:.4g}' for v in result.strategy['waypoint'])}"
                if path == "waypoint" else
                f"the straight path from a moving start ({result.strategy['alternative']})")
        lines.append(f"strategy     {what} (the straight path failed: "
                     f"{result.strategy['attempts'][0]['failure']})")
    if strategy_line(result.strategy):
        lines.append(strategy_line(result.strategy))
    objective = (getattr(result, "stages", None) or {}).get("objective")
    if objective:
        start = ("λ0, the SQP without a plain plan" if path == "optimize_from_start"
                 else "the plan")
        grids = (f", {objective['grids'][0]['rollouts']} of them on the coarse grid of "
                 f"{objective['before_steps']} steps" if "grids" in objective else "")
        lines.append(f"objective    {objective['objective']} {objective['before']:.6g} at "
                     f"{start} -> {objective['after']:.6g} "
                     f"({objective['rollouts']} rollouts{grids})")
    lines.extend(_constraint_lines(result))
    if getattr(result, "dynamics", None):
        lines.append(f"dynamics     {summary_line(result.dynamics)}")
    cond = result.conditioning
    lines.append(f"conditioning min sigma of [A; S] = {cond['rows_sigma_min']:.3g} at t = "
                 f"{cond['rows_sigma_min_t']:.3g} s, max |G(q)u| = {cond['speed_max']:.3g} at "
                 f"t = {cond['speed_max_t']:.3g} s")
    return "\n".join(lines)


def _constraint_lines(result) -> list[str]:
    """The summary's lines on the state constraints: the minimum clearance, the worst
    joint-limit margin and input bound, on the accurate motion."""
    problem = result.problem
    if not getattr(problem, "has_state_constraints", False):
        return []
    entries = getattr(result, "constraints", None)
    if not isinstance(entries, list):
        entries = state_report(problem, result.trajectory, result.certificate.motion)
    lines = []
    for kind, label in (("clearance", "min clearance"), ("joint_limit", "joint limits"),
                        ("input_bound", "input bounds"), ("effort", "effort limits")):
        group = [e for e in entries if e["kind"] == kind]
        if not group:
            continue
        e = min(group, key=lambda x: x["slack"])
        ok = "ok" if e["slack"] >= 0 else "VIOLATED"
        lines.append(f"constraints  {label} {e['slack']:.4g} {e['unit']} ({e['name']}) at t = "
                     f"{e['t']:.4g} s: {ok}")
    return lines


def run(args: argparse.Namespace) -> int:
    """Run ``dcji-pin plan``; returns the exit code (bad input raises DcjiError → 2)."""
    system, problem = problem_from_args(args)
    options = _options(args)
    name = system.spec.name if system.spec is not None else Path(args.model).stem
    out = check_output_folder(args.out if args.out is not None else Path("results") / name)

    def progress(rec: IterationRecord) -> None:
        print(_progress_line(rec), file=sys.stderr, flush=True)

    check_bounds(problem, options, "--memory-limit", "--tol-continuous")  # before any allocation
    with folder_lock(out):  # a second writer of the folder is refused (FolderLocked)
        try:
            result = plan(problem, options, None if args.quiet else progress)
        except (PlanningError, NonholonomicSystemError) as exc:
            print(f"dcji-pin: planning failed: {one_line(exc)}; no result written",
                  file=sys.stderr)
            return EXIT_PLANNING_FAILED
        folder = save_plan(result, out, plots=not args.no_plots, svg=args.svg)
    print(format_summary(result, name))
    print(folder)
    return 0
