"""The alternatives to the straight output path after a failure, and how a plan was found.

After the scheme fails on the straight segment from K(λ0) to y_d, the planner
(:func:`dcji_pin.planning.planner.plan`) tries :func:`alternatives` in turn: bent paths
through a waypoint y_m (a corner of the box from K(λ0) to y_d, :func:`corner`, or a seeded
random point, :func:`waypoint`) and the straight path from other, seeded starts
(:func:`moving_start`). Each is an :class:`Alternative`; the plan's :class:`Strategy` says
which path produced it (results.json's ``strategy``, :meth:`Strategy.to_dict`).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

__all__ = ["Alternative", "Strategy", "alternatives", "corner", "corner_subsets",
           "moving_start", "waypoint"]


def waypoint(y0: np.ndarray, goal: np.ndarray, seed: int, k: int) -> np.ndarray:
    """The k-th random waypoint (k = 1, 2, …) of a bent output path from y0 to y_d, (r,).

    y_m = y0 + ½ (y_d − y0) + ‖y_d − y0‖ ξ_k, ξ_k ~ U(−1, 1)^r from
    ``numpy.random.default_rng([seed, k])``: the midpoint, moved by up to the whole distance
    in each output component (reproducible; the scale's reason: docs, "Design").
    """
    xi = np.random.default_rng([seed, k]).uniform(-1.0, 1.0, goal.size)
    return y0 + 0.5 * (goal - y0) + float(np.linalg.norm(goal - y0)) * xi


def corner(y0: np.ndarray, goal: np.ndarray, k: int) -> np.ndarray:
    """The k-th corner waypoint (k = 1, …, 2^r − 2) of a staircase path from y0 to y_d, (r,).

    A corner of the box spanned by y0 and y_d: y_m = y0 + D_k (y_d − y0), D_k = diag(d),
    d ∈ {0, 1}^r the k-th of the subsets of output components that move first, in the
    order of :func:`corner_subsets` (for a base pose (x, y, θ): first (y, θ) then x, ...).
    The path moves those components to their goal values and then the others.
    """
    d = np.zeros(goal.size, dtype=bool)
    d[list(corner_subsets(goal.size)[k - 1])] = True
    return np.where(d, goal, y0).astype(float)


def corner_subsets(r: int) -> list[tuple[int, ...]]:
    """The proper, non-empty subsets of the r output components, in the order tried: the
    largest first and, among equal sizes, the later components first (r = 3: (1, 2), (0, 2),
    (0, 1), (2,), (1,), (0,))."""
    return [c for n in range(r - 1, 0, -1)
            for c in reversed(list(itertools.combinations(range(r), n)))]


def moving_start(lam0: np.ndarray, delta: float, seed: int, k: int,
                 scale: np.ndarray | None = None) -> np.ndarray:
    """The k-th other start (k = 1, 2, …) of a restart, (s,): λ0 + δ ξ_k, ξ_k ~ N(0, I_s)
    from ``numpy.random.default_rng([seed, 100 + k])`` (a stream apart from the start-at-rest
    rule's), δ = ``restart_perturbation``: the robot starts with another motion. ``scale``
    (s,): ξ_k scaled entry by entry (:attr:`Problem.lam_scale`; None: 1)."""
    xi = np.random.default_rng([seed, 100 + k]).standard_normal(lam0.size)
    return lam0 + delta * (xi if scale is None else scale * xi)


@dataclass(frozen=True, eq=False)
class Alternative:
    """One alternative to the straight path: a bent path through ``waypoint`` or the
    straight path from another start ``lam0`` (exactly one of them is set).

    Attributes:
        label: its name ("corner (1, 2)", "waypoint 1", "start 3").
        waypoint: y_m (r,) [output units] of a bent path, or None.
        lam0: the other start λ0 + δ ξ_k (s,), or None.
    """

    label: str
    waypoint: np.ndarray | None = None
    lam0: np.ndarray | None = None

    def __post_init__(self) -> None:
        if (self.waypoint is None) == (self.lam0 is None):
            raise ValueError("an Alternative has a waypoint or a lam0, not both or neither")

    @property
    def bent(self) -> bool:
        """Whether it is a bent path (through :attr:`waypoint`)."""
        return self.waypoint is not None

    def describe(self, delta: float) -> str:
        """What it tries, for the plan's events (δ = ``restart_perturbation``)."""
        if self.bent:
            return (f"bent path through the {self.label} "
                    f"{np.array2string(self.waypoint, precision=4)}")
        return (f"restart from another start, lam0 + {delta:g} xi_{self.label.split()[1]} "
                f"({self.label})")


def alternatives(y0: np.ndarray, goal: np.ndarray, lam0: np.ndarray, seed: int, delta: float,
                 count: int, scale: np.ndarray | None = None) -> list[Alternative]:
    """The first ``count`` alternatives to the straight path, in the order tried.

    The order: a corner (:func:`corner`), a moving start (:func:`moving_start`), the next
    corner, the next start, … until the 2^r − 2 corners are used; then random waypoints
    (:func:`waypoint`) and starts in turn.
    """
    corners = [(f"corner {c}", corner(y0, goal, k))
               for k, c in enumerate(corner_subsets(goal.size), 1)]
    out: list[Alternative] = []
    k = 0
    while len(out) < count:
        k += 1
        if k <= len(corners):
            label, y_m = corners[k - 1]
        else:
            label, y_m = f"waypoint {k - len(corners)}", waypoint(y0, goal, seed,
                                                                   k - len(corners))
        out.append(Alternative(label, waypoint=y_m))
        out.append(Alternative(f"start {k}", lam0=moving_start(lam0, delta, seed, k, scale)))
    return out[:count]


@dataclass(frozen=True, eq=False)
class Strategy:
    """How a plan was found (results.json's ``strategy``, :meth:`to_dict`).

    Attributes:
        path: "straight" (the scheme on the straight output segment), "waypoint" (a bent
            path), "restart" (the straight path from a moving start), "global" (along a
            global route) or "optimize_from_start" (the optimum reached from λ0 without a
            plain plan).
        waypoint: a bent path's y_m (r,), and ``lam_waypoint`` the λ (s,) that reached it.
        alternative: the :class:`Alternative`'s label, and ``attempts`` the paths that
            failed before it (dicts: ``path``, ``failure``, ``message``, ``rollouts``).
        coarse_steps: the coarse grid of an optimisation on two grids.
        lam0: the λ0 the plan's first leg started from (after the start-at-rest rule).
    """

    path: str
    waypoint: np.ndarray | None = None
    lam_waypoint: np.ndarray | None = None
    alternative: str | None = None
    attempts: list[dict] | None = None
    coarse_steps: int | None = None
    lam0: np.ndarray | None = None

    def __post_init__(self) -> None:
        for name in ("waypoint", "lam_waypoint", "lam0"):   # copies: what the plan found
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, np.array(value, dtype=float))

    def to_dict(self) -> dict:
        """The JSON-ready record: ``path`` and the fields that are set, in their order."""
        out: dict = {"path": self.path}
        if self.waypoint is not None:
            out["waypoint"] = self.waypoint.tolist()
        if self.lam_waypoint is not None:
            out["lam_waypoint"] = self.lam_waypoint.tolist()
        if self.alternative is not None:
            out["alternative"] = self.alternative
        if self.attempts is not None:
            out["attempts"] = self.attempts
        if self.coarse_steps is not None:
            out["coarse_steps"] = self.coarse_steps
        if self.lam0 is not None:
            out["lam0"] = self.lam0.tolist()
        return out
