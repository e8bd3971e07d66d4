"""Figures of the dynamics: the torques τ(t) of a plan, and a simulated against a planned path."""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..motion.trajectory import Trajectory
from .plots import DEFAULT_FORMATS, _finish, _new_axes

__all__ = ["plot_simulated_path", "plot_torques"]


def plot_torques(traj: Trajectory, path: str | os.PathLike | None = None,
                 ax: Axes | None = None, formats: Sequence[str] = DEFAULT_FORMATS,
                 units: Sequence[str] = ()) -> Figure:
    """The actuators' τ_i(t) against t [s] (traj.tau: (N, n_a)), one line per actuator,
    labelled by its CSV column (``units``: each τ_i's unit for the legend)."""
    fig, ax = _new_axes(ax, (6.0, 4.0))
    if traj.tau is not None:
        for i in range(traj.tau.shape[1]):
            name = traj.tau_names[i] if i < len(traj.tau_names) else f"tau_{i + 1}"
            unit = f" [{units[i]}]" if i < len(units) else ""
            ax.plot(traj.t, traj.tau[:, i], label=name + unit)
        ax.legend(loc="best", fontsize="small")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("τ(t) [N, N·m]")
    ax.grid(True, alpha=0.3)
    return _finish(fig, path, formats)


def plot_simulated_path(planned: np.ndarray, simulated: np.ndarray,
                        path: str | os.PathLike | None = None, ax: Axes | None = None,
                        formats: Sequence[str] = DEFAULT_FORMATS) -> Figure:
    """The XY path of the plan (planned (N, 2) [m]) and of its simulation under the plan's
    torques (simulated (N, 2) [m])."""
    fig, ax = _new_axes(ax, (5.0, 5.0))
    ax.plot(planned[:, 0], planned[:, 1], "-", lw=3, alpha=0.5, label="planned")
    ax.plot(simulated[:, 0], simulated[:, 1], "k--", lw=1, label="simulated (τ open loop)")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return _finish(fig, path, formats)
