"""The scene's camera: a view from above at an angle that keeps given points in sight."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["ASPECT", "CAMERA_FOV", "Camera", "view_axes"]

CAMERA_FOV = 40.0
"""Vertical field of view the scene sets on meshcat's camera [deg] (meshcat's own: 75°; a
narrower one foreshortens less, closer to a plan drawing)."""

ASPECT = 4 / 3
"""Width / height of the view the camera is framed for (a landscape browser window)."""


def view_axes(elevation: float, azimuth: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(forward f, right r, up u) of a camera at (elevation, azimuth) [deg], world frame."""
    el, az = math.radians(elevation), math.radians(azimuth)
    f = -np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    r = np.array([-math.sin(az), math.cos(az), 0.0])
    return f, r, np.cross(r, f)


@dataclass(frozen=True)
class Camera:
    """Where the viewer looks from, in the world frame.

    Attributes:
        target: the point looked at (and orbited about) [m], (3,).
        position: the eye [m], (3,).

    meshcat 0.3.2 always orbits the scene origin, so the scene is drawn translated by
    -target (:mod:`dcji_pin.display.viewer.scene`): what is seen is the world as it is, centred on
    ``target``.
    """

    target: tuple[float, float, float]
    position: tuple[float, float, float]

    @classmethod
    def framing(cls, points: np.ndarray, elevation: float = 55.0, azimuth: float = -90.0,
                aspect: float = ASPECT) -> Camera:
        """The nearest camera at (elevation, azimuth) that keeps every point in view.

        With a vertical field of view of :data:`CAMERA_FOV` and a view ``aspect`` =
        width / height, each point p satisfies |(p - eye)·r| <= tan(fov_x/2) (p - eye)·f and
        likewise for the up axis u, with 12 % to spare; the target is moved in the view plane
        (from the bounding box's centre) so that the points' picture is centred.

        Args:
            points: world points [m], (K, 3) (or (K, 2): z = 0).
            elevation: the eye's elevation above the ground plane [deg] (0 < el < 90).
            azimuth: the eye's direction about z, from +x [deg] (-90: x to the right,
                y away from the viewer, as in a plan drawing).
            aspect: the view's width / height.
        """
        pts = np.asarray(points, dtype=float)
        pts = pts.reshape(-1, pts.shape[-1]) if pts.ndim else pts.reshape(0, 3)
        if pts.shape[-1] == 2:
            pts = np.column_stack([pts, np.zeros(len(pts))])
        if pts.size == 0 or pts.shape[1] != 3 or not np.all(np.isfinite(pts)):
            raise ValueError("Camera.framing needs finite points, (K, 3) with K >= 1")
        if not 0.0 < elevation < 90.0:
            raise ValueError(f"elevation must be in (0, 90) degrees, got {elevation}")
        f, r, u = view_axes(elevation, azimuth)
        ty = 0.88 * math.tan(math.radians(CAMERA_FOV / 2))  # 12 % of the view to spare
        tx = ty * aspect
        size = float(np.max(np.ptp(pts, axis=0)))
        centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
        for _ in range(4):  # fit the distance, then centre the picture, and again
            q = pts - centre
            need = np.maximum(np.abs(q @ r) / tx, np.abs(q @ u) / ty) - q @ f
            distance = max(float(need.max()), 0.25 * size, 0.2)
            depth = distance + q @ f
            x, y = (q @ r) / (depth * tx), (q @ u) / (depth * ty)  # in [-1, 1] when in view
            centre = centre + distance * (0.5 * (x.min() + x.max()) * tx * r
                                          + 0.5 * (y.min() + y.max()) * ty * u)
        q = pts - centre
        need = np.maximum(np.abs(q @ r) / tx, np.abs(q @ u) / ty) - q @ f
        distance = max(float(need.max()), 0.25 * size, 0.2)
        eye = centre - distance * f
        return cls(tuple(float(v) for v in centre), tuple(float(v) for v in eye))
