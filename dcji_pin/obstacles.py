"""Obstacles in the world XY plane: circles and convex polygons, with signed distances [m].

Each obstacle gives the signed distance d(p) of points p (n, 2) [m] to its boundary
(negative inside) and its gradient ∇d(p) (n, 2) [m/m]; the planner's clearance constraints
(:mod:`dcji_pin.planning.state_constraints`) are g(q) = ρ + margin − d(p_frame(q)) ≤ 0.

* :class:`Circle` (centre c, radius ρ_o > 0): d(p) = ‖p − c‖ − ρ_o, ∇d = (p − c)/‖p − c‖,
  smooth everywhere except at the centre, where ∇d is taken as (1, 0) (any unit vector is a
  valid choice; a unit one keeps a penalty's descent moving).
* :class:`Polygon` (convex, vertices counter-clockwise): outside, d(p) is the Euclidean
  distance to the nearest edge segment and ∇d = (p − p*)/‖p − p*‖ (p* the nearest boundary
  point): C¹ outside and across the edges' interiors. Inside, d(p) = max_i n_iᵀ(p − a_i)
  (n_i the outward unit normal of edge i, a_i its first vertex; for a convex polygon this
  is minus the distance to the boundary) and ∇d = n_i of the maximising edge. The
  non-smooth points are the interior medial axis (where two edges are equally near, the
  gradient jumps from one normal to the other) and the vertices seen from inside; outside
  the polygon ∇d is continuous but its derivative jumps across the normals at the vertices
  (edge region ↔ vertex region). A clearance constraint with a margin keeps the frames
  outside, where d is C¹.

Both are frozen dataclasses with ``to_dict()`` / :func:`obstacle_from_dict` in the
model-file form: ``{"type": "circle", "center": [x, y], "radius": r}`` and
``{"type": "polygon", "vertices": [[x1, y1], [x2, y2], ...]}``.

Raises ProblemError (field "obstacle") on a bad obstacle: a radius ≤ 0, fewer than three
vertices, a non-convex or degenerate (collinear, repeated) vertex list, non-finite numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .errors.inputs import ProblemError

__all__ = ["BASE_FRAME", "OBSTACLE_TYPES", "Circle", "ClearanceFrame", "Obstacle", "Polygon",
           "obstacle_from_dict"]


def _points(p) -> np.ndarray:
    """p as a float (n, 2) array (a single (2,) point becomes (1, 2))."""
    p = np.asarray(p, dtype=float)
    if p.ndim == 1:
        p = p[None, :]
    if p.ndim != 2 or p.shape[1] != 2:
        raise ProblemError("points", p.shape, "expected (n, 2) points in the XY plane")
    return p


def _finite_pair(value, what: str) -> tuple[float, float]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ProblemError("obstacle", value, f"{what}: expected two numbers [x, y]") from None
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise ProblemError("obstacle", value, f"{what}: expected two finite numbers [x, y]")
    return float(arr[0]), float(arr[1])


@dataclass(frozen=True)
class Circle:
    """A disc in the XY plane.

    Attributes:
        center: (x, y) of its centre [m].
        radius: its radius ρ_o > 0 [m].
    """

    center: tuple[float, float]
    radius: float
    type: ClassVar[str] = "circle"

    def __post_init__(self):
        object.__setattr__(self, "center", _finite_pair(self.center, "circle center"))
        try:
            radius = float(self.radius)
        except (TypeError, ValueError):
            raise ProblemError("obstacle", self.radius, "circle radius: expected a number") \
                from None
        if not (math.isfinite(radius) and radius > 0):
            raise ProblemError("obstacle", self.radius, "circle radius must be a finite "
                                                        "number > 0 [m]")
        object.__setattr__(self, "radius", radius)

    def signed_distance(self, p) -> np.ndarray:
        """d(p) = ‖p − c‖ − ρ_o for p (n, 2) [m]: (n,) [m], negative inside."""
        p = _points(p)
        return np.hypot(p[:, 0] - self.center[0], p[:, 1] - self.center[1]) - self.radius

    def gradient(self, p) -> np.ndarray:
        """∇d(p) = (p − c)/‖p − c‖, (n, 2); (1, 0) at the centre."""
        p = _points(p)
        diff = p - np.asarray(self.center)
        norm = np.hypot(diff[:, 0], diff[:, 1])
        out = np.tile([1.0, 0.0], (len(p), 1))
        ok = norm > 0
        out[ok] = diff[ok] / norm[ok, None]
        return out

    def to_dict(self) -> dict:
        """The model-file form ``{"type": "circle", "center": [x, y], "radius": r}``."""
        return {"type": "circle", "center": list(self.center), "radius": self.radius}

    @classmethod
    def from_dict(cls, d: dict) -> Circle:
        """From :meth:`to_dict`'s form (ProblemError on a bad one)."""
        return _from_dict(d, "circle")

    def __str__(self) -> str:
        return f"circle ({self.center[0]:g}, {self.center[1]:g}) r {self.radius:g}"


