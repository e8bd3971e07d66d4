"""A planned motion sampled on a time grid: t, named coordinates c(t), controls u(t).

This is the exchange format between the rollout, the metrics, the plots, the viewer and the
result files (CSV with columns ``t, <coordinate names>, <input names>``; the input names are
the model file's ``[[inputs]] name``, else the joint or ``frame.component``).
"""

from __future__ import annotations

import json
import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["Trajectory"]


def _result_inputs(path: Path) -> int | None:
    """The number of inputs that a results.json beside ``path`` gives for it, if any."""
    meta = path.parent / "results.json"
    try:
        data = json.loads(meta.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("trajectory") != path.name:
        return None
    inputs = data.get("inputs")
    if isinstance(inputs, list) and all(isinstance(n, str) for n in inputs):
        return len(inputs)
    return None

_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_U_COLUMN = re.compile(r"u\d+")
_TAU_COLUMN = re.compile(r"tau_\w+")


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
        tau: the actuators' forces and torques τ(t) [N, N·m], (N, n_a), when the model has
            actuators (:mod:`dcji_pin.dynamics`), else None.
        tau_names: their CSV columns ``tau_<actuator>`` (n_a,), written after the inputs.
    """

    t: np.ndarray
    c: np.ndarray
    u: np.ndarray
    coordinate_names: tuple[str, ...]
    input_names: tuple[str, ...]
    cdot: np.ndarray | None = None
    tau: np.ndarray | None = None
    tau_names: tuple[str, ...] = ()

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
    def input_labels(self) -> list[str]:
        """The input columns' names (m,): input i's name when it is a bare identifier
        (``[[inputs]] name = "v"``), else ``u<i>``.

        An input without a name is labelled by its joint (a coordinate's name too) or by
        ``frame.component``: those columns stay u1, u2, ... as do names that are missing,
        repeated, a coordinate's or a torque column's (``tau_...``).
        """
        m = self.u.shape[1]
        names = list(self.input_names)[:m]
        names += [""] * (m - len(names))
        taken = {"t", *self.coordinate_names}
        out: list[str] = []
        for i, n in enumerate(names):
            ok = (_IDENTIFIER.fullmatch(n) and n not in taken and n not in out
                  and not _TAU_COLUMN.fullmatch(n))
            out.append(n if ok and not _U_COLUMN.fullmatch(n) else f"u{i + 1}")
        return out

    @property
    def header(self) -> list[str]:
        """CSV header: t, coordinate names, input names (:attr:`input_labels`), then the
        torque columns (:attr:`tau_names`) when there are torques."""
        return ["t", *self.coordinate_names, *self.input_labels, *self._tau_columns]

    @property
    def _tau_columns(self) -> list[str]:
        return list(self.tau_names) if self.tau is not None else []

    def to_csv(self, path: str | Path, coordinate_names: list[str] | None = None) -> None:
        """Write the CSV (``coordinate_names`` renames the coordinate columns)."""
        names = list(coordinate_names or self.coordinate_names)
        header = ["t", *names, *self.input_labels, *self._tau_columns]
        parts = [self.t, self.c, self.u] + ([self.tau] if self.tau is not None else [])
        table = np.column_stack(parts)
        np.savetxt(path, table, delimiter=",", header=",".join(header), comments="",
                   fmt="%.17g")

    @classmethod
    def from_csv(cls, path: str | Path, input_names: tuple[str, ...] | None = None,
                 n_inputs: int | None = None) -> Trajectory:
        """Read a CSV written by :meth:`to_csv`.

        The last m columns are the inputs: m = len(input_names) or ``n_inputs`` when given;
        else, for the CSV of a result folder (a ``results.json`` beside it whose
        ``"trajectory"`` names this file), the number of its ``"inputs"``; else the trailing
        columns named u1, u2, ... (a CSV with named input columns needs one of these). The
        trailing columns named ``tau_...`` (after the inputs) are the torques.

        Raises:
            ValueError: the file is not such a CSV, or has fewer columns than t and m inputs.
        """
        path = Path(path)
        with path.open() as fh:
            header = fh.readline().strip().split(",")
        with warnings.catch_warnings():  # a CSV without rows: refused below, no warning
            warnings.simplefilter("ignore", UserWarning)
            table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        n_tau = 0  # the torque columns, last
        while (table.shape[1] == len(header) and n_tau < len(header) - 1
               and _TAU_COLUMN.fullmatch(header[len(header) - 1 - n_tau])):
            n_tau += 1
        keep = len(header) - n_tau
        tau_names, tau = tuple(header[keep:]), (table[:, keep:] if n_tau else None)
        header, table = header[:keep], table[:, :keep]
        if input_names is not None:
            nu = len(input_names)
        elif n_inputs is not None:
            nu = int(n_inputs)
        elif (found := _result_inputs(path)) is not None:
            nu = found
        else:
            nu = 0
            while nu < len(header) - 1 and _U_COLUMN.fullmatch(header[len(header) - 1 - nu]):
                nu += 1
        if nu < 0 or len(header) < 1 + nu or table.shape[1] != len(header):
            raise ValueError(f"{len(header)} columns ({', '.join(header)}), {table.shape[1]} "
                             f"values a row, {nu} inputs")
        names = tuple(header[1:len(header) - nu])
        t, c, u = table[:, 0], table[:, 1:1 + len(names)], table[:, 1 + len(names):]
        inputs = tuple(input_names) if input_names is not None else tuple(
            header[len(header) - nu:])
        return cls(t, c, u, names, inputs, tau=tau, tau_names=tau_names if n_tau else ())
