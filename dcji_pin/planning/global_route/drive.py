"""A car-like base: its tightest turn, the space its route is searched in, how it follows it.

A base that cannot turn in place (a car: its heading turns only as it drives) needs a route
it can drive. :func:`turning_radius` measures the base's tightest turn from its kinematics
ċ = G(c) u within the URDF's joint limits; :func:`resolve_space` turns ``space = "auto"``
into the Reeds–Shepp space of that radius (× :data:`DRIVE_SLACK`) for such a base, and
into SE(2) for a base that turns in place. Along a car path the route's yaw is a heading,
and :class:`HeadingTracking` draws the motion's heading onto it as well as its (x, y);
:func:`routed_basis` gives such a plan a basis rich enough for the route's turns.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np

from ...motion.basis import TrigBasis
from ...robot.limits import joint_limits
from ..options import with_options
from .scene import base_pose_indices
from .track import RouteTracking

__all__ = ["DRIVE_SLACK", "HEADING_WEIGHT", "HeadingTracking", "resolve_space",
           "routed_basis", "routed_steps", "turning_radius"]

DRIVE_SLACK = 1.25
"""The route's turning radius over the base's tightest: the plan's turns then leave the
steering some room inside its limits."""
HEADING_WEIGHT = 0.1
"""w_θ [m²/rad²] of :class:`HeadingTracking`: a heading 1 rad off weighs as (x, y) 0.32 m off."""
LIMIT_WEIGHT = 10.0
"""w_q [m²/rad²] of :class:`HeadingTracking`'s term on the joints beyond their URDF limits."""
HARMONICS_PER_METRE = 1.0
""":func:`routed_basis`: the harmonics a routed car plan has per metre of route (at least
its model's)."""
STEPS_PER_HARMONIC = 50
""":func:`routed_steps`: the RK4 steps a routed car plan has per harmonic of its basis (at
least the options')."""


def turning_radius(system, c0: np.ndarray) -> float:
    """The base's tightest turning radius R_min [m] at the start's joint values and the
    corners of the joint limits (0: it turns in place; inf: it cannot turn).

    At a configuration, the inputs u move the base's point by v = G_xy u (2,) and turn it
    by ω = g_θ u; the radius |v| / |ω| is 0 when some u turns it without moving it, and
    otherwise at least 1 / √(g_θᵀ (G_xyᵀ G_xy)⁺ g_θ) (the tightest over u).

    Args:
        system: the system (a planar base).
        c0: the start coordinates (nv,) (their non-base values are the first tried).
    """
    ix, iy, ith = base_pose_indices(system)
    limits = joint_limits(system.robot)
    names = list(system.robot.coordinate_names)
    values = []
    for i, name in enumerate(names):
        if i in (ix, iy, ith):
            values.append([0.0])
        elif name in limits:
            lim = limits[name]
            values.append([float(c0[i]), lim.lower, lim.upper])
        else:
            values.append([float(c0[i])])
    best = math.inf
    for combo in itertools.islice(itertools.product(*values), 729):
        G = system.G(system.robot.q_from_coordinates(np.array(combo)))
        Gxy, g = G[[ix, iy]], G[ith]
        A = Gxy.T @ Gxy
        w, V = np.linalg.eigh(A)
        tol = 1e-9 * max(float(w.max()), float(g @ g), 1e-300)
        null = V[:, w <= tol]
        if null.size and np.linalg.norm(g @ null) > 1e-9 * max(np.linalg.norm(g), 1e-300):
            return 0.0
        curvature2 = float(g @ np.linalg.pinv(A, hermitian=True) @ g)
        if curvature2 > 0:
            best = min(best, 1.0 / math.sqrt(curvature2))
    return best


def resolve_space(problem, opts):
    """``opts`` with ``space = "auto"`` resolved (see the module); other spaces as given."""
    if opts.space != "auto":
        return opts
    R = turning_radius(problem.system, problem.c0)
    if 0.0 < R < math.inf:
        return replace(opts, space="reeds_shepp", turning_radius=DRIVE_SLACK * R)
    return replace(opts, space="se2")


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


def routed_steps(options, basis):
    """``options`` with at least :data:`STEPS_PER_HARMONIC` RK4 steps per harmonic of a
    trig ``basis`` (its fastest input then has as many steps per period as a 2-harmonic
    plan on 100 steps)."""
    steps = STEPS_PER_HARMONIC * getattr(basis, "harmonics", 0)
    if steps <= options.steps:
        return options
    return with_options(options, steps=steps)


class HeadingTracking(RouteTracking):
    """ℓ(t) = ‖p(t) − r(t)‖² + w_θ (θ(t) − θ_r(t))² + w_q Σ_j d_j(t)² [m²]: the base's
    distance from the route, its heading's from the route's (a car path's yaw, unwrapped
    along it), and how far each joint with URDF limits is beyond them (d_j = max(0,
    c_j − upper_j, lower_j − c_j)): the route is drivable within the limits.

    Args:
        dense: the route densely sampled (n, 3): x, y [m], the heading θ [rad].
        T: the horizon [s].
        ix, iy, ith: the base's x, y and θ in the coordinates c.
        limits: (indices (k,), lower (k,), upper (k,)) of the limited coordinates in c.
        weight: w_θ [m²/rad²].
        theta0: the start's θ [rad]: the route's heading is unwrapped from the value
            nearest it.
        limit_weight: w_q [m²/rad²].
    """

    name = "route tracking"

    def __init__(self, dense: np.ndarray, T: float, ix: int, iy: int, ith: int,
                 limits=((), (), ()), weight: float = HEADING_WEIGHT, theta0: float = 0.0,
                 limit_weight: float = LIMIT_WEIGHT):
        super().__init__(dense, T, ix, iy)
        theta = np.unwrap(np.asarray(dense, dtype=float)[:, 2])
        shift = (theta[0] - theta0 + np.pi) % (2 * np.pi) - np.pi
        self._theta = theta - theta[0] + theta0 + shift
        self.ith, self.weight = ith, float(weight)
        self._j = np.asarray(limits[0], dtype=int)
        self._lo, self._hi = (np.asarray(x, dtype=float) for x in limits[1:])
        self.limit_weight = float(limit_weight)

    @classmethod
    def of(cls, system, route, T: float, theta0: float) -> HeadingTracking:
        """The tracking of ``route`` for ``system`` (its base's indices, its URDF limits)."""
        ix, iy, ith = base_pose_indices(system)
        names = list(system.robot.coordinate_names)
        lims = joint_limits(system.robot)
        j = [names.index(n) for n in lims]
        return cls(route.dense, T, ix, iy, ith,
                   (j, [lims[n].lower for n in lims], [lims[n].upper for n in lims]),
                   theta0=theta0)

    def terms(self, system, t, c, q, u):
        ell, l_c, l_u = super().terms(system, t, c, q, u)
        a = np.clip(np.asarray(t, dtype=float) / self.T, 0.0, 1.0)
        d = c[:, self.ith] - np.interp(a, self._s, self._theta)
        l_c[:, self.ith] = 2.0 * self.weight * d
        ell = ell + self.weight * d * d
        if self._j.size:
            cj = c[:, self._j]
            over = np.maximum(cj - self._hi, 0.0) - np.maximum(self._lo - cj, 0.0)
            ell = ell + self.limit_weight * np.sum(over * over, axis=1)
            l_c[:, self._j] += 2.0 * self.limit_weight * over
        return ell, l_c, l_u
