"""The values a plan's run passes between its steps: a leg, an iterate, the scheme between them.

A :class:`Leg` says what one run of a scheme solves (K(λ) = y_d from λ0); a :class:`Scheme`
runs on the planner's run state (:class:`~dcji_pin.planning.schemes.base.Continuation`) and
returns an :class:`Iterate`: λ, its rollout and the iteration count. The state changes as
the scheme runs (rollouts, history, inverse); the leg and the iterate never do.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar, NamedTuple

import numpy as np

if TYPE_CHECKING:
    from ...motion.rollout import Endogenous
    from ..problem import Problem
    from .base import Continuation

__all__ = ["Iterate", "Leg", "Scheme"]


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


class Scheme(ABC):
    """A continuation scheme: from a leg's λ0 to λ with K(λ) = the leg's goal.

    ``run`` starts at ``leg.lam0`` (:meth:`Continuation.start
    <dcji_pin.planning.schemes.base.Continuation.start>`), records every iteration in the
    state's history and ends when ‖K(λ) − goal‖ < ``tol``, or raises a
    :class:`~dcji_pin.errors.PlanningError`.
    """

    name: ClassVar[str]
    """The scheme's name (:data:`dcji_pin.planning.options.SCHEMES`)."""

    @abstractmethod
    def run(self, state: Continuation, leg: Leg) -> Iterate:
        """Follow the scheme on ``state`` (its rollout, inverse and checks) along ``leg``."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"