@dataclass(frozen=True)
class Polygon:
    """A convex polygon in the XY plane.

    Attributes:
        vertices: its vertices ((x, y), ...) [m], stored counter-clockwise (a clockwise
            list is reversed, its first vertex kept first); at least three, strictly
            convex (no collinear or repeated vertices).
    """

    vertices: tuple[tuple[float, float], ...]
    type: ClassVar[str] = "polygon"

    def __post_init__(self):
        try:
            V = np.asarray(self.vertices, dtype=float)
        except (TypeError, ValueError):
            raise ProblemError("obstacle", self.vertices,
                               "polygon vertices: expected [[x, y], ...] numbers") from None
        if V.ndim != 2 or V.shape[1] != 2 or len(V) < 3:
            raise ProblemError("obstacle", self.vertices,
                               "polygon vertices: expected at least 3 points [x, y]")
        if not np.all(np.isfinite(V)):
            raise ProblemError("obstacle", self.vertices, "polygon vertices must be finite")
        E = np.roll(V, -1, axis=0) - V  # edge i: V[i] -> V[i+1]
        cross = E[:, 0] * np.roll(E, -1, axis=0)[:, 1] - E[:, 1] * np.roll(E, -1, axis=0)[:, 0]
        scale = float(np.max(np.linalg.norm(E, axis=1))) ** 2
        tol = 1e-12 * max(scale, 1e-300)
        if np.all(cross < -tol):
            V = np.roll(V[::-1], 1, axis=0)  # counter-clockwise, the first vertex kept
        elif not np.all(cross > tol):
            raise ProblemError("obstacle", self.vertices,
                               "polygon vertices must form a strictly convex polygon (no "
                               "collinear or repeated vertices, no reflex corner)")
        # a strictly convex turn at every corner can still wind twice (a pentagram)
        angles = np.arctan2(E[:, 1], E[:, 0])
        turns = np.diff(np.r_[angles, angles[0]])
        winding = float(np.sum((turns + np.pi) % (2 * np.pi) - np.pi)) / (2 * np.pi)
        if abs(abs(winding) - 1.0) > 1e-6:
            raise ProblemError("obstacle", self.vertices,
                               "polygon vertices wind more than once (a star, not convex)")
        object.__setattr__(self, "vertices", tuple((float(x), float(y)) for x, y in V))

    @property
    def _edges(self):
        """(a (k, 2) first vertices, e (k, 2) edge vectors, n (k, 2) outward unit normals)."""
        a = np.asarray(self.vertices)
        e = np.roll(a, -1, axis=0) - a
        n = np.stack([e[:, 1], -e[:, 0]], axis=1) / np.linalg.norm(e, axis=1)[:, None]
        return a, e, n

    def _nearest(self, p: np.ndarray):
        """(d (n,), ∇d (n, 2)) at p (n, 2)."""
        a, e, n = self._edges
        rel = p[:, None, :] - a[None, :, :]  # (n, k, 2)
        side = np.einsum("nkj,kj->nk", rel, n)  # n_iᵀ(p − a_i)
        inside = np.all(side <= 0.0, axis=1)
        tau = np.clip(np.einsum("nkj,kj->nk", rel, e) / np.einsum("kj,kj->k", e, e), 0.0, 1.0)
        foot = a[None] + tau[..., None] * e[None]  # nearest point on each edge segment
        diff = p[:, None, :] - foot
        dist = np.hypot(diff[..., 0], diff[..., 1])  # (n, k)
        i_out = np.argmin(dist, axis=1)
        i_in = np.argmax(side, axis=1)
        rows = np.arange(len(p))
        d = np.where(inside, side[rows, i_in], dist[rows, i_out])
        d_out = np.maximum(dist[rows, i_out], 1e-300)[:, None]
        grad = np.where(inside[:, None], n[i_in], diff[rows, i_out] / d_out)
        return d, grad

    def signed_distance(self, p) -> np.ndarray:
        """d(p) for p (n, 2) [m]: (n,) [m], negative inside (see the module docstring)."""
        return self._nearest(_points(p))[0]

    def gradient(self, p) -> np.ndarray:
        """∇d(p), (n, 2), unit length (see the module docstring for the non-smooth points)."""
        return self._nearest(_points(p))[1]

    def to_dict(self) -> dict:
        """The model-file form ``{"type": "polygon", "vertices": [[x, y], ...]}``."""
        return {"type": "polygon", "vertices": [list(v) for v in self.vertices]}

    @classmethod
    def from_dict(cls, d: dict) -> Polygon:
        """From :meth:`to_dict`'s form (ProblemError on a bad one)."""
        return _from_dict(d, "polygon")

    def __str__(self) -> str:
        pts = " ".join(f"({x:g}, {y:g})" for x, y in self.vertices)
        return f"polygon {pts}"


