"""The continuation schemes that follow the flow λ' = −γ J#(λ) (K(λ) − y_d) to its limit.

Each scheme is a :class:`~dcji_pin.planning.schemes.base.Scheme`: ``run(state, leg) ->
Iterate`` on the planner's run state (:class:`~dcji_pin.planning.schemes.base.Continuation`:
the rollout, the inverse, the history, the checks) along a
:class:`~dcji_pin.planning.schemes.values.Leg` (goal and λ0); each module keeps a function
``run(state, leg=None)`` for the plan's own leg:

``homotopy`` (default)
    :class:`~dcji_pin.planning.schemes.homotopy.Homotopy`: the flow in s = 1 − e^{−γθ},
    predictor–corrector; on a stiff flow (cond R(λ0) > ``stiff_condition``) the linearly
    implicit steps of :class:`~dcji_pin.planning.schemes.stiff.Stiff`.
``flow``
    :class:`~dcji_pin.planning.schemes.flow.Flow`: an adaptive integration of the flow in θ,
    then Newton.
``euler``
    :class:`~dcji_pin.planning.schemes.euler.Euler`: the paper's fixed step γΔθ.
"""

from __future__ import annotations

from .base import Continuation, IterationRecord, ProgressFn, Scheme
from .euler import Euler
from .flow import Flow
from .homotopy import Homotopy
from .stiff import Stiff
from .values import Iterate, Leg

__all__ = [
           "SCHEME_RUN",
           "Continuation",
           "Euler",
           "Flow",
           "Homotopy",
           "Iterate",
           "IterationRecord",
           "Leg",
           "ProgressFn",
           "Scheme",
           "Stiff",
]

SCHEME_RUN: dict[str, Scheme] = {"homotopy": Homotopy(), "flow": Flow(), "euler": Euler()}
"""Scheme name → its :class:`~dcji_pin.planning.schemes.base.Scheme` (the names of
:data:`dcji_pin.planning.options.SCHEMES`)."""
