"""Path metrics of a planned motion (paper, Tables 1 and 2).

* curve length: the length of the body's XY path (the straight segment from (0, 0) to
  (0.5, 0.5) gives √2/2 ≈ 0.707);
* area between the XY path and the segment from start to goal, two ways:
  ``area_signed`` — the shoelace area of the closed polygon path + segment back to the start
  (lobes on opposite sides of the segment cancel), and ``area_lobes`` — the sum of the absolute
  areas of the lobes into which the segment cuts that region (lobes never cancel).

When the trajectory carries velocities ċ (the rollout's), the path is refined between the
nodes by cubic Hermite interpolation (fourth-order accurate) before the polygon formulas are
applied; otherwise the node polyline is used.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .trajectory import Trajectory

__all__ = ["area_lobes", "area_signed", "metrics", "path_length", "refine_xy"]

REFINE = 16
"""Sub-samples per step of the Hermite refinement."""


def refine_xy(traj: Trajectory, refine: int = REFINE) -> np.ndarray:
    """The XY path, refined by cubic Hermite interpolation when velocities are known. (M, 2)."""
    xy = traj.xy
    if traj.cdot is None or refine <= 1:
        return xy
    ix = traj.coordinate_names.index("x")
    iy = traj.coordinate_names.index("y")
    dxy = traj.cdot[:, [ix, iy]]
    h = np.diff(traj.t)[:, None, None]  # (N-1, 1, 1)
    s = np.linspace(0.0, 1.0, refine, endpoint=False)[None, :, None]  # (1, k, 1)
    h00 = 2 * s**3 - 3 * s**2 + 1
    h10 = s**3 - 2 * s**2 + s
    h01 = -2 * s**3 + 3 * s**2
    h11 = s**3 - s**2
    p0, p1 = xy[:-1, None, :], xy[1:, None, :]
    m0, m1 = dxy[:-1, None, :], dxy[1:, None, :]
    pts = h00 * p0 + h10 * h * m0 + h01 * p1 + h11 * h * m1  # (N-1, k, 2)
    return np.vstack([pts.reshape(-1, 2), xy[-1:]])


def path_length(xy: np.ndarray) -> float:
    """Length of a polyline (M, 2) [m]."""
    return float(np.sum(np.linalg.norm(np.diff(xy, axis=0), axis=1)))


def _shoelace(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def area_signed(xy: np.ndarray) -> float:
    """Signed area [m²] enclosed by the path and the segment from its end back to its start."""
    return _shoelace(xy)


def area_lobes(xy: np.ndarray) -> float:
    """Sum of |area| [m²] of the lobes between the path and the start–goal segment.

    The path is cut where it crosses the line through start and goal; each piece, closed
    along that line, is one lobe.
    """
    a, b = xy[0], xy[-1]
    chord = b - a
    length = np.linalg.norm(chord)
    if length == 0.0:
        return abs(_shoelace(xy))
    n = np.array([-chord[1], chord[0]]) / length
    d = (xy - a) @ n  # signed distance to the line
    pieces: list[np.ndarray] = []
    current = [xy[0]]
    for i in range(1, len(xy)):
        if d[i - 1] * d[i] < 0.0:  # strict crossing between i-1 and i
            w = d[i - 1] / (d[i - 1] - d[i])
            cross = xy[i - 1] + w * (xy[i] - xy[i - 1])
            current.append(cross)
            pieces.append(np.array(current))
            current = [cross]
        current.append(xy[i])
    pieces.append(np.array(current))
    return float(sum(abs(_shoelace(p)) for p in pieces if len(p) >= 3))


def metrics(traj: Trajectory, refine: int = REFINE) -> dict[str, float]:
    """Length [m], signed area and lobe area [m²] of a trajectory's XY path."""
    xy = refine_xy(traj, refine)
    return {"length": path_length(xy), "area_signed": area_signed(xy),
            "area_lobes": area_lobes(xy)}
