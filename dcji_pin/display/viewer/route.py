"""A global route on the meshcat page: OMPL's route of the base, dashed on the ground.

The route's XY points (:func:`dcji_pin.display.plots_route.route_points` of a plan's strategy) are
cut into dashes (:func:`dashes`) and drawn as one ``LineSegments`` node,
``motions/<k>/route``, just above the ground, in the figures' grey.
"""

from __future__ import annotations

import numpy as np

from ..plots_route import ROUTE_COLOR

__all__ = ["dashes", "draw_route"]


def dashes(points, dash: float, z: float = 0.0) -> np.ndarray:
    """The dashes of a polyline (n, ≥ 2) [m]: segment end points (2K, 3) at height z, each
    dash ``dash`` long with a gap as long after it (the last dash may be shorter)."""
    P = np.asarray(points, dtype=float)[:, :2]
    s = np.r_[0.0, np.cumsum(np.hypot(*np.diff(P, axis=0).T))]
    if s[-1] <= 0 or dash <= 0:
        return np.zeros((0, 3))
    starts = np.arange(0.0, s[-1], 2 * dash)
    ends = np.minimum(starts + dash, s[-1])
    a = np.column_stack([np.interp(starts, s, P[:, 0]), np.interp(starts, s, P[:, 1])])
    b = np.column_stack([np.interp(ends, s, P[:, 0]), np.interp(ends, s, P[:, 1])])
    out = np.empty((2 * len(a), 3))
    out[0::2, :2], out[1::2, :2] = a, b
    out[:, 2] = z
    return out


def draw_route(vis, g, node: str, points, dash: float, z: float) -> None:
    """Draw a route's dashes under ``node`` (meshcat geometry module ``g``)."""
    seg = dashes(points, dash, z)
    if len(seg):
        color = int("".join(f"{round(255 * c):02x}" for c in ROUTE_COLOR), 16)
        vis[node].set_object(g.LineSegments(g.PointsGeometry(seg.T),
                                            g.LineBasicMaterial(color=color)))
