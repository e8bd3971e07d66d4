"""A planned motion sampled on a time grid: t, named coordinates c(t), controls u(t).

This is the exchange format between the rollout, the metrics, the plots, the viewer and the
result files (CSV with columns ``t, <coordinate names>, u1..um``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["Trajectory"]


@dataclass(frozen=True)
class Trajectory:
    """A motion on a time grid.

    Attributes:
        t: times [s], (N,), increasing, t[0] = 0, t[-1] = T.
        c: named coordinates, (N, nv): x [m], y [m], theta [rad] (continuous) for a planar
            base, then one angle [rad] or length [m] per joint; continuous joints unwrapped.
        u: controls u(t) = P(t) λ, (N, m), in the units of the model's inputs.
        coordinate_names: names of the columns of c, (nv,).
        input_names: names of the columns of u, (m,).
        cdot: velocities ċ(t) = G(q(t)) u(t), (N, nv), when known (the rollout knows them;
            a trajectory read back from CSV does not).
    """

    t: np.ndarray
    c: np.ndarray
    u: np.ndarray
    coordinate_names: tuple[str, ...]
    input_names: tuple[str, ...]
    cdot: np.ndarray | None = None

    @property
    def xy(self) -> np.ndarray:
        """The base's XY path, (N, 2) (requires coordinates named x and y)."""
        ix = self.coordinate_names.index("x")
        iy = self.coordinate_names.index("y")
        return self.c[:, [ix, iy]]

    def column(self, name: str) -> np.ndarray:
        """One coordinate's samples, (N,)."""
        return self.c[:, self.coordinate_names.index(name)]

    @property
    def header(self) -> list[str]:
        """CSV header: t, coordinate names, u1..um."""
        return ["t", *self.coordinate_names, *[f"u{i + 1}" for i in range(self.u.shape[1])]]

    def to_csv(self, path: str | Path, coordinate_names: list[str] | None = None) -> None:
        """Write the CSV (``coordinate_names`` renames the coordinate columns)."""
        names = list(coordinate_names or self.coordinate_names)
        header = ["t", *names, *[f"u{i + 1}" for i in range(self.u.shape[1])]]
        table = np.column_stack([self.t, self.c, self.u])
        np.savetxt(path, table, delimiter=",", header=",".join(header), comments="",
                   fmt="%.17g")

    @classmethod
    def from_csv(cls, path: str | Path, input_names: tuple[str, ...] | None = None) -> Trajectory:
        """Read a CSV written by :meth:`to_csv`."""
        path = Path(path)
        with path.open() as fh:
            header = fh.readline().strip().split(",")
        table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        nu = sum(1 for h in header if h.startswith("u") and h[1:].isdigit())
        names = tuple(header[1:len(header) - nu])
        t, c, u = table[:, 0], table[:, 1:1 + len(names)], table[:, 1 + len(names):]
        inputs = input_names or tuple(header[len(header) - nu:])
        return cls(t, c, u, names, tuple(inputs))
