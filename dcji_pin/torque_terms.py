"""The torques as planning terms: the effort bounds |τ_i(t)| ≤ τ_max,i of the constraint stage
and the torque objective ∫ τᵀ W τ dt of ``--optimize torque``, with exact gradients.

τ(t) = τ(q(t), u(t), u̇(t)) (eq. 23) depends on u̇ = Ṗ(t) λ too, so these terms are
running costs *with rates* (``uses_rates``): :func:`dcji_pin.functional.values_of` gives them
u̇ at the nodes and adds Σ_n w_n ∂ℓ/∂u̇|_n Ṗ(t_n) to the gradient. ∂τ/∂c, ∂τ/∂u and ∂τ/∂u̇
are exact (:mod:`dcji_pin.dynamics_derivatives`).
"""

from __future__ import annotations

import numpy as np

from .actuators import actuators_of
from .dynamics import ReducedDynamics
from .dynamics_derivatives import torque_derivatives
from .errors import ProblemError
from .functional import RunningCost
from .state_constraints.terms import Constraint

__all__ = ["EffortBound", "TorqueCost", "effort_bounds", "effort_constraints",
           "torques_and_derivatives"]


def torques_and_derivatives(system, q: np.ndarray, u: np.ndarray, udot: np.ndarray):
    """τ (n, n_a), ∂τ/∂c (n, n_a, nv), ∂τ/∂u (n, n_a, m), ∂τ/∂u̇ (n, n_a, m) at n samples."""
    td = torque_derivatives(system)
    parts = [td.at(qi, ui, udi) for qi, ui, udi in zip(q, u, udot, strict=True)]
    return tuple(np.array([p[k] for p in parts]) for k in range(4))


class EffortBound(Constraint):
    """s = τ_max,i − |τ_i(t)| [N or N·m]: actuator i within its effort limit.

    Args:
        system: the system.
        basis: the problem's control basis (for u̇ where only u is given).
        index: the actuator's index.
        limit: τ_max,i > 0.
        margin: the required slack, as a fraction of τ_max,i.
    """

    kind = "effort"
    uses_rates = True

    def __init__(self, system, basis, index: int, limit: float, margin: float):
        act = actuators_of(system)
        self.basis, self.index, self.limit = basis, int(index), float(limit)
        self.label = act.names[index]
        self.unit = act.units[index]
        self.scale = self.limit
        self.required = float(margin) * self.limit
        self.name = f"|tau_{self.label}| <= {self.limit:g} {self.unit}"

    def _rates(self, t: np.ndarray, u: np.ndarray) -> np.ndarray:
        """u̇ at samples where only u = f(t) Λᵀ is given: Λ from the samples (exact when they
        number at least k and f(t) has full column rank), then Ṗ(t) λ."""
        f = self.basis.functions(t)
        if len(t) < self.basis.k or np.linalg.matrix_rank(f) < self.basis.k:
            raise ProblemError("effort_limits", len(t), f"the torques need u' = dP/dt lam, "
                                                        f"at least {self.basis.k} samples")
        Lam_T = np.linalg.lstsq(f, u, rcond=None)[0]  # (k, m)
        return self.basis.rates(t) @ Lam_T

    def slack(self, system, t, c, q, u, derivatives=True):
        s, s_c, s_u, _ = self.slack_rates(system, t, c, q, u, self._rates(t, u), derivatives)
        return s, s_c, s_u

    def slack_rates(self, system, t, c, q, u, udot, derivatives=True):
        """(s, ∂s/∂c, ∂s/∂u, ∂s/∂u̇) at the samples (derivatives: None if not asked)."""
        i = self.index
        if not derivatives:
            dyn = ReducedDynamics(system)
            tau = dyn.along(np.asarray(t), np.asarray(q), u, udot).tau[:, i]
            return self.limit - np.abs(tau), None, None, None
        tau, tau_c, tau_u, tau_ud = torques_and_derivatives(system, q, u, udot)
        sign = -np.sign(tau[:, i])[:, None]
        return (self.limit - np.abs(tau[:, i]), sign * tau_c[:, i], sign * tau_u[:, i],
                sign * tau_ud[:, i])

    def describe(self) -> dict:
        return {**super().describe(), "actuator": self.label, "effort_max": self.limit}


