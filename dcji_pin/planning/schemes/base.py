"""What every continuation scheme shares: the iteration record, the run's state and the
:class:`Scheme` contract."""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ...errors import (
    Diverged,
    IterationLimit,
    PlanBudget,
    RolloutBudget,
    SingularJacobian,
    SingularMatrixError,
    Stalled,
    TimeLimit,
)
from ...motion.deadline import Deadline
from ...motion.rollout import Endogenous, Rollout
from ..inverses import Damped, JacobianInverse, make_inverse
from .values import Iterate, Leg

if TYPE_CHECKING:
    from ..options import PlannerOptions
    from ..problem import Problem

__all__ = ["STEP_MAX", "Continuation", "IterationRecord", "ProgressFn", "Scheme"]

STEP_MAX = 1e8
"""A step ‖Δλ‖ beyond STEP_MAX · max(‖λ‖, ‖λ0‖, 1) is divergence (:meth:`Continuation.step`)."""


@dataclass
class IterationRecord:
    """One iteration of a planner.

    Attributes:
        iteration: its index (0 = λ0).
        error: ‖e‖ = ‖K(λ) − y_d‖ at ``lam``.
        lam: λ (s,) (for ``homotopy``: the predicted point of the step; its distance to the
            goal follows the segment, ‖e‖ ≈ (1 − s) ‖e0‖).
        time: seconds since the start.
        rollouts: rollouts run so far.
        step: the step taken to get here (γΔθ, Δs, or 1 for Newton).
        sigma_min: σ_min of the mobility matrix at this λ (J Jᵀ for Moore–Penrose,
            D = J R⁻¹ Jᵀ for the DC inverses; nan when not computed).
        speed_max: max over the rollout's stages of ‖G(q)u‖ (the coordinates' velocity norm,
            m/s and rad/s together) at this λ (nan when not computed).
        steps: the RK4 step count of the grid this iteration ran on.
    """

    iteration: int
    error: float
    lam: np.ndarray
    time: float
    rollouts: int
    step: float = float("nan")
    sigma_min: float = float("nan")
    speed_max: float = float("nan")
    steps: int = 0


ProgressFn = Callable[[IterationRecord], None]
"""A callback that sees each iteration as it is made."""


