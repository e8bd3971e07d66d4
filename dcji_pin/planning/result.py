"""What a plan produced: :class:`PlanResult`, and its one schema, results.json's object.

:meth:`PlanResult.to_dict` is the object :func:`dcji_pin.display.result_plots.save_plan` writes;
:meth:`PlanResult.from_dict` rebuilds the result from it (what
:func:`dcji_pin.results.folder.load_result` returns).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ResultError
from ..fields import FieldReader
from ..motion.costs import objective_from_json, objective_to_json
from ..motion.limit_violations import LimitViolation
from ..robot.python_objects import code_record
from .certify import Certificate, GridCheck
from .options import PlannerOptions
from .problem import Problem, model_reference
from .schemes.base import IterationRecord

if TYPE_CHECKING:
    from ..motion.trajectory import Trajectory

__all__ = ["FORMAT", "FORMAT_VERSION", "PlanResult"]

FORMAT = "dcji-pin plan result"
"""The ``format`` field of a plan's results.json."""
FORMAT_VERSION = 3
"""Its ``format_version`` (2: the certified end point, λ in the history; 3: the state
constraints, their check on the accurate motion, the stages after the plain plan)."""


@dataclass
class PlanResult:
    """What a plan produced.

    Attributes:
        problem: the problem (holds the system).
        options: the planner options.
        lam: the final λ (s,).
        final_error: ‖K(λ) − y_d‖ at the end.
        iterations: iterations run.
        rollouts: rollouts run (each rollout: one integration of the system over [0, T]).
        seconds: wall time of the planning.
        history: one :class:`IterationRecord` per iteration.
        trajectory: the planned motion: the accurate (continuous) motion of λ sampled at the
            nodes of the final RK4 grid, with ċ = G(q)u at each.
        metrics: length, area_signed, area_lobes of the XY path of the accurate motion
            (when the robot has a planar base).
        events: notable events ("switched to the damped inverse at iteration 12", ...).
        certificate: how the end point was certified on the continuous system
            (:class:`~dcji_pin.planning.certify.Certificate`).
        conditioning: how hard the plan was: ``mobility_sigma_min`` (the smallest σ_min of
            the mobility matrix over the iterations), ``rows_sigma_min`` and its time
            ``rows_sigma_min_t`` [s] (the smallest σ_min of N(q) = [A; S] along the final
            motion: small near the system's singular set), ``speed_max`` and ``speed_max_t``
            (the largest ‖G(q)u‖ along the final motion).
        strategy: how the plan was found: ``path`` "straight" (the scheme on the straight
            output segment), "waypoint" (a bent path through a corner of the output box or
            a random waypoint: ``waypoint``, ``lam_waypoint``) or "restart" (the straight
            path from a seeded moving start), with ``alternative`` naming it and the failed
            ``attempts`` before it, or "optimize_from_start" (``optimize_start`` = "lam0":
            the optimum reached from λ0 without a plain plan); and ``lam0`` (the λ0 the
            scheme started from, after the start-at-rest rule).
        limit_violations: every URDF joint limit the motion crosses (on the final grid's
            nodes; :func:`dcji_pin.motion.limit_violations.limit_violations`), empty when none.
        constraints: the problem's state constraints checked on the accurate motion (its
            nodes and between them): one dict per constraint with its worst ``slack`` and
            when (:func:`dcji_pin.planning.state_constraints.report`); empty without constraints.
        stages: the records of the stages after the plain plan (:mod:`dcji_pin.planning.pipeline`):
            ``"constraints"`` (:func:`dcji_pin.planning.state_constraints.enforce`) and
            ``"objective"`` (:func:`dcji_pin.planning.optimize.minimize`: the cost ``before`` and
            ``after``), each present when its stage ran.
        dynamics: the torques along the motion when the model has actuators
            (:meth:`Dynamics.record <dcji_pin.dynamics.Dynamics.record>`), else empty.
    """

    problem: Problem
    options: PlannerOptions
    lam: np.ndarray
    final_error: float
    iterations: int
    rollouts: int
    seconds: float
    history: list[IterationRecord]
    trajectory: Trajectory
    metrics: dict[str, float] = field(default_factory=dict)
    events: list[str] = field(default_factory=list)
    certificate: Certificate | None = None
    conditioning: dict[str, float] = field(default_factory=dict)
    strategy: dict = field(default_factory=dict)
    limit_violations: list[LimitViolation] = field(default_factory=list)
    constraints: list[dict] = field(default_factory=list)
    stages: dict = field(default_factory=dict)
    dynamics: dict = field(default_factory=dict)

    @property
    def continuous_error(self) -> float:
        """‖k(q(T)) − y_d‖ of the controls on the continuous system [output units]."""
        return self.certificate.continuous_error

    @property
    def steps(self) -> int:
        """The RK4 step count of the final (certified) grid."""
        return self.certificate.steps

    @property
    def flags(self) -> list[str]:
        """Why a robot may not follow this successful plan, one sentence each (empty when
        nothing is extreme, or the plan failed): its peak coordinate speed
        (``conditioning["speed_max"]``) above ``options.flag_speed``, or its final grid at
        ``options.flag_grid`` · ``options.steps`` steps or more."""
        if not self.success:
            return []
        out, opt = [], self.options
        speed = self.conditioning.get("speed_max", math.nan)
        if opt.flag_speed is not None and speed > opt.flag_speed:
            out.append(f"peak coordinate speed {speed:.4g} at t = "
                       f"{self.conditioning.get('speed_max_t', math.nan):.4g} s exceeds "
                       f"flag_speed = {opt.flag_speed:g} (m/s and rad/s): a robot may not "
                       f"follow it; bound the inputs with u_max to forbid it")
        if opt.flag_grid is not None and self.steps >= opt.flag_grid * opt.steps:
            out.append(f"the certification needed a grid of {self.steps} RK4 steps, at least "
                       f"flag_grid = {opt.flag_grid:g} x steps = {opt.steps}: the motion nears "
                       f"a singular configuration or turns fast")
        return out

    def to_dict(self, model: str | None = None) -> dict:
        """The plan as results.json records it (numpy arrays included; see
        :func:`dcji_pin.display.result_plots.save_plan`, which writes it, and
        :func:`dcji_pin.results.folder.load_result`, which reads it back).

        Args:
            model: what to record as ``model`` (default: :func:`model_reference` of the
                problem's model file, or "" when it has none).
        """
        problem = self.problem
        system = problem.system
        if model is None:
            model = model_reference(problem.model) if problem.model else ""
        c_names = list(system.robot.coordinate_names)
        spec = system.spec
        code = code_record(spec)
        from .._version import __version__

        out = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "dcji_pin_version": __version__,
            "model": model,
            "model_name": spec.name if spec is not None else "",
            "model_file": str(Path(problem.model).resolve()) if problem.model else "",
            "output": list(system.output_map.names),
            "goal": problem.goal,
            "inverse": self.options.inverse,
            "scheme": self.options.scheme,
            "success": self.success,
            "final_error": self.final_error,
            "tol": self.options.tol,
            "continuous_error": self.continuous_error,
            "tol_continuous": self.options.tol_continuous,
            "steps": self.steps,
            "iterations": self.iterations,
            "rollouts": self.rollouts,
            "seconds": self.seconds,
            "metrics": dict(self.metrics),
            "lam": self.lam,
            "lam0": problem.lam0,
            "coordinates": c_names,
            "q0": dict(zip(c_names, problem.c0.tolist(), strict=True)),
            "inputs": list(system.input_labels),
            "T": problem.basis.T,
            "basis": problem.basis.describe(),
            "options": {**self.options.to_dict(),   # a cost by name
                        "optimize": objective_to_json(self.options.optimize)},
            "events": list(self.events),
            "certification": self.certificate.to_dict(),
            "conditioning": dict(self.conditioning),
            "flags": self.flags,
            "strategy": dict(self.strategy),
            "limit_violations": [v.as_dict() for v in self.limit_violations],
            **({"python_code": code} if code else {}),   # the model file's Python objects
            "obstacles": [o.to_dict() for o in problem.obstacles],
            "clearance_frames": [f.to_dict() for f in problem.clearance_frames],
            "margin": problem.margin,
            "joint_limits": problem.joint_limits,
            "u_max": None if problem.u_max is None else problem.u_max.tolist(),
            "effort_limits": problem.effort_limits,
            "effort_max": None if problem.effort_max is None else problem.effort_max.tolist(),
            "constraints": [dict(c) for c in self.constraints],
            "stages": dict(self.stages),
            "history": [asdict(h) for h in self.history],
            "trajectory": "trajectory.csv",
        }
        if self.dynamics:
            out["dynamics"] = dict(self.dynamics)
        return out

    @property
    def success(self) -> bool:
        """True when the discrete and the continuous errors are within their tolerances."""
        return bool(np.isfinite(self.final_error) and self.final_error < self.options.tol
                    and self.certificate is not None
                    and self.certificate.continuous_error <= self.options.tol_continuous
                    and np.all(np.isfinite(self.lam)))

    @property
    def errors(self) -> np.ndarray:
        """‖e‖ per iteration."""
        return np.array([h.error for h in self.history])

    @classmethod
    def from_dict(cls, data: dict, trajectory: Trajectory, system=None, *, path: str | Path,
                  folder: str | Path | None = None) -> PlanResult:
        """The plan that :meth:`to_dict` recorded as ``data``, rebuilt.

        The problem is rebuilt on the recorded model (or on ``system``): its goal, T, basis,
        q0 and λ0 are the saved ones, so that planning it with ``options`` repeats the plan.
        ``certificate.motion`` is None (the accurate motion is not saved; ``trajectory`` holds
        its samples), and ``success`` is checked against the saved errors.

        Args:
            data: results.json's object.
            trajectory: the plan's motion (trajectory.csv).
            system: the system to plan on (default: :func:`dcji_pin.load` of ``data["model"]``,
                a bundled name or a path, relative paths first tried against ``folder``).
            path: the file ``data`` came from (for the errors; a result folder's
                :data:`~dcji_pin.results.reader.RESULTS_FILE`).
            folder: the result folder (to find a model file saved beside it).

        Raises:
            ResultError: a field is missing or of the wrong type or size, the saved values
                disagree with each other, or the model's coordinates or basis differ from
                the saved ones.
            ModelError and subclasses: the model cannot be loaded.
            ProblemError: a saved value is out of range for the model.
        """
        rd = FieldReader(path, lambda key, reason: ResultError(path, f"'{key}' {reason}"))
        model = rd.typed(data, "", "model", str, required=True)
        if not model:
            raise rd.fail("model", "must be a non-empty string")
        output = rd.strings(data, "", "output")
        goal = rd.vector(data, "", "goal", len(output))
        lam = rd.vector(data, "", "lam")
        lam0 = rd.vector(data, "", "lam0", lam.size)
        coordinates = rd.strings(data, "", "coordinates")
        q0 = rd.typed(data, "", "q0", dict, required=True)
        if list(q0) != coordinates:
            raise rd.fail("q0", "must map each of 'coordinates' to a finite number, in order")
        c0 = np.array([rd.number(q0, "q0", name) for name in coordinates])
        basis = rd.typed(data, "", "basis", dict, required=True)
        if basis.get("s") != lam.size:
            raise rd.fail("basis", f"has s = {basis.get('s')!r}, but 'lam' has {lam.size} values")
        size = basis.get("harmonics", basis.get("degree"))
        if not isinstance(size, int) or isinstance(size, bool):
            raise rd.fail("basis", "needs an integer 'harmonics' (trig) or 'degree' (legendre)")
        metrics = rd.typed(data, "", "metrics", dict, required=True)
        metrics = {k: rd.number(metrics, "metrics", k) for k in metrics}
        events = rd.strings(data, "", "events")
        inputs = rd.strings(data, "", "inputs")
        if list(trajectory.coordinate_names) != coordinates or trajectory.u.shape[1] != len(inputs):
            raise rd.fail("trajectory", f"columns {', '.join(trajectory.header)} do not match "
                                        f"results.json (coordinates {', '.join(coordinates)}; "
                                        f"{len(inputs)} inputs)")
        history = [_record(rd, h, i) for i, h in enumerate(rd.typed(data, "", "history", list,
                                                                   required=True))]
        certificate = _certificate(rd, rd.typed(data, "", "certification", dict, required=True))
        for name, value in (("continuous_error", certificate.continuous_error),
                            ("steps", certificate.steps)):
            saved = rd.number(data, "", name, required=True, finite=False)
            if not (saved == value or (math.isnan(saved) and math.isnan(value))):
                raise rd.fail(name, f"is {saved!r}, but certification.{name} is {value!r}")
        options = rd.typed(data, "", "options", dict, required=True)
        if "optimize" in options:   # a user's cost comes back as a SavedCost, by name
            options = {**options, "optimize": objective_from_json(options["optimize"])}
        options = PlannerOptions.from_dict(options).validate()
        conditioning = rd.typed(data, "", "conditioning", dict, {})
        violations = []
        for i, v in enumerate(rd.typed(data, "", "limit_violations", list, [])):
            try:
                violations.append(LimitViolation(**v))
            except TypeError:  # not a table, or not the fields of a LimitViolation
                raise rd.fail(f"limit_violations[{i}]", f"expected a table of the fields of "
                                                        f"a joint-limit violation, got {v!r:.80}"
                              ) from None

        if system is None:
            from ..robot.system import load

            given = Path(model)
            local = Path(folder) / given if folder is not None else None
            system = load(str(local) if local is not None and not given.is_absolute()
                          and local.is_file() else model)
        names = list(system.robot.coordinate_names)
        if names != coordinates:
            raise ResultError(path, f"the model's coordinates ({', '.join(names)}) differ from "
                                    f"the saved ones ({', '.join(coordinates)})")
        u_max = rd.typed(data, "", "u_max", (list, type(None)))
        if u_max is not None:   # JSON null is an unbounded input (inf)
            bounds = dict(enumerate(u_max))
            u_max = [math.inf if v is None else rd.number(bounds, "u_max", i)
                     for i, v in bounds.items()]
        problem = Problem.from_system(system, goal=goal, T=rd.number(data, "", "T", required=True),
                                      harmonics=size, family=basis.get("family"),
                                      normalized=basis.get("normalized"), c0=c0, lam0=lam0,
                                      obstacles=rd.typed(data, "", "obstacles", list),
                                      clearance_frames=rd.typed(data, "", "clearance_frames",
                                                                list),
                                      margin=rd.number(data, "", "margin"),
                                      joint_limits=rd.typed(data, "", "joint_limits", bool),
                                      u_max=u_max, rest=basis.get("rest", "none"),
                                      effort_limits=rd.typed(data, "", "effort_limits", bool,
                                                             False),
                                      effort_max=_bounds(rd, data, "effort_max"))
        rebuilt = problem.basis.describe()
        if any(rebuilt.get(k) != basis.get(k) for k in ("family", "m", "k", "s")):
            raise ResultError(path, f"the saved basis {basis} does not fit the model "
                                    f"(rebuilt: {rebuilt})")
        result = cls(problem, options, lam,
                     rd.number(data, "", "final_error", required=True, finite=False),
                     rd.typed(data, "", "iterations", int, required=True),
                     rd.typed(data, "", "rollouts", int, required=True),
                     rd.number(data, "", "seconds", required=True), history, trajectory,
                     metrics, events, certificate,
                     {k: rd.number(conditioning, "conditioning", k, finite=False)
                      for k in conditioning},
                     dict(rd.typed(data, "", "strategy", dict, {})), violations,
                     list(rd.typed(data, "", "constraints", list, [])),
                     dict(rd.typed(data, "", "stages", dict, {})),
                     dict(rd.typed(data, "", "dynamics", dict, {})))
        success = rd.typed(data, "", "success", bool, required=True)
        if success != result.success:
            raise rd.fail("success", f"is {success}, but the saved errors say {result.success}")
        return result


