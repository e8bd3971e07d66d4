"""The constraint stage's soft keep-away from singular configurations of the system.

A driftless system ċ = G(q) u with G = N⁻¹ [0; I] is singular where N(q) = [A(q); S(q)]
(nv, nv) — the Pfaffian rows A (l, nv) and the input functionals S (m, nv) — loses rank
(the trident snake with joint inputs: where the lines of its three wheel axles meet in one
point, about which a rigid turn moves no joint). A constraint step that keeps K(λ) = y_d
may drive the motion toward such a configuration: near it a little joint motion turns the
body a lot, which is what keeping a joint limit and the end point at once can ask for. There the RK4 map and the continuous motion part
ways (the stage's σ guard, ``EnforceOptions.sigma_factor``, rejects such steps and the stage
then stops).

:class:`SingularityPenalty` makes the distance from the singular set one more penalty of
the stage, so that the step slides along it instead of into it:

    σ(t) = σ_min(N(q(t))),   g = (factor · σ_req − σ) / σ_req,   ℓ(t) = φ(g) = max(0, g)³,

with σ_req = ``EnforceOptions.singular_keep`` × the plain plan's smallest σ_min (N's
entries mix m and rad, so σ has no unit of its own: the plain plan sets the scale). Its
gradient ∂σ/∂c_j = u_minᵀ (∂N/∂c_j) v_min (the derivative of a simple singular value, u_min
and v_min its left and right singular vectors) takes ∂N/∂c_j by central differences of
N(q(c)), at the nodes where ℓ > 0 only; every joint being abelian, c are the named
coordinates (:mod:`dcji_pin.robot.model`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...motion.costs import RunningCost
from .terms import phi

if TYPE_CHECKING:
    from ...robot.system import System

__all__ = ["SingularityPenalty", "rows_matrix", "sigma_gradient", "sigma_min"]


def rows_matrix(system: System, q: np.ndarray) -> np.ndarray:
    """N(q) = [A(q); S(q)] (nv, nv) at the configuration q (nq,), A reduced by rank."""
    return np.vstack([system.A(q), system.S(q)])


def sigma_min(system: System, q: np.ndarray) -> float:
    """σ_min(N(q)) at the configuration q (nq,)."""
    return float(np.linalg.svd(rows_matrix(system, q), compute_uv=False)[-1])


def sigma_gradient(system: System, c: np.ndarray, h: float = 1e-6) -> tuple[float, np.ndarray]:
    """(σ_min(N(q(c))), ∂σ_min/∂c (nv,)) at the named coordinates c (nv,).

    ∂σ/∂c_j = u_minᵀ (N(c + h e_j) − N(c − h e_j)) v_min / 2h.
    """
    robot = system.robot
    c = np.asarray(c, dtype=float)
    U, S, Vt = np.linalg.svd(rows_matrix(system, robot.q_from_coordinates(c)))
    u, v = U[:, -1], Vt[-1]
    grad = np.empty(c.size)
    for j in range(c.size):
        e = np.zeros(c.size)
        e[j] = h
        dN = (rows_matrix(system, robot.q_from_coordinates(c + e))
              - rows_matrix(system, robot.q_from_coordinates(c - e)))
        grad[j] = float(u @ dN @ v) / (2.0 * h)
    return float(S[-1]), grad


class SingularityPenalty(RunningCost):
    """ℓ(t) = φ((factor · σ_req − σ_min(N(q(t)))) / σ_req): the stage's keep-away from the
    singular set (see the module docstring).

    Attributes:
        required: σ_req > 0, the σ_min of N the stage keeps (no unit: N's own scale).
        factor: the penalty is zero above factor · σ_req.
        fd_step: h of the central differences of N(q(c)).
    """

    name = "distance from a singular configuration (σ_min of [A; S])"

    def __init__(self, required: float, factor: float = 2.0, fd_step: float = 1e-6):
        self.required = float(required)
        self.factor = float(factor)
        self.fd_step = float(fd_step)

    def terms(self, system, t, c, q, u):
        """(ℓ (N+1,), ∂ℓ/∂c (N+1, nv), ∂ℓ/∂u = 0 (N+1, m)) at the nodes."""
        sigma = np.array([sigma_min(system, qn) for qn in q])
        g = (self.factor * self.required - sigma) / self.required
        value, slope = phi(g)
        l_c = np.zeros(np.shape(c))
        for n in np.flatnonzero(g > 0):
            l_c[n] = -slope[n] / self.required * sigma_gradient(system, c[n], self.fd_step)[1]
        return value, l_c, np.zeros(np.shape(u))
