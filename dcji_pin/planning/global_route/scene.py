"""The global search's picture of the robot: rigid discs on the base among the obstacles.

The search moves the base's pose b = (x, y, θ) and holds every other coordinate at its
start value c0: each clearance frame of the problem is then a disc of radius ρ fixed to the
base, centre p(b) = (x, y) + R(θ) p_rel, with p_rel its centre in the base's axes at c0
(forward kinematics once, at the pose (0, 0, 0)). A pose is free when every disc keeps the
problem's margin from every obstacle,

    slack(b) = min over discs, obstacles of  d(p(b)) − ρ − margin  ≥ 0,

the same obstacles, discs and margin as the constraint stage's clearance constraints
(:mod:`dcji_pin.state_constraints`); only the joints are frozen.

A base that cannot turn in place (a car: its heading turns only as it drives) needs a route
it can drive: :func:`turning_radius` measures the base's tightest turn from its kinematics
ċ = G(c) u within the URDF's joint limits, and :func:`resolve_space` turns ``space =
"auto"`` into the Reeds–Shepp space of that radius (× :data:`DRIVE_SLACK`) for such a base,
and into SE(2) for a base that turns in place.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np

from ...errors import ProblemError
from ...obstacles import Circle
from ...robot.limits import joint_limits
from ..state_constraints.terms import frame_id, frame_points

__all__ = ["DRIVE_SLACK", "BaseScene", "base_pose_indices", "resolve_space", "turning_radius"]

DRIVE_SLACK = 1.25
"""The route's turning radius over the base's tightest: the plan's turns then leave the
steering some room inside its limits."""


def base_pose_indices(system) -> tuple[int, int, int]:
    """The coordinates x, y, θ of the planar base in c (nv,).

    Raises:
        ProblemError: the robot has no planar base (field "global").
    """
    robot = system.robot
    names = list(robot.coordinate_names)
    if not robot.has_planar_base or not {"x", "y", "theta"} <= set(names):
        raise ProblemError("global", system.spec.name if system.spec else "",
                           "the global stage searches the planar base's pose (x, y, theta): "
                           "the robot has no planar base")
    return names.index("x"), names.index("y"), names.index("theta")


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


class BaseScene:
    """The obstacles, the robot's discs on its base and the margin (see the module).

    Args:
        problem: the :class:`~dcji_pin.problem.Problem` (its obstacles, clearance frames,
            margin, start c0).

    Attributes:
        discs: (k, 3) rows (p_rel,x, p_rel,y, ρ) [m].
        margin: the problem's margin [m].
    """

    def __init__(self, problem):
        system = problem.system
        ix, iy, ith = base_pose_indices(system)
        c = np.array(problem.c0, dtype=float)
        c[[ix, iy, ith]] = 0.0
        q = system.robot.q_from_coordinates(c)[None, :]
        rows = []
        for disc in problem.clearance_frames:
            p, _ = frame_points(system, q, frame_id(system, disc.frame), disc.offset,
                                jacobian=False)
            rows.append((p[0, 0], p[0, 1], disc.radius))
        self.discs = np.array(rows, dtype=float).reshape(-1, 3)
        self.margin = float(problem.margin)
        self.obstacles = tuple(problem.obstacles)
        circles = [o for o in self.obstacles if isinstance(o, Circle)]
        self._centers = np.array([o.center for o in circles], dtype=float).reshape(-1, 2)
        self._radii = np.array([o.radius for o in circles], dtype=float)
        self._polygons = [o for o in self.obstacles if not isinstance(o, Circle)]
        # plain-float copies for free(): (p_x, p_y, ρ + margin), (c_x, c_y, ρ_o), and each
        # polygon's box and edges (a_x, a_y, e_x, e_y, |e|², n_x, n_y)
        self._discs = [(float(px), float(py), float(r) + self.margin)
                       for px, py, r in self.discs]
        self._circles = [(float(o.center[0]), float(o.center[1]), float(o.radius))
                         for o in circles]
        self._polygon_edges = []
        for poly in self._polygons:
            V = np.asarray(poly.vertices)
            E = np.roll(V, -1, axis=0) - V
            N = np.stack([E[:, 1], -E[:, 0]], axis=1) / np.linalg.norm(E, axis=1)[:, None]
            edges = [tuple(map(float, (a[0], a[1], e[0], e[1], e @ e, n[0], n[1])))
                     for a, e, n in zip(V, E, N, strict=True)]
            box = (*map(float, V.min(axis=0)), *map(float, V.max(axis=0)))
            self._polygon_edges.append((box, edges))

    def centers(self, poses) -> np.ndarray:
        """The discs' centres at base poses (n, 3): (n, k, 2) [m]."""
        b = np.atleast_2d(np.asarray(poses, dtype=float))
        cos, sin = np.cos(b[:, 2])[:, None], np.sin(b[:, 2])[:, None]
        px, py = self.discs[None, :, 0], self.discs[None, :, 1]
        return np.stack([b[:, :1] + cos * px - sin * py, b[:, 1:2] + sin * px + cos * py],
                        axis=-1)

    def slack(self, poses) -> np.ndarray:
        """slack(b) at base poses (n, 3): (n,) [m] (≥ 0: free; +inf without obstacles)."""
        P = self.centers(poses)  # (n, k, 2)
        n, k = P.shape[:2]
        out = np.full(n, math.inf)
        rho = self.discs[:, 2] + self.margin  # (k,)
        if len(self._radii):
            d = np.linalg.norm(P[:, :, None, :] - self._centers[None, None], axis=-1)
            d -= self._radii[None, None] + rho[None, :, None]
            out = np.minimum(out, d.min(axis=(1, 2)))
        flat = P.reshape(-1, 2)
        for poly in self._polygons:
            d = poly.signed_distance(flat).reshape(n, k) - rho[None, :]
            out = np.minimum(out, d.min(axis=1))
        return out

    def free(self, x: float, y: float, theta: float) -> bool:
        """Whether the pose (x, y, θ) is free (slack ≥ 0), in plain floats (one pose: the
        search's validity check; :meth:`slack` is the vectorised value)."""
        cos, sin = math.cos(theta), math.sin(theta)
        for px, py, rho in self._discs:
            cx, cy = x + cos * px - sin * py, y + sin * px + cos * py
            for ox, oy, ro in self._circles:
                if (cx - ox) ** 2 + (cy - oy) ** 2 < (ro + rho) ** 2:
                    return False
            for (lx, ly, hx, hy), edges in self._polygon_edges:
                if cx < lx - rho or cx > hx + rho or cy < ly - rho or cy > hy + rho:
                    continue
                if _polygon_distance(cx, cy, edges) < rho:
                    return False
        return True

    def extent(self, *poses) -> tuple[np.ndarray, np.ndarray]:
        """The XY box (low (2,), high (2,)) [m] of the obstacles and ``poses`` (each (3,)),
        padded by the robot's reach plus a quarter of its diagonal, at least 1 m."""
        pts = [np.asarray(p, dtype=float)[:2] for p in poses]
        for o in self.obstacles:
            if isinstance(o, Circle):
                c = np.asarray(o.center)
                pts += [c - o.radius, c + o.radius]
            else:
                pts += [np.asarray(v) for v in o.vertices]
        P = np.array(pts)
        low, high = P.min(axis=0), P.max(axis=0)
        reach = float(np.max(np.hypot(self.discs[:, 0], self.discs[:, 1]) + self.discs[:, 2])) \
            if len(self.discs) else 0.0
        pad = reach + self.margin + max(1.0, 0.25 * float(np.hypot(*(high - low))))
        return low - pad, high + pad


def _polygon_distance(x: float, y: float, edges) -> float:
    """The signed distance of (x, y) from a convex polygon given by its edges (see
    :class:`~dcji_pin.obstacles.Polygon`): the nearest edge segment's distance outside,
    the largest n_iᵀ(p − a_i) (≤ 0) inside."""
    side = -math.inf
    dist2 = math.inf
    for ax, ay, ex, ey, ee, nx, ny in edges:
        rx, ry = x - ax, y - ay
        side = max(side, rx * nx + ry * ny)
        tau = min(max((rx * ex + ry * ey) / ee, 0.0), 1.0)
        dx, dy = rx - tau * ex, ry - tau * ey
        dist2 = min(dist2, dx * dx + dy * dy)
    return side if side <= 0.0 else math.sqrt(dist2)
