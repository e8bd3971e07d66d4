"""The certified end point: refine the RK4 grid until the controls reach y_d on the real robot.

A scheme (:mod:`dcji_pin.planning.schemes`) solves K_N(λ) = y_d for the N-step RK4 map K_N. The
controls u(t) = P(t) λ it returns are then integrated on the *continuous* system by an
independent, error-controlled integrator (:func:`dcji_pin.motion.continuous.integrate`, DOP853);
while the continuous error e_c = ‖k(q(T)) − y_d‖ exceeds ``tol_continuous``, the grid is
refined and λ corrected on it:

1. λ is corrected on a finer grid, either by Newton steps λ ← λ − J#(λ) e of the same
   inverse, warm-started from the current λ (a few rollouts; λ moves by O(e_c), and so does
   the plan's distance from the flow's limit), or by the whole scheme again from λ0 (the
   flow's limit on the finer grid, at the cost of a whole plan). ``refine`` chooses:
   ``"newton"`` always, ``"replan"`` always, or ``"auto"`` (the default): a replan when the
   grid was far off, e_c > ``replan_error`` · ‖e0‖ (``replan_error_mp`` for
   Moore–Penrose, whose flow limit moves with the grid by about the Newton step), else
   Newton. A failed Newton
   correction falls back to the replan;
2. the finer grid: N' = max(2N, ⌈N (e_c / e_target)^{1/4}⌉), at most 16 N and
   ``steps_max``, rounded up to an even number (RK4's global error is O(h⁴)); e_target is
   tol_continuous / 4 for Newton (room for the correction's own change of λ) and
   ``replan_error`` · ‖e0‖ / 4 for a replan (the replanned flow limit then needs at most a
   Newton correction of that size);
3. the continuous error is measured again. One certification replans at most once; later
   refinements are Newton corrections.

J stays the exact derivative of the K computed on every grid (the discrete variational
equation of :mod:`dcji_pin.motion.rollout`). A plan that still misses at ``steps_max`` raises
:class:`~dcji_pin.errors.IntegrationError`: no plan is a success above tolerance.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import IntegrationError, NonholonomicSystemError, PlanningError, TimeLimit
from ..motion.continuous import ContinuousMotion, continuous_error, integrate
from .schemes.values import Iterate

if TYPE_CHECKING:
    from .schemes.base import Continuation

__all__ = ["NEWTON_BUDGET", "Certificate", "GridCheck", "certify", "next_steps"]

NEWTON_BUDGET = 20
"""Newton iterations a refined grid may take before the fallback replan."""


@dataclass(frozen=True)
class GridCheck:
    """One grid the certification tried.

    Attributes:
        steps: its RK4 step count N.
        discrete_error: ‖K_N(λ) − y_d‖ of the λ found on it [output units].
        continuous_error: ‖k(q(T)) − y_d‖ of the same λ on the continuous system.
        evaluations: right-hand-side evaluations of the continuous integration.
    """

    steps: int
    discrete_error: float
    continuous_error: float
    evaluations: int


@dataclass(frozen=True)
class Certificate:
    """How the end point was certified.

    Attributes:
        continuous_error: the final continuous error [output units], ≤ ``tol``.
        tol: ``tol_continuous``.
        steps: the RK4 step count of the final grid.
        grids: every grid tried, coarsest first.
        motion: the accurate motion of the final λ.
        integrator, rtol, atol: the independent integrator and its tolerances.
    """

    continuous_error: float
    tol: float
    steps: int
    grids: tuple[GridCheck, ...]
    motion: ContinuousMotion
    integrator: str = "DOP853"
    rtol: float = float("nan")
    atol: float = float("nan")

    def to_dict(self) -> dict:
        """A JSON-ready record (no motion)."""
        return {"continuous_error": self.continuous_error, "tol": self.tol,
                "steps": self.steps, "integrator": self.integrator, "rtol": self.rtol,
                "atol": self.atol,
                "grids": [{"steps": g.steps, "discrete_error": g.discrete_error,
                           "continuous_error": g.continuous_error,
                           "evaluations": g.evaluations} for g in self.grids]}


def next_steps(steps: int, error: float, target: float, steps_max: int) -> int:
    """The refined step count after a continuous error ``error`` at ``steps``, for an error
    ``target`` / 4 (see the module docstring)."""
    ratio = (error / (0.25 * target)) ** 0.25 if math.isfinite(error) else 16.0
    n = math.ceil(steps * min(max(ratio, 2.0), 16.0))
    n += n % 2
    return min(n, steps_max)


def certify(ctx: Continuation, found: Iterate, replan: Callable[[Continuation], Iterate]
            ) -> tuple[Iterate, Certificate]:
    """Refine until λ's controls reach the goal on the continuous system (see the module).

    Args:
        ctx: the run's state (its rollout is swapped for the refined ones).
        found: the scheme's λ (s,), its rollout and the iterations so far.
        replan: runs the scheme from λ0 on ``ctx``'s current grid.

    Returns:
        (the corrected :class:`~dcji_pin.planning.schemes.values.Iterate`, the
        :class:`Certificate`).

    Raises:
        IntegrationError: the grid reached ``steps_max`` with the error above tolerance, or
            the accurate integration failed.
    """
    opt, p = ctx.options, ctx.problem
    rtol, atol = opt.continuous_rtol, 0.1 * opt.continuous_rtol
    grids: list[GridCheck] = []
    replanned = False
    lam, E, iterations = found
    while True:
        steps = ctx.rollout.steps
        try:
            motion = integrate(p.system, p.basis, p.c0, lam, rtol=rtol, atol=atol,
                               kernel=opt.kernel, deadline=ctx.deadline)
        except TimeLimit:
            ctx.time_limit("in the certification's accurate integration")
        except IntegrationError as exc:
            raise IntegrationError(exc.error, opt.tol_continuous, steps,
                                   str(exc).split(" (")[0], ctx.partial()) from None
        e_c = continuous_error(motion, p.goal)
        grids.append(GridCheck(steps, float(np.linalg.norm(E.K - p.goal)), e_c,
                               motion.evaluations))
        if not math.isfinite(e_c):
            raise IntegrationError(e_c, opt.tol_continuous, steps,
                                   "the continuous motion's end point is not finite",
                                   ctx.partial())
        if e_c <= opt.tol_continuous:
            return Iterate(lam, E, iterations), Certificate(e_c, opt.tol_continuous, steps,
                                                            tuple(grids), motion, "DOP853",
                                                            rtol, atol)
        if steps >= opt.steps_max:
            raise IntegrationError(e_c, opt.tol_continuous, steps,
                                   f"the controls miss the goal on the continuous system at the "
                                   f"finest grid allowed (steps_max = {opt.steps_max})",
                                   ctx.partial())
        replan_error = opt.replan_error_mp if opt.inverse == "mp" else opt.replan_error
        far = e_c > replan_error * ctx.e0_norm
        how = opt.refine if opt.refine != "auto" else ("replan" if far else "newton")
        if how == "replan" and replanned and opt.refine == "auto":
            how = "newton"
        target = replan_error * ctx.e0_norm if how == "replan" and far else opt.tol_continuous
        refined = next_steps(steps, e_c, target, opt.steps_max)
        ctx.events.append(f"continuous error {e_c:.3e} > tol_continuous = "
                          f"{opt.tol_continuous:.1e} at {steps} RK4 steps: {how} on "
                          f"{refined} steps")
        ctx.use_grid(refined)
        if how == "newton":
            try:
                E = ctx.evaluate(lam, iterations)
                lam, E, iterations = ctx.newton(lam, E, iterations, iterations + NEWTON_BUDGET)
                continue
            except TimeLimit:
                raise
            except (PlanningError, NonholonomicSystemError) as exc:
                ctx.events.append(f"Newton on {refined} steps failed ({exc}); replanned "
                                  f"from lam0")
        replanned = True
        lam, E, iterations = replan(ctx)
