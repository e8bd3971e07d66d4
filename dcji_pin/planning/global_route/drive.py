"""Following a car path: the heading and the joint limits tracked, a basis for the turns.

A base that cannot turn in place (a car: its heading turns only as it drives) is searched a
route of car paths (:func:`~dcji_pin.planning.global_route.scene.resolve_space`). Along a car
path the route's yaw is a heading, and :class:`HeadingTracking` draws the motion's heading
onto it as well as its (x, y), within the URDF's joint limits; :func:`routed_basis` gives
such a plan a basis rich enough for the route's turns.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ...motion.basis import TrigBasis
from ...motion.costs import RunningCost
from ...robot.limits import joint_limits
from .scene import base_pose_indices

__all__ = ["HARMONICS_PER_METRE", "HEADING_WEIGHT", "LIMIT_WEIGHT", "STEPS_PER_HARMONIC",
           "HeadingTracking", "routed_basis"]

HEADING_WEIGHT = 0.1
"""w_θ [m²/rad²] of :class:`HeadingTracking`: a heading 1 rad off weighs as (x, y) 0.32 m off."""
LIMIT_WEIGHT = 10.0
"""w_q [m²/rad²] of :class:`HeadingTracking`'s term on the joints beyond their URDF limits."""
HARMONICS_PER_METRE = 1.0
""":func:`routed_basis`: the harmonics a routed car plan has per metre of route (at least
its model's)."""
STEPS_PER_HARMONIC = 50
"""The RK4 steps a routed car plan has per harmonic of its basis (at least the options'):
its fastest input then has as many steps per period as a 2-harmonic plan on 100 steps."""


def routed_basis(problem, route):
    """The problem for a plan along a car path: its trig basis with at least
    :data:`HARMONICS_PER_METRE` harmonics per metre of route, λ0 the same controls in it
    (the new harmonics at 0). Other bases, and routes in SE(2), keep the problem."""
    b = problem.basis
    if route.space == "se2" or type(b) is not TrigBasis:
        return problem
    h = max(b.harmonics, math.ceil(HARMONICS_PER_METRE * route.length))
    if h == b.harmonics:
        return problem
    basis = TrigBasis(b.T, b.m, h, b.normalized)
    lam0 = np.zeros((b.m, basis.k))
    lam0[:, :b.k] = np.asarray(problem.lam0, dtype=float).reshape(b.m, b.k)
    return replace(problem, basis=basis, lam0=lam0.ravel())


class HeadingTracking(RunningCost):
    """ℓ(t) = ℓ_xy(t) + w_θ (θ(t) − θ_r(t))² + w_q Σ_j d_j(t)² [m²]: the base's distance
    from the route (ℓ_xy, a :class:`~dcji_pin.planning.global_route.track.RouteTracking`),
    its heading's from the route's (a car path's yaw, unwrapped along it), and how far each
    joint with URDF limits is beyond them (d_j = max(0, c_j − upper_j, lower_j − c_j)): the
    route is drivable within the limits.

    Args:
        xy: the route's (x, y) tracking (its ``reference`` walks the route at a constant
            speed over [0, T]; its ``T``).
        dense: the route densely sampled (n, 3): x, y [m], the heading θ [rad].
        ith: the base's θ in the coordinates c.
        limits: (indices (k,), lower (k,), upper (k,)) of the limited coordinates in c.
        weight: w_θ [m²/rad²].
        theta0: the start's θ [rad]: the route's heading is unwrapped from the value
            nearest it.
        limit_weight: w_q [m²/rad²].
    """

    name = "route tracking"

    def __init__(self, xy: RunningCost, dense: np.ndarray, ith: int, limits=((), (), ()),
                 weight: float = HEADING_WEIGHT, theta0: float = 0.0,
                 limit_weight: float = LIMIT_WEIGHT):
        D = np.asarray(dense, dtype=float)
        arc = np.r_[0.0, np.cumsum(np.hypot(*np.diff(D[:, :2], axis=0).T))]
        self._s = arc / max(arc[-1], 1e-300)
        theta = np.unwrap(D[:, 2])
        shift = (theta[0] - theta0 + np.pi) % (2 * np.pi) - np.pi
        self._theta = theta - theta[0] + theta0 + shift
        self.xy, self.T, self.ith, self.weight = xy, float(xy.T), ith, float(weight)
        self._j = np.asarray(limits[0], dtype=int)
        self._lo, self._hi = (np.asarray(x, dtype=float) for x in limits[1:])
        self.limit_weight = float(limit_weight)

    @classmethod
    def of(cls, system, xy: RunningCost, route, theta0: float) -> HeadingTracking:
        """The tracking of ``route`` for ``system`` (its base's θ, its URDF limits)."""
        ith = base_pose_indices(system)[2]
        names = list(system.robot.coordinate_names)
        lims = joint_limits(system.robot)
        j = [names.index(n) for n in lims]
        return cls(xy, route.dense, ith,
                   (j, [lims[n].lower for n in lims], [lims[n].upper for n in lims]),
                   theta0=theta0)

    def terms(self, system, t, c, q, u):
        ell, l_c, l_u = self.xy.terms(system, t, c, q, u)
        a = np.clip(np.asarray(t, dtype=float) / self.T, 0.0, 1.0)
        d = c[:, self.ith] - np.interp(a, self._s, self._theta)
        l_c[:, self.ith] += 2.0 * self.weight * d
        ell = ell + self.weight * d * d
        if self._j.size:
            cj = c[:, self._j]
            over = np.maximum(cj - self._hi, 0.0) - np.maximum(self._lo - cj, 0.0)
            ell = ell + self.limit_weight * np.sum(over * over, axis=1)
            l_c[:, self._j] += 2.0 * self.limit_weight * over
        return ell, l_c, l_u
