"""The values a plan's run passes between its steps: a leg and an iterate.

A :class:`Leg` says what one run of a scheme solves (K(λ) = y_d from λ0); a scheme
(:class:`~dcji_pin.planning.schemes.base.Scheme`) runs on the planner's run state
(:class:`~dcji_pin.planning.schemes.base.Continuation`) and returns an :class:`Iterate`: λ,
its rollout and the iteration count. The state changes as the scheme runs (rollouts,
history, inverse); the leg and the iterate never do.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

if TYPE_CHECKING:
    from ...motion.rollout import Endogenous
    from ..problem import Problem

__all__ = ["Iterate", "Leg"]


def _frozen(values) -> np.ndarray:
    out = np.array(values, dtype=float)  # a copy: the leg owns its arrays
    out.flags.writeable = False
    return out


@dataclass(frozen=True, eq=False)
class Leg:
    """One leg of a plan: drive K(λ) to ``goal`` from ``lam0``.

    The plan's own leg is the problem's (y_d, λ0); a bent path has a leg to each waypoint
    and one on to y_d, a restart the straight leg from another λ0. The arrays are copies,
    read-only.

    Attributes:
        goal: y_d of the leg (r,) [output units]: the problem's goal or a waypoint y_m.
        lam0: λ0 of the leg (s,): the problem's, another start, or the previous leg's λ.
    """

    goal: np.ndarray
    lam0: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "goal", _frozen(self.goal))
        object.__setattr__(self, "lam0", _frozen(self.lam0))

    @classmethod
    def of(cls, problem: Problem) -> Leg:
        """The problem's leg: (y_d, λ0)."""
        return cls(problem.goal, problem.lam0)


class Iterate(NamedTuple):
    """Where a step of the plan ended.

    Attributes:
        lam: λ (s,).
        E: its rollout (K(λ), J(λ), R(λ) on the state's current grid).
        iteration: the index of the last iteration made to reach it (0 = λ0).
    """

    lam: np.ndarray
    E: Endogenous
    iteration: int
