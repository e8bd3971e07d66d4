"""What a plan produced: :class:`PlanResult`, and its one schema, results.json's object.

:meth:`PlanResult.to_dict` is the object :func:`dcji_pin.results.save_plan` writes;
:meth:`PlanResult.from_dict` rebuilds the result from it (what
:func:`dcji_pin.results.load_result` returns).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .certify import Certificate
from .limits import LimitViolation
from .options import PlannerOptions
from .problem import Problem, model_reference
from .schemes import IterationRecord
from .trajectory import Trajectory

__all__ = ["FORMAT", "FORMAT_VERSION", "PlanResult"]

FORMAT = "dcji-pin plan result"
"""The ``format`` field of a plan's results.json."""
FORMAT_VERSION = 2
"""Its ``format_version`` (2: the certified end point, λ in the history)."""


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
            (:class:`~dcji_pin.certify.Certificate`).
        conditioning: how hard the plan was: ``mobility_sigma_min`` (the smallest σ_min of
            the mobility matrix over the iterations), ``rows_sigma_min`` and its time
            ``rows_sigma_min_t`` [s] (the smallest σ_min of N(q) = [A; S] along the final
            motion: small near the system's singular set), ``speed_max`` and ``speed_max_t``
            (the largest ‖G(q)u‖ along the final motion).
        strategy: how the plan was found: ``path`` "straight" (the scheme on the straight
            output segment) or "waypoint" (a bent path, after the straight one failed:
            ``waypoint``, ``lam_waypoint``, and the failed ``attempts``), and ``lam0`` (the
            λ0 the scheme started from, after the start-at-rest rule).
        limit_violations: every URDF joint limit the motion crosses (on the final grid's
            nodes; :func:`dcji_pin.limits.limit_violations`), empty when none.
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

    @property
    def continuous_error(self) -> float:
        """‖k(q(T)) − y_d‖ of the controls on the continuous system [output units]."""
        return self.certificate.continuous_error

    @property
    def steps(self) -> int:
        """The RK4 step count of the final (certified) grid."""
        return self.certificate.steps

    def to_dict(self, model: str | None = None) -> dict:
        """The plan as results.json records it (numpy arrays included; see
        :func:`dcji_pin.results.save_plan`, which writes it, and
        :func:`dcji_pin.results.load_result`, which reads it back).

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
        from . import __version__

        return {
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
            "options": asdict(self.options),
            "events": list(self.events),
            "certification": self.certificate.to_dict(),
            "conditioning": dict(self.conditioning),
            "strategy": dict(self.strategy),
            "limit_violations": [v.as_dict() for v in self.limit_violations],
            "history": [asdict(h) for h in self.history],
            "trajectory": "trajectory.csv",
        }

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