class TorqueCost(RunningCost):
    """C(λ) = ∫₀ᵀ τᵀ W τ dt [N²·m²·s for torques]: ℓ = τᵀ W τ, W = diag(weights) (default I).

    Args:
        weights: W's diagonal (n_a,), or None for the identity.
    """

    name = "torque"
    uses_rates = True

    def __init__(self, weights=None):
        self.weights = None if weights is None else np.asarray(weights, dtype=float)

    def terms(self, system, t, c, q, u):
        """Raises ProblemError: the torques need u̇ (use :meth:`rate_terms`)."""
        raise ProblemError("optimize", self.name, "the torque cost needs u' = dP/dt lam: "
                                                  "evaluate it through values_of")

    def rate_terms(self, system, t, c, q, u, udot):
        """(ℓ (n,), ∂ℓ/∂c (n, nv), ∂ℓ/∂u (n, m), ∂ℓ/∂u̇ (n, m)) at the nodes."""
        tau, tau_c, tau_u, tau_ud = torques_and_derivatives(system, q, u, udot)
        w = np.ones(tau.shape[1]) if self.weights is None else self.weights
        if w.shape != (tau.shape[1],):
            raise ProblemError("torque_weights", w.tolist(),
                               f"expected {tau.shape[1]} weights, one per actuator")
        Wt = tau * w  # (n, n_a)
        ell = np.einsum("na,na->n", tau, Wt)
        return (ell, 2.0 * np.einsum("na,nav->nv", Wt, tau_c),
                2.0 * np.einsum("na,nam->nm", Wt, tau_u),
                2.0 * np.einsum("na,nam->nm", Wt, tau_ud))


def effort_bounds(system, spec, effort_limits, effort_max) -> tuple[bool, np.ndarray | None]:
    """(effort_limits, effort_max) of a problem, validated (see ``Problem.from_system``).

    Raises:
        ProblemError: effort limits asked for a system without actuators or without any
            finite bound, or effort_max of the wrong size or not > 0.
    """
    if effort_limits is None:
        effort_limits = bool(spec.effort_limits) if spec is not None else False
    if not isinstance(effort_limits, (bool, np.bool_)):
        raise ProblemError("effort_limits", effort_limits, "must be true or false")
    if effort_max is None and spec is not None:
        effort_max = spec.effort_max
    act = actuators_of(system)
    if effort_max is not None:
        try:
            effort_max = np.asarray(effort_max, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ProblemError("effort_max", effort_max, "expected numbers") from None
        if effort_max.shape != (act.n,) or act.n == 0:
            raise ProblemError("effort_max", effort_max.tolist(),
                               f"expected {act.n} bounds, one per actuator "
                               f"({', '.join(act.names) or 'none'})")
        if np.any(np.isnan(effort_max)) or not np.all(effort_max > 0):
            raise ProblemError("effort_max", effort_max.tolist(), "every bound must be > 0 "
                                                                  "(inf: none)")
    if not effort_limits:
        return False, effort_max
    if act.n == 0:
        raise ProblemError("effort_limits", True, "the model file has no [[actuators]]")
    bounds = act.effort_limits if effort_max is None else effort_max
    if not np.any(np.isfinite(bounds)):
        raise ProblemError("effort_limits", True, "no actuator has an effort limit (the "
                                                  "URDF's <limit effort>, or effort_max)")
    return True, np.asarray(bounds, dtype=float)


def effort_constraints(problem) -> list[EffortBound]:
    """One :class:`EffortBound` per actuator with a finite bound (none without
    ``effort_limits``)."""
    if not getattr(problem, "effort_limits", False):
        return []
    return [EffortBound(problem.system, problem.basis, i, b, problem.margin)
            for i, b in enumerate(problem.effort_max) if np.isfinite(b)]
