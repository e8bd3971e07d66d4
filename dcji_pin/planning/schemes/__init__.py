"""The continuation schemes that follow the flow λ' = −γ J#(λ) (K(λ) − y_d) to its limit.

Each scheme is one module with a function ``run(ctx) -> (λ, Endogenous at λ, iterations)``
on a :class:`~dcji_pin.planning.schemes.base.Continuation` (the rollout, the inverse, the history,
the checks):

``homotopy`` (default)
    :mod:`dcji_pin.planning.schemes.homotopy`: the flow in s = 1 − e^{−γθ}, predictor–corrector;
    on a stiff flow (cond R(λ0) > ``stiff_condition``) the linearly implicit steps of
    :mod:`dcji_pin.planning.schemes.stiff`.
``flow``
    :mod:`dcji_pin.planning.schemes.flow`: an adaptive integration of the flow in θ, then Newton.
``euler``
    :mod:`dcji_pin.planning.schemes.euler`: the paper's fixed step γΔθ.
"""

from __future__ import annotations

from collections.abc import Callable

from . import euler, flow, homotopy
from .base import Continuation, IterationRecord, ProgressFn

__all__ = ["SCHEME_RUN", "Continuation", "IterationRecord", "ProgressFn"]

SCHEME_RUN: dict[str, Callable] = {"homotopy": homotopy.run, "flow": flow.run,
                                   "euler": euler.run}
"""Scheme name → its ``run`` function (the names of :data:`dcji_pin.planning.options.SCHEMES`)."""
