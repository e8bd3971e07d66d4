"""The torque objective ∫ τᵀ W τ dt of ``--optimize torque``, with its exact gradient.

τ(t) = τ(q(t), u(t), u̇(t)) (eq. 23) depends on u̇ = Ṗ(t) λ too, so these terms are
running costs *with rates* (``uses_rates``): :func:`dcji_pin.motion.costs.values_of` gives them
u̇ at the nodes and adds Σ_n w_n ∂ℓ/∂u̇|_n Ṗ(t_n) to the gradient. ∂τ/∂c, ∂τ/∂u and ∂τ/∂u̇
are exact (:mod:`dcji_pin.motion.dynamics_derivatives`; the effort bounds of the constraint stage:
:class:`dcji_pin.planning.state_constraints.terms.EffortBound`).
"""

from __future__ import annotations

import numpy as np

from ..errors import ProblemError
from .costs import RunningCost
from .dynamics_derivatives import torques_and_derivatives

__all__ = ["TorqueCost"]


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
