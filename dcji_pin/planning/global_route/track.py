"""Following a route: the end point along its waypoints, then the motion onto the route.

A route of the base (:class:`~dcji_pin.planning.global_route.search.Route`) becomes a plan in two
steps, both on the planner's own grid and inverse:

1. the bent output path: the scheme from λ0 to the first waypoint y_1, from there to y_2,
   …, and to y_d (:func:`follow_route`; the alternatives machinery's bent paths with more
   than one waypoint). The end point is exact, but the motion between t = 0 and T is only
   as near the route as the continuation leaves it;
2. the motion onto the route: :func:`dcji_pin.planning.optimize.minimize` lowers the tracking cost
   (:class:`RouteTracking`) C(λ) = ∫₀ᵀ ‖p(t) − r(t)‖² dt [m² s] among the λ with K(λ) = y_d,
   p(t) the base's (x, y) and r(t) the route walked at a constant speed over [0, T].

The constraint stage then moves the plan off the obstacles where the motion still touches
their margins (:mod:`dcji_pin.planning.pipeline`).
"""

from __future__ import annotations

import numpy as np

from ...motion.costs import RunningCost
from ..optimize import OptimizeOptions, minimize
from ..schemes.values import Iterate, Leg

__all__ = ["TRACKING", "RouteTracking", "follow_route"]

TRACKING = OptimizeOptions(max_iterations=60)
"""The tracking optimisation's options (SQP; the route is a guide, not a target: a few tens
of steps bring the motion into the route's homotopy class)."""


class RouteTracking(RunningCost):
    """ℓ(t) = ‖p(t) − r(t)‖² [m²]: the base's distance from the route at time t.

    Args:
        dense: the route densely sampled (n, ≥ 2): x, y [m] in the first two columns.
        T: the horizon [s]; r(t) walks the route at the constant speed length / T.
        ix, iy: the base's x and y in the coordinates c.
    """

    name = "route tracking"

    def __init__(self, dense: np.ndarray, T: float, ix: int, iy: int):
        xy = np.asarray(dense, dtype=float)[:, :2]
        s = np.r_[0.0, np.cumsum(np.hypot(*np.diff(xy, axis=0).T))]
        self._s = s / max(s[-1], 1e-300)
        self._xy = xy
        self.T = float(T)
        self.ix, self.iy = ix, iy

    def reference(self, t: np.ndarray) -> np.ndarray:
        """r(t) (n, 2) [m] at times t (n,) [s]."""
        a = np.clip(np.asarray(t, dtype=float) / self.T, 0.0, 1.0)
        return np.stack([np.interp(a, self._s, self._xy[:, 0]),
                         np.interp(a, self._s, self._xy[:, 1])], axis=1)

    def terms(self, system, t, c, q, u):
        d = c[:, [self.ix, self.iy]] - self.reference(t)
        l_c = np.zeros_like(c)
        l_c[:, self.ix], l_c[:, self.iy] = 2.0 * d[:, 0], 2.0 * d[:, 1]
        return np.einsum("ij,ij->i", d, d), l_c, np.zeros_like(u)


def follow_route(waypoints: list[np.ndarray], tracking: RouteTracking | None):
    """The route's plan as :func:`dcji_pin.planning.planner.plan` takes it (``route=``): called as
    ``route(ctx, scheme)`` on the planner's run state, it returns the
    :class:`~dcji_pin.planning.schemes.values.Iterate` with K(λ) = y_d, by steps 1 and 2 of
    the module (2 only with ``tracking``).
    """
    def route(ctx, scheme) -> Iterate:
        start, lam_m = None, ctx.plan_leg.lam0
        for y_m in waypoints:
            lam_m = scheme.run(ctx, Leg(y_m, lam_m)).lam
            start = ctx.lam0_used if start is None else start
        lam, E, iterations = scheme.run(ctx, Leg(ctx.plan_leg.goal, lam_m))
        start = ctx.lam0_used if start is None else start
        ctx.keep_start(start)
        if tracking is not None:
            lam, E, report = minimize(ctx, lam, E, tracking, options=TRACKING)
            ctx.events.append(f"route tracking: ∫‖p − r‖² dt {report['before']:.4g} -> "
                              f"{report['after']:.4g} m² s ({report['rollouts']} rollouts)")
            iterations = max(iterations, ctx.last_iteration)
        return Iterate(lam, E, iterations)
    return route