class Continuation:
    """The planner's run state: the rollout, the inverse, the history, the rollout count and
    the checks, owned by the planner and changed only by these methods.

    A scheme (:class:`~dcji_pin.planning.schemes.base.Scheme`) runs on it along a
    :class:`~dcji_pin.planning.schemes.values.Leg` and returns an
    :class:`~dcji_pin.planning.schemes.values.Iterate`. :meth:`use_grid` swaps the rollout for
    one on another RK4 grid (the certification's refinement); the rollout count runs on over
    the swap.

    Attributes:
        plan_leg: the problem's leg (y_d, λ0).
        lam0_used: the λ0 the last :meth:`start` began at (after the start-at-rest rule), or
            the one :meth:`keep_start` recorded.
        budget: None, or (the :attr:`work` at the start of an alternative, its share
            ``attempt_work``) inside :meth:`within`: :meth:`evaluate` raises RolloutBudget once
            the alternative's work reaches its share.
    """

    def __init__(self, problem: Problem, options: PlannerOptions, progress: ProgressFn | None):
        self.problem = problem
        self.options = options
        self.rollout = Rollout(problem.system, problem.basis, problem.c0, options.steps,
                               options.kernel)
        self._rollouts_before = 0
        self._work_before = 0.0
        self.inverse: JacobianInverse = make_inverse(options.inverse, options.damping)
        self.progress = progress
        self.history: list[IterationRecord] = []
        self.events: list[str] = []
        self.t0 = time.perf_counter()
        self.deadline = Deadline(options.time_limit, self.t0)
        self.e0_norm = float("nan")
        self.plan_leg = Leg.of(problem)
        self.lam0_used = problem.lam0  # after the start-at-rest rule, if it applied
        self.y0 = np.full(problem.system.r, np.nan)  # K(λ0), once start() ran
        self._best = (math.inf, 0)  # (‖e‖, iteration) of the last drop by 1 %
        self.budget: tuple[float, float] | None = None  # (work at its start, its share)

    @property
    def rollouts(self) -> int:
        """Rollouts run so far, over every grid used."""
        return self._rollouts_before + self.rollout.count

    @property
    def work(self) -> float:
        """Rollouts run so far, each weighted by its grid's step count relative to
        ``options.steps`` (a rollout on 400 steps counts 4 when ``steps`` = 100): their cost."""
        return self._work_before + self.rollout.count * self.rollout.steps / self.options.steps

    @property
    def last_iteration(self) -> int:
        """The index of the last iteration recorded (0 when none is)."""
        return self.history[-1].iteration if self.history else 0

    @property
    def next_iteration(self) -> int:
        """The index the next recorded iteration takes: one past the last (0 when none is)."""
        return self.history[-1].iteration + 1 if self.history else 0

    @property
    def last_error(self) -> float:
        """‖e‖ of the last iteration recorded (nan when none is)."""
        return self.history[-1].error if self.history else float("nan")

    def keep_start(self, lam0_used: np.ndarray | None) -> None:
        """Record ``lam0_used`` as the plan's start (the first leg's, after a bent path);
        None keeps the one recorded."""
        if lam0_used is not None:
            self.lam0_used = lam0_used

    @contextmanager
    def within(self, work: float) -> Iterator[None]:
        """Inside the block the rollouts may add up to ``work`` (:attr:`work` units) before
        :meth:`charge` raises RolloutBudget: an alternative's share."""
        self.budget = (self.work, work)
        try:
            yield
        finally:
            self.budget = None

    def restart(self, steps: int) -> None:
        """Start again with the options' inverse (not the damped fallback) on ``steps``."""
        self.inverse = make_inverse(self.options.inverse, self.options.damping)
        self.use_grid(steps)

    def use_grid(self, steps: int) -> None:
        """Continue on a rollout of ``steps`` RK4 steps."""
        self._work_before = self.work
        self._rollouts_before += self.rollout.count
        self._best = (math.inf, 0)
        p = self.problem
        self.rollout = Rollout(p.system, p.basis, p.c0, steps, self.options.kernel)

    def charge(self) -> None:
        """Before a rollout: RolloutBudget when the rollouts, or their :attr:`work`, have
        reached the plan's ``max_rollouts``, or the work has reached :attr:`budget`;
        TimeLimit when ``time_limit`` has passed or the rollout would end past it
        (:class:`~dcji_pin.motion.deadline.Deadline`). :meth:`evaluate` calls it; so do the
        stages after the plan (:mod:`dcji_pin.planning.optimize`,
        :mod:`dcji_pin.planning.state_constraints`), whose rollouts count too."""
        if self.deadline.late(self.rollout.steps):
            self.time_limit("before a rollout")
        if max(self.rollouts, self.work) >= self.options.max_rollouts:
            raise PlanBudget(self.rollouts, self.options.max_rollouts, self.last_error,
                             self.partial(), plan_work=self.work)
        if self.budget is not None and self.work - self.budget[0] >= self.budget[1]:
            raise RolloutBudget(self.rollouts, self.options.max_rollouts, self.last_error,
                                self.partial(), work=self.work - self.budget[0],
                                work_budget=self.budget[1])

    def time_limit(self, where: str) -> None:
        """Raise TimeLimit (``where``: what was about to run) with the history so far."""
        raise TimeLimit(self.deadline.elapsed, self.options.time_limit, self.last_error, where,
                        self.partial())

    def evaluate(self, lam: np.ndarray, iteration: int) -> Endogenous:
        """The rollout at λ (K, J and, for the DC inverses, R); Diverged on non-finite values,
        RolloutBudget when the rollouts have reached the plan's ``max_rollouts`` or the work
        has reached :attr:`budget` (an alternative's ``attempt_work``,
        :func:`dcji_pin.planning.planner.plan`)."""
        self.charge()
        if not np.all(np.isfinite(lam)):
            raise Diverged(iteration, float("nan"), "λ became non-finite", self.partial())
        # the damped fallback keeps the metric of the inverse it replaces
        E = self.rollout.evaluate(lam, jacobian=True, metric=self.inverse.uses_metric)
        if not (np.all(np.isfinite(E.K)) and np.all(np.isfinite(E.J))
                and np.all(np.isfinite(E.c_T))):
            raise Diverged(iteration, float("nan"), "the rollout produced non-finite values",
                           self.partial())
        return E

    def error(self, E: Endogenous, target: np.ndarray) -> np.ndarray:
        """e = K(λ) − ``target`` (r,) at the rollout E."""
        return E.K - target

    def _invert(self, E: Endogenous):
        """(the inverse's result or the SingularMatrixError, whether it counts as singular)."""
        try:
            res = self.inverse.inverse(E.J, E.R)
        except SingularMatrixError as exc:  # cannot even be factored (a zero row of J)
            return exc, True
        return res, not res.sigma_min > self.options.singular_rtol * res.sigma_max

    def regular(self, E: Endogenous) -> bool:
        """Whether the chosen inverse's mobility matrix at E is regular (σ_min test)."""
        return not self._invert(E)[1]

    def sharp(self, E: Endogenous, iteration: int):
        res, is_singular = self._invert(E)
        singular = isinstance(res, SingularMatrixError)
        if is_singular:
            if (self.options.on_singular == "damp" and not isinstance(self.inverse, Damped)
                    and self.options.damping > 0):
                metric = "dc" if self.inverse.uses_metric else "mp"
                self.inverse = Damped(self.options.damping, metric)
                self.events.append(f"mobility matrix singular at iteration {iteration} "
                                   f"(sigma_min = {res.sigma_min:.3e}); switched to the damped "
                                   f"inverse (mu = {self.options.damping:g})")
                res = self.inverse.inverse(E.J, E.R)
            elif singular or not isinstance(self.inverse, Damped):
                hint = ""
                if iteration == 0 and not np.any(E.lam):
                    hint = ("J(λ0) is singular — the robot is at rest (λ0 = 0): give a λ0 "
                            "that moves it (lam0 in the model file's [problem], "
                            "Problem.from_system(lam0=...)), set PlannerOptions."
                            "rest_perturbation > 0 (the start-at-rest rule), or "
                            "on_singular='damp' (--on-singular damp)")
                elif iteration == 0:
                    hint = ("J(λ0) is singular at this λ0, which moves the robot: start from "
                            "another λ0 (lam0 in the model file's [problem], "
                            "Problem.from_system(lam0=...)) or use on_singular='damp' "
                            "(--on-singular damp)")
                raise SingularJacobian(iteration, res.sigma_min,
                                       self.options.singular_rtol * res.sigma_max, self.partial(),
                                       hint, res.sigma_max)
        return res

    def record(self, iteration: int, err: float, lam: np.ndarray, step: float,
               sigma_min: float = float("nan"), speed_max: float = float("nan")) -> None:
        rec = IterationRecord(iteration, float(err), lam.copy(), time.perf_counter() - self.t0,
                              self.rollouts, float(step), float(sigma_min), speed_max,
                              self.rollout.steps)
        self.history.append(rec)
        if self.progress is not None:
            self.progress(rec)

    def check(self, iteration: int, err: float, stall: bool = True) -> None:
        """Diverged on a non-finite or growing ‖e‖; with ``stall``, Stalled when ‖e‖ has not
        dropped by 1 % over ``stall_window`` iterations (the homotopy's corrector residual and
        the flow's trial points are checked without it). An ‖e‖ below ``tol`` never stalls,
        and the record of drops starts again on each grid (:meth:`use_grid`): ‖e‖ on a finer
        grid is not comparable with the best of a coarser one."""
        if not math.isfinite(err):
            raise Diverged(iteration, err, "the error is not finite", self.partial())
        if err > self.options.divergence_factor * max(self.e0_norm, 1.0):
            raise Diverged(iteration, err, f"‖e‖ grew beyond {self.options.divergence_factor:g}"
                                           f" × max(‖e0‖, 1)", self.partial())
        if not stall or err < self.options.tol:
            return
        best, at = self._best
        if err < 0.99 * best:
            self._best = (err, iteration)
        elif iteration - at >= self.options.stall_window:
            raise Stalled(iteration, err, best, at, self.options.stall_window, self.partial())

    def step(self, lam: np.ndarray, dlam: np.ndarray, iteration: int,
             leg: Leg | None = None) -> np.ndarray:
        """λ + Δλ, or Diverged when the step is not finite or ‖Δλ‖ exceeds
        :data:`STEP_MAX` · max(‖λ‖, ‖λ0‖, 1), λ0 the leg's (default :attr:`plan_leg`; an
        overflowing step, γΔθ = 1e300 say, never reaches a rollout, whose motion would
        overflow into a rank error)."""
        lam0 = (self.plan_leg if leg is None else leg).lam0
        with np.errstate(over="ignore", invalid="ignore"):
            size = float(np.linalg.norm(dlam))
        bound = STEP_MAX * max(float(np.linalg.norm(lam)), float(np.linalg.norm(lam0)), 1.0)
        if not size <= bound:
            raise Diverged(iteration, float(self.last_error),
                           f"the step ‖Δλ‖ = {size:.3e} exceeds {bound:.3e} "
                           f"({STEP_MAX:.0e} × max(‖λ‖, ‖λ0‖, 1))", self.partial())
        return lam + dlam

    def partial(self):
        return {"history": list(self.history), "events": list(self.events)}

    def start(self, leg: Leg) -> tuple[np.ndarray, Endogenous, np.ndarray]:
        """Evaluate the leg's λ0, record iteration 0 and set ‖e0‖ = ‖K(λ0) − goal‖; returns
        (λ0, its rollout, e0).

        The start-at-rest rule: when the mobility matrix at λ0 is singular (a robot at rest,
        λ0 = 0, for one) and ``rest_perturbation`` δ > 0, λ0 is replaced by λ0 + δ ξ_k with
        ξ_k ~ N(0, I_s) drawn from ``numpy.random.default_rng([seed, k])``, k = 1, 2, …, 8,
        the first that is regular (an event says which; :attr:`lam0_used` holds it); ξ_k is
        scaled input by input by the model's ``input_scale`` (1 unless its model file says).
        """
        lam = leg.lam0.copy()
        E = self.evaluate(lam, 0)
        delta = self.options.rest_perturbation
        if delta > 0 and not self.regular(E):
            scale = self.problem.lam_scale
            for k in range(1, 9):
                xi = np.random.default_rng([self.options.seed, k]).standard_normal(lam.size)
                trial = leg.lam0 + delta * (scale * xi)
                E_trial = self.evaluate(trial, 0)
                if self.regular(E_trial):
                    self.events.append(f"J(lam0) singular: started from lam0 + {delta:g} xi_{k} "
                                       f"(xi ~ N(0, I) from default_rng([{self.options.seed}, "
                                       f"{k}])), the start-at-rest rule")
                    lam, E = trial, E_trial
                    break
        self.lam0_used = lam.copy()
        self.y0 = E.K.copy()
        e0 = self.error(E, leg.goal)
        self.e0_norm = float(np.linalg.norm(e0))
        self._best = (self.e0_norm, 0)
        self.record(0, self.e0_norm, lam, 0.0, speed_max=E.speed_max)
        return lam, E, e0

    def newton(self, lam: np.ndarray, E: Endogenous, iteration: int, budget: int,
               leg: Leg | None = None) -> Iterate:
        """Newton steps λ ← λ − J#(λ) e, e = K(λ) − the leg's goal (default
        :attr:`plan_leg`), until ‖e‖ < tol; at most up to iteration ``budget``."""
        leg = self.plan_leg if leg is None else leg
        e = self.error(E, leg.goal)
        err = float(np.linalg.norm(e))
        while err >= self.options.tol:
            if iteration >= budget:
                raise IterationLimit(budget, err, self.options.tol, self.partial())
            res = self.sharp(E, iteration)
            lam = self.step(lam, -(res.Jsharp @ e), iteration, leg)
            iteration += 1
            E = self.evaluate(lam, iteration)
            e = self.error(E, leg.goal)
            new = float(np.linalg.norm(e))
            self.check(iteration, new)
            self.record(iteration, new, lam, 1.0, res.sigma_min, E.speed_max)
            err = new
        return Iterate(lam, E, iteration)


class Scheme(ABC):
    """A continuation scheme: from a leg's λ0 to λ with K(λ) = the leg's goal.

    ``run`` starts at ``leg.lam0`` (:meth:`Continuation.start`), records every iteration in the
    state's history and ends when ‖K(λ) − goal‖ < ``tol``, or raises a
    :class:`~dcji_pin.errors.PlanningError`.
    """

    name: ClassVar[str]
    """The scheme's name (:data:`dcji_pin.planning.options.SCHEMES`)."""

    @abstractmethod
    def run(self, state: Continuation, leg: Leg) -> Iterate:
        """Follow the scheme on ``state`` (its rollout, inverse and checks) along ``leg``."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"
