"""The groups of :class:`~dcji_pin.planning.options.PlannerOptions` (frozen dataclasses, each
validated by itself)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ProblemError
from ..motion.costs import RunningCost
from ..motion.kernel import KERNELS
from ..motion.rollout import DEFAULT_STEPS
from .checks import choice, integers, nonnegative, positive
from .inverses import make_inverse

__all__ = ["OBJECTIVES", "OPTIMIZE_STARTS", "REFINE", "SCHEMES", "CertificationOptions",
           "ContinuationOptions", "LimitOptions", "OptimizationOptions", "RecoveryOptions"]

SCHEMES = ("homotopy", "flow", "euler")
"""The continuation schemes (:mod:`dcji_pin.planning.schemes`)."""
REFINE = ("auto", "newton", "replan")
"""How the certification finds λ on a refined grid (:mod:`dcji_pin.planning.certify`)."""
OBJECTIVES = ("energy", "torque")
"""The running costs ``optimize`` may name (:mod:`dcji_pin.motion.costs`,
:mod:`dcji_pin.motion.torque_cost`)."""
OPTIMIZE_STARTS = ("plan", "lam0")
"""Where ``PlannerOptions.optimize_start`` starts the optimisation."""


@dataclass(frozen=True)
class ContinuationOptions:
    """The inverse and the continuation scheme that drive K(λ) to y_d on the RK4 grid.

    Attributes:
        inverse: "dc" (DCJI, eq. 40), "mp" (Moore–Penrose) or "damped" (DC metric, damping μ).
        scheme: "homotopy" (default), "flow" or "euler" (:mod:`dcji_pin.planning.schemes`).
        tol: stop when ‖e‖ = ‖K(λ) − y_d‖ < tol [output units].
        steps: RK4 steps of every rollout.
        gamma_dtheta: Euler's step γΔθ.
        max_iterations: iteration limit (Euler/Newton iterations, homotopy steps, flow
            right-hand-side evaluations).
        damping: μ of the damped inverse (and of the fallback on singularities).
        singular_rtol: the mobility matrix counts as singular when σ_min ≤ singular_rtol · σ_max.
        on_singular: "raise" (SingularJacobian) or "damp" (switch to the damped inverse).
        divergence_factor: Diverged when ‖e‖ > divergence_factor · max(‖e0‖, 1).
        switch_error: ``flow``: integrate in θ until ‖e‖ ≤ switch_error, then Newton.
        flow_rtol: ``flow``: relative tolerance of solve_ivp.
        ds0: ``homotopy``: the first (RK4) step in s.
        ds_min: ``homotopy``: smallest step before giving up (Diverged).
        ds_max: ``homotopy``: largest step.
        corrector_tol: ``homotopy``: accept a step when the predicted point's residual
            ‖K(λ_p) − y(s)‖ ≤ corrector_tol · ‖e0‖; the step size is controlled on it.
        order: ``homotopy``: highest Adams order, 1 to 6 (the defaults' reasons: docs,
            "Design").
        pece: ``homotopy``: evaluate dλ/ds again at every corrected point (two rollouts a
            step); off by default.
        stiff_condition: ``homotopy``: with an inverse that uses R (DC, damped), when the
            condition number of R(λ0) exceeds it, the homotopy takes linearly implicit steps
            with ∂f/∂λ on R's stiff subspace (:mod:`dcji_pin.planning.schemes.stiff`) instead
            of the explicit Adams steps; inf turns it off.
        stall_window: Euler and Newton iterations: :class:`~dcji_pin.errors.Stalled` when
            ‖e‖ has not dropped by 1 % over this many iterations.
        rest_perturbation: the start-at-rest rule: when the mobility matrix at λ0 is
            singular, start from λ0 + rest_perturbation · ξ, ξ ~ N(0, I_s) seeded by
            ``seed`` (:meth:`~dcji_pin.planning.schemes.base.Continuation.start`); 0 turns it
            off.
    """

    inverse: str = "dc"
    scheme: str = "homotopy"
    tol: float = 1e-9
    steps: int = DEFAULT_STEPS
    gamma_dtheta: float = 0.1
    max_iterations: int = 2000
    damping: float = 1e-3
    singular_rtol: float = 1e-12
    on_singular: str = "raise"
    divergence_factor: float = 1e3
    switch_error: float = 1e-7
    flow_rtol: float = 1e-10
    ds0: float = 1.0 / 30.0
    ds_min: float = 1e-4
    ds_max: float = 1.0 / 30.0
    corrector_tol: float = 1e-2
    order: int = 3
    pece: bool = False
    stiff_condition: float = 1e4
    stall_window: int = 50
    rest_perturbation: float = 0.1

    def validate(self) -> ContinuationOptions:
        """Check every field; raises ProblemError naming the field."""
        choice(self, "scheme", SCHEMES)
        if self.on_singular not in ("raise", "damp"):
            raise ProblemError("on_singular", self.on_singular, "must be 'raise' or 'damp'")
        positive(self, ("tol", "gamma_dtheta", "divergence_factor", "switch_error",
                         "flow_rtol", "ds0", "ds_min", "ds_max", "corrector_tol"))
        integers(self, (("stall_window", 1),))
        nonnegative(self, ("rest_perturbation", "damping"))
        if not (isinstance(self.singular_rtol, (int, float))
                and math.isfinite(self.singular_rtol) and 0 <= self.singular_rtol < 1):
            raise ProblemError("singular_rtol", self.singular_rtol,
                               "must be a finite number, 0 <= singular_rtol < 1")
        if not (isinstance(self.steps, (int, np.integer)) and self.steps >= 1):
            raise ProblemError("steps", self.steps, "must be an integer >= 1")
        if not (isinstance(self.order, (int, np.integer)) and 1 <= self.order <= 6):
            raise ProblemError("order", self.order, "must be an integer from 1 to 6")
        if not (isinstance(self.stiff_condition, (int, float)) and not isinstance(
                self.stiff_condition, bool) and self.stiff_condition >= 1):
            raise ProblemError("stiff_condition", self.stiff_condition,
                               "must be a number >= 1 (inf turns the stiff steps off)")
        if not (isinstance(self.max_iterations, (int, np.integer)) and self.max_iterations >= 1):
            raise ProblemError("max_iterations", self.max_iterations, "must be an integer >= 1")
        make_inverse(self.inverse, self.damping)
        return self


@dataclass(frozen=True)
class CertificationOptions:
    """The certified end point (:mod:`dcji_pin.planning.certify`): the returned controls,
    integrated on the continuous system, land within ``tol_continuous`` of y_d.

    Attributes:
        tol_continuous: the certified end point: the returned controls, integrated on the
            continuous system by an independent accurate integrator
            (:func:`dcji_pin.motion.continuous.integrate`), land within tol_continuous of y_d
            [output units]; the RK4 grid is refined until they do.
        steps_max: the finest RK4 grid the refinement may use (at least ``steps``); beyond
            it the plan fails with :class:`~dcji_pin.errors.IntegrationError`.
        refine: how a refined grid's λ is found: "newton" (Newton steps of the same inverse
            from the current λ, a few rollouts), "replan" (the whole scheme again from λ0
            on the refined grid: the flow's limit on that grid) or "auto" (a replan when the
            continuous error exceeds replan_error · ‖e0‖, else Newton). Newton falls back
            to a replan when its steps fail.
        replan_error: ``refine = "auto"``: the continuous error, relative to ‖e0‖, above
            which the grid counts as far off and the plan is made again on a finer one.
        replan_error_mp: the same for the Moore–Penrose inverse (its flow limit moves with
            the grid by about the Newton correction itself, the DC limit much further).
        continuous_rtol: the relative tolerance of the independent integrator (its absolute
            tolerance is continuous_rtol / 10).
    """

    tol_continuous: float = 1e-6
    steps_max: int = 6400
    refine: str = "auto"
    replan_error: float = 1e-5
    replan_error_mp: float = 1e-4
    continuous_rtol: float = 1e-11

    def validate(self) -> CertificationOptions:
        """Check every field; raises ProblemError naming the field."""
        choice(self, "refine", REFINE)
        positive(self, ("tol_continuous", "continuous_rtol", "replan_error",
                         "replan_error_mp"))
        if not (isinstance(self.steps_max, (int, np.integer)) and self.steps_max >= 1):
            raise ProblemError("steps_max", self.steps_max, "must be an integer >= 1")
        return self


@dataclass(frozen=True)
class RecoveryOptions:
    """The alternatives to the straight path when the scheme fails on it
    (:func:`dcji_pin.planning.recovery.alternatives`).

    Attributes:
        restarts: how many bent paths the planner tries when the scheme fails on the
            straight one: bent paths through a waypoint in the output space (corners of
            the box from K(λ0) to y_d, seeded random points) and other starts.
        restart_perturbation: δ of a restart from another start, λ0 + δ ξ (seeded by
            ``seed``, :func:`dcji_pin.planning.planner.moving_start`).
        seed: the seed of the start-at-rest rule, of the waypoints and of the other starts
            (reproducible).
        attempt_work: the work one alternative to the straight path may use, in rollouts of
            ``steps`` RK4 steps (a rollout on a grid of N steps counts N / steps); an
            alternative that needs more fails with RolloutBudget and the next one is tried.
    """

    restarts: int = 8
    restart_perturbation: float = 0.3
    seed: int = 0
    attempt_work: float = 600.0

    def validate(self) -> RecoveryOptions:
        """Check every field; raises ProblemError naming the field."""
        positive(self, ("attempt_work",))
        integers(self, (("restarts", 0), ("seed", 0)))
        nonnegative(self, ("restart_perturbation",))
        return self


@dataclass(frozen=True)
class OptimizationOptions:
    """The running cost lowered among the λ with K(λ) = y_d after the plan
    (:mod:`dcji_pin.planning.pipeline`; the SQP's own options are ``PlannerOptions.minimize``).

    Attributes:
        optimize: None; the name of one of :data:`OBJECTIVES` ("energy": E = ∫ uᵀ F(q) u dt),
            or a :class:`~dcji_pin.motion.costs.RunningCost` object (results.json records it
            by name, :func:`~dcji_pin.motion.costs.objective_to_json`).
        optimize_start: where the optimisation starts (:data:`OPTIMIZE_STARTS`): "plan",
            from the plan of the inverse (``stages["objective"]`` has the plan's cost before
            and the optimum's after); "lam0", from λ0 itself by the merit SQP
            (:func:`dcji_pin.planning.pipeline.optimize_from_start`, within ``attempt_work``;
            after a typed failure the "plan" way, an event says so).
        coarse_steps: with ``optimize`` and no state constraints: the RK4 steps of the
            coarse grid on which the optimisation starts
            (:func:`dcji_pin.planning.pipeline.optimize_on_grids`). None (default):
            ⌈steps / 4⌉, at least twice the basis functions per input, even
            (:func:`dcji_pin.planning.pipeline.coarse_steps`); 0: everything on ``steps``.
    """

    optimize: str | RunningCost | None = None
    optimize_start: str = "plan"
    coarse_steps: int | None = None

    def validate(self) -> OptimizationOptions:
        """Check every field; raises ProblemError naming the field."""
        if not (self.optimize is None or isinstance(self.optimize, RunningCost)
                or (isinstance(self.optimize, str) and self.optimize in OBJECTIVES)):
            raise ProblemError("optimize", self.optimize,
                               f"must be None, one of {', '.join(OBJECTIVES)} or a "
                               f"dcji_pin.motion.costs.RunningCost")
        choice(self, "optimize_start", OPTIMIZE_STARTS)
        n = self.coarse_steps
        if n is not None and (isinstance(n, bool)
                              or not (isinstance(n, (int, np.integer)) and n >= 0)):
            raise ProblemError("coarse_steps", self.coarse_steps,
                               "must be None (the default grid) or an integer >= 0 (0: none)")
        return self


@dataclass(frozen=True)
class LimitOptions:
    """What the plan may spend (rollouts, memory, time), which rollout runs, and when a
    successful plan is flagged.

    Attributes:
        max_rollouts: the plan's budget of rollouts, over every path, grid and replan, as
            work: a rollout on a grid of N > ``steps`` steps counts N / ``steps``, one on a
            coarser grid counts 1; beyond it the plan stops with
            :class:`~dcji_pin.errors.RolloutBudget` (deterministic, unlike a time limit).
        kernel: which rollout runs (:mod:`dcji_pin.motion.kernel`): "auto" (the compiled
            kernel when it can run the system, else the Python path;
            ``DCJI_PIN_KERNEL=python`` picks Python), "compiled" (an error when it cannot)
            or "python" (the reference path).
        memory_limit: the most memory the plan may need [bytes], estimated from its sizes
            before anything is allocated (:mod:`dcji_pin.motion.resources`); above it
            :class:`~dcji_pin.errors.MemoryLimit`. None (default): half of the machine's
            available memory.
        time_limit: the most wall-clock seconds the plan may run
            (:class:`~dcji_pin.errors.TimeLimit`). None (default): no limit.
        flag_speed: a successful plan whose peak coordinate speed max ‖G(q)u‖ on the
            accurate motion exceeds it [m/s and rad/s together] is flagged
            (``PlanResult.flags``). None or inf: never flagged.
        flag_grid: a successful plan whose final RK4 grid has at least flag_grid · steps
            steps is flagged likewise.
    """

    max_rollouts: int = 3000
    kernel: str = "auto"
    memory_limit: float | None = None
    time_limit: float | None = None
    flag_speed: float | None = 100.0
    flag_grid: float | None = 32.0

    def validate(self) -> LimitOptions:
        """Check every field; raises ProblemError naming the field."""
        choice(self, "kernel", KERNELS)
        integers(self, (("max_rollouts", 1),))
        for name in ("memory_limit", "time_limit"):
            x = getattr(self, name)
            if x is not None and (isinstance(x, bool) or not isinstance(x, (int, float))
                                  or not x > 0 or math.isnan(x)):
                raise ProblemError(name, x, "must be None (the default) or a number > 0")
        for name in ("flag_speed", "flag_grid"):
            x = getattr(self, name)
            if x is not None and (isinstance(x, bool) or not isinstance(x, (int, float))
                                  or not x > 0):
                raise ProblemError(name, x, "must be a number > 0 (None or inf: never flag)")
        return self