def _record(rd: FieldReader, h, i: int) -> IterationRecord:
    """history[i] as an :class:`~dcji_pin.planning.schemes.base.IterationRecord`."""
    key = f"history[{i}]"
    if not isinstance(h, dict):
        raise rd.fail(key, "must be an object")
    return IterationRecord(rd.typed(h, key, "iteration", int, required=True),
                           rd.number(h, key, "error", required=True, finite=False),
                           rd.vector(h, key, "lam"),
                           rd.number(h, key, "time", required=True, finite=False),
                           rd.typed(h, key, "rollouts", int, required=True),
                           rd.number(h, key, "step", float("nan"), finite=False),
                           rd.number(h, key, "sigma_min", float("nan"), finite=False),
                           rd.number(h, key, "speed_max", float("nan"), finite=False),
                           rd.typed(h, key, "steps", int, required=True))


def _certificate(rd: FieldReader, c: dict) -> Certificate:
    """The certification record as a :class:`~dcji_pin.planning.certify.Certificate` (no motion)."""
    key = "certification"
    grids = []
    for i, g in enumerate(rd.typed(c, key, "grids", list, required=True)):
        where = f"{key}.grids[{i}]"
        if not isinstance(g, dict):
            raise rd.fail(where, "must be an object")
        grids.append(GridCheck(rd.typed(g, where, "steps", int, required=True),
                               rd.number(g, where, "discrete_error", required=True, finite=False),
                               rd.number(g, where, "continuous_error", required=True,
                                         finite=False),
                               rd.typed(g, where, "evaluations", int, required=True)))
    return Certificate(rd.number(c, key, "continuous_error", required=True, finite=False),
                       rd.number(c, key, "tol", required=True),
                       rd.typed(c, key, "steps", int, required=True), tuple(grids), None,
                       rd.typed(c, key, "integrator", str, "DOP853"),
                       rd.number(c, key, "rtol", float("nan"), finite=False),
                       rd.number(c, key, "atol", float("nan"), finite=False))


def _bounds(rd: FieldReader, data: dict, key: str) -> list[float] | None:
    """A list of bounds (JSON null: inf, no bound), or None when absent or null."""
    raw = rd.typed(data, "", key, (list, type(None)))
    if raw is None:
        return None
    values = dict(enumerate(raw))
    return [math.inf if v is None else rd.number(values, key, i) for i, v in values.items()]