Obstacle = Circle | Polygon
"""An obstacle of the XY plane."""

OBSTACLE_TYPES = {"circle": ("center", "radius"), "polygon": ("vertices",)}
"""The obstacle types and their keys (model files, ``to_dict``)."""


def _from_dict(d, expect: str | None) -> Circle | Polygon:
    if not isinstance(d, dict):
        raise ProblemError("obstacle", d, "expected a table with a 'type'")
    kind = d.get("type")
    if kind not in OBSTACLE_TYPES or (expect is not None and kind != expect):
        valid = [expect] if expect is not None else list(OBSTACLE_TYPES)
        raise ProblemError("obstacle", d, "type must be " + " or ".join(map(repr, valid)))
    keys = OBSTACLE_TYPES[kind]
    unknown = sorted(set(d) - {"type", *keys})
    missing = [k for k in keys if k not in d]
    if unknown or missing:
        raise ProblemError("obstacle", d, f"a {kind} has the keys {', '.join(keys)}"
                           + (f"; missing {', '.join(missing)}" if missing else "")
                           + (f"; unknown {', '.join(unknown)}" if unknown else ""))
    if kind == "circle":
        return Circle(d["center"], d["radius"])
    return Polygon(d["vertices"])


def obstacle_from_dict(d: dict) -> Circle | Polygon:
    """A :class:`Circle` or :class:`Polygon` from its dict form (ProblemError on a bad one)."""
    return _from_dict(d, None)


BASE_FRAME = "base"
"""The name that stands for the planar base's own frame (``base_mount``: at (x, y))."""


@dataclass(frozen=True)
class ClearanceFrame:
    """A disc of the robot that keeps clear of the obstacles: a point of a frame, a radius.

    Its centre is the world XY position of ``frame``'s point ``offset``; it is clear of an
    obstacle when the clearance d(p) − radius ≥ 0 (d the obstacle's signed distance).

    Attributes:
        frame: a frame of the robot, or ``"base"`` (:data:`BASE_FRAME`: the planar base's
            frame at (x, y)).
        radius: the disc's radius ρ ≥ 0 [m] (0: a point).
        offset: the point in the frame's own axes [m], (3,) (a point along a link, say).
    """

    frame: str = BASE_FRAME
    radius: float = 0.0
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self):
        if not isinstance(self.frame, str) or not self.frame:
            raise ProblemError("clearance_frames", self.frame, "frame: expected a frame name")
        try:
            radius = float(self.radius)
            offset = np.asarray(self.offset, dtype=float)
        except (TypeError, ValueError):
            raise ProblemError("clearance_frames", (self.radius, self.offset),
                               "radius and offset must be numbers") from None
        if not (math.isfinite(radius) and radius >= 0):
            raise ProblemError("clearance_frames", self.radius,
                               f"{self.frame}: the radius must be a finite number >= 0 [m]")
        if offset.shape != (3,) or not np.all(np.isfinite(offset)):
            raise ProblemError("clearance_frames", self.offset,
                               f"{self.frame}: the offset must be three finite numbers [m]")
        object.__setattr__(self, "radius", radius)
        object.__setattr__(self, "offset", tuple(float(x) for x in offset))

    @property
    def label(self) -> str:
        """``frame`` or ``frame+(ox, oy, oz)`` when it has an offset."""
        if not any(self.offset):
            return self.frame
        return f"{self.frame}+({', '.join(f'{x:g}' for x in self.offset)})"

    def to_dict(self) -> dict:
        """``{"frame": ..., "radius": ...}`` (and ``"offset"`` when it is not zero)."""
        d: dict = {"frame": self.frame, "radius": self.radius}
        if any(self.offset):
            d["offset"] = list(self.offset)
        return d
