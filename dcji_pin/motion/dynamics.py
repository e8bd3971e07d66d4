r"""The reduced equations of motion of the paper (eq. 23) on Pinocchio: F, P, S, τ and λ_c.

The Lagrangian dynamics of a robot under Pfaffian constraints A(q) q̇ = 0 are

    M(q) q̈ + N(q, q̇) = B(q) τ + Aᵀ(q) λ_c,

M by CRBA, N (Coriolis, centrifugal and gravity) by RNEA at q̈ = 0, B(q) the actuators'
control matrix (:mod:`dcji_pin.robot.actuators`) and λ_c the traction forces that keep the
constraints. On the motions q̇ = G(q) u (A G = 0) the acceleration is
q̈ = G u̇ + (∂(G u)/∂q) G u, and Gᵀ removes the traction forces (d'Alembert):

    F(q) u̇ + P(q, u) = S(q) τ                                              (eq. 23)
    F = Gᵀ M G (m, m),   P = Gᵀ (M (∂(G u)/∂q) G u + N(q, G u)) (m,),   S = Gᵀ B (m, n_a).

Built so: the stage tape (:class:`~dcji_pin.motion.tape.StageTape`) gives G and the exact
∂(G u)/∂q at every sample; one RNEA at (q, v = G u, a = G u̇ + (∂(G u)/∂q) v) gives
h = M q̈ + N, whose projection Gᵀ h is F u̇ + P. Then

    τ = S⁺ Gᵀ h            (S⁻¹ when n_a = m; the least-norm τ when n_a > m),
    λ_c = (A_rawᵀ)⁺ (h − B τ)  (one traction force per raw constraint row: N for a no-slip
                                row; a rolling wheel's two rows: along and across the ground;
                                redundant rows share by the least-norm split).

The dynamics are the URDF's (CRBA, RNEA), also for a system with its own ``inertia``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..errors import ProblemError, SingularActuation
from ..robot.actuators import Actuators, actuators_of
from ..robot.tolerances import finite_configuration
from .tape import StageTape

if TYPE_CHECKING:
    from ..robot.system import System

__all__ = ["S_RTOL", "Dynamics", "ReducedDynamics", "reduced_dynamics"]

S_RTOL = 1e-9
"""S(q) counts as singular when its m-th singular value is below S_RTOL · max(σ_1, 1)."""


@dataclass(frozen=True)
class Dynamics:
    """The reduced dynamics along a motion, at n samples.

    Attributes:
        t: the times [s], (n,).
        tau: the actuators' forces and torques τ(t) [N, N·m], (n, n_a).
        omega: the actuators' velocities Bᵀ q̇ [rad/s, m/s], (n, n_a): τ_i ω_i is the power
            of actuator i [W].
        traction: the traction forces λ_c(t) [N] per raw constraint row, (n, l_raw).
        kinetic: the kinetic energy ½ uᵀ F u [J], (n,).
        potential: the potential energy (gravity) [J], (n,).
        actuators: the actuators' names (n_a,).
        units: each τ_i's unit, "N" or "N·m" (n_a,).
        rows: the constraint rows' labels (l_raw,).
        sigma_S: the m-th singular value of S(q) = Gᵀ B at each sample, (n,).
        det_S: det S(q) at each sample when n_a = m (its sign change between two samples
            says the motion crosses a configuration the actuators cannot drive), else None.
        effort_limits: the actuators' effort limits (n_a,) (inf: none), or None.
    """

    t: np.ndarray
    tau: np.ndarray
    omega: np.ndarray
    traction: np.ndarray
    kinetic: np.ndarray
    potential: np.ndarray
    actuators: tuple[str, ...]
    units: tuple[str, ...]
    rows: tuple[str, ...]
    sigma_S: np.ndarray | None = None
    det_S: np.ndarray | None = None
    effort_limits: np.ndarray | None = None

    def singular_crossing(self) -> tuple[float, float] | None:
        """(t_a, t_b): the first two neighbouring samples between which det S changes sign
        (S is singular in between: no finite τ drives the motion there), or None."""
        if self.det_S is None:
            return None
        flips = np.nonzero(np.sign(self.det_S[1:]) != np.sign(self.det_S[:-1]))[0]
        if not flips.size:
            return None
        i = int(flips[0])
        return float(self.t[i]), float(self.t[i + 1])

    @property
    def power(self) -> np.ndarray:
        """The mechanical power Σ τ_i ω_i [W], (n,)."""
        return np.einsum("ij,ij->i", self.tau, self.omega)

    def record(self) -> dict:
        """results.json's ``dynamics`` record: per actuator the peak |τ|, its time, the
        RMS over [0, T] and the effort limit (None: none) with whether the peak is within
        it; the peak |power| and its time; the energy drawn ∫ Σ|τ_i ω_i| dt (trapezoids on
        the samples); the peak |λ_c| of every constraint row; ``actuation``: the smallest
        σ_min(S) and where det S changes sign."""
        t = self.t
        T = float(t[-1] - t[0]) if t.size > 1 else 0.0

        def rms(x):
            return float(np.sqrt(np.trapezoid(x * x, t) / T)) if T > 0 else float(abs(x[0]))

        actuators = []
        for i, name in enumerate(self.actuators):
            a = np.abs(self.tau[:, i])
            k = int(np.argmax(a))
            limit = (float(self.effort_limits[i]) if self.effort_limits is not None
                     else float("inf"))
            actuators.append({"name": name, "unit": self.units[i], "peak": float(a[k]),
                              "peak_t": float(t[k]), "rms": rms(self.tau[:, i]),
                              "effort_limit": limit if np.isfinite(limit) else None,
                              "within_limit": bool(a[k] <= limit)})
        p = self.power
        k = int(np.argmax(np.abs(p)))
        drawn = np.abs(self.tau * self.omega).sum(axis=1)
        rows: dict[str, list] = {}
        for j, label in enumerate(self.rows):
            a = np.abs(self.traction[:, j])
            k_j = int(np.argmax(a)) if a.size else 0
            rows.setdefault(label, []).append({"row": j, "peak": float(a[k_j]),
                                               "peak_t": float(t[k_j])})
        k_s = int(np.argmin(self.sigma_S)) if self.sigma_S is not None else 0
        crossing = self.singular_crossing()
        actuation = ({"sigma_min": float(self.sigma_S[k_s]), "sigma_min_t": float(t[k_s]),
                      "singular_between": None if crossing is None else list(crossing)}
                     if self.sigma_S is not None else {})
        return {"actuators": actuators, "actuation": actuation,
                "power_peak": float(abs(p[k])), "power_peak_t": float(t[k]),
                "energy_drawn": float(np.trapezoid(drawn, t)),
                "traction": [{"constraint": label, **r} for label, rs in rows.items()
                             for r in rs]}


class ReducedDynamics:
    """F(q), P(q, u), S(q), B(q) and τ of a system with actuators (module docstring).

    Args:
        system: the system; its model file's ``[[actuators]]`` give B (or ``actuators``).
        actuators: the :class:`~dcji_pin.robot.actuators.Actuators` (default: the model file's).

    Raises:
        ProblemError: the system has no actuators.
    """

    def __init__(self, system: System, actuators: Actuators | None = None):
        self.system = system
        self.actuators = actuators_of(system) if actuators is None else actuators
        if self.actuators.n == 0:
            where = f" ({system.spec.path})" if system.spec is not None else ""
            raise ProblemError("actuators", [], f"the model file{where} has no [[actuators]]: "
                                                f"name the joints or frames the motors drive")
        self.robot = system.robot

    # ------------------------------------------------------------------ at one (q, u)
    def M(self, q: np.ndarray) -> np.ndarray:
        """M(q) by CRBA on the URDF, (nv, nv)."""
        return self.robot.M(finite_configuration(q))

    def B(self, q: np.ndarray) -> np.ndarray:
        """The control matrix B(q), (nv, n_a)."""
        return self.actuators.B(finite_configuration(q))

    def F(self, q: np.ndarray) -> np.ndarray:
        """The reduced inertia F(q) = Gᵀ M G (eq. 24), (m, m)."""
        G = self.system.G(q)
        F = G.T @ self.M(q) @ G
        return 0.5 * (F + F.T)

    def S(self, q: np.ndarray) -> np.ndarray:
        """S(q) = Gᵀ(q) B(q), (m, n_a)."""
        return self.system.G(q).T @ self.B(q)

    def P(self, q: np.ndarray, u: np.ndarray) -> np.ndarray:
        """P(q, u) = Gᵀ (M (∂(G u)/∂q) G u + N(q, G u)), (m,) [N, N·m]."""
        return self.generalized(q, u, np.zeros(self.system.m))[1]

    def generalized(self, q, u, udot) -> tuple[np.ndarray, np.ndarray]:
        """(h, Gᵀ h) at one (q, u, u̇): h = M q̈ + N (nv,), Gᵀ h = F u̇ + P (m,)."""
        q = finite_configuration(q)
        h, G = self._h(q[None], np.atleast_2d(u), np.atleast_2d(udot))
        return h[0], G[0].T @ h[0]

    def torques(self, q, u, udot) -> np.ndarray:
        """τ = S⁺ (F u̇ + P) at one (q, u, u̇), (n_a,).

        Raises:
            SingularActuation: rank S(q) < m.
        """
        q = finite_configuration(q)
        return self.along(np.array([0.0]), q[None], np.atleast_2d(u),
                          np.atleast_2d(udot)).tau[0]

    def tau_function(self):
        """``tau(q, u, udot) -> τ (n_a,)``: :meth:`torques` without the traction forces and
        energies, on one kept tape (for a simulation's every step).

        Raises (when called):
            SingularActuation: rank S(q) < m.
        """
        system, act = self.system, self.actuators
        model, data = self.robot.model, self.robot.data
        tape = StageTape(system, 1)
        m, rnea, jacobians = system.m, pin.rnea, pin.computeJointJacobians

        def tau(q, u, udot):
            tape.reset()
            v = tape.velocity(q, u).copy()
            _, G, D = tape.finish()
            G, D = G[0], D[0]
            h = rnea(model, data, q, v, G @ udot + D @ v)
            jacobians(model, data, q)
            S = G.T @ act.B(q, jacobians_ready=True)
            U_s, sigma, Vt = np.linalg.svd(S, full_matrices=False)
            if sigma.size < m or not sigma[m - 1] > S_RTOL * max(float(sigma[0]), 1.0):
                raise SingularActuation(q, float(sigma[-1]) if sigma.size else 0.0, act.names)
            return Vt[:m].T @ ((U_s[:, :m].T @ (G.T @ h)) / sigma[:m])

        return tau

    # ------------------------------------------------------------------ along a motion
    def _h(self, Q: np.ndarray, U: np.ndarray, Udot: np.ndarray, stages=None):
        """h = M q̈ + N (n, nv) and G (n, nv, m) at the samples (the tape's G and ∂(G u)/∂q)."""
        system = self.system
        n = len(Q)
        GD = stages(Q, U) if stages is not None and n else None
        if GD is None:  # the Python tape (also for a stage the kernel finds singular: it raises)
            tape = StageTape(system, n)
            for q, u in zip(Q, U, strict=True):
                tape.velocity(q, u)
            _, G, D = tape.finish()
        else:
            G, D = GD
        V = np.einsum("nij,nj->ni", G, U)
        A = np.einsum("nij,nj->ni", G, Udot) + np.einsum("nij,nj->ni", D, V)
        model, data = self.robot.model, self.robot.data
        h = np.array([pin.rnea(model, data, Q[i], V[i], A[i]) for i in range(n)])
        return h, G

    def along(self, t: np.ndarray, Q: np.ndarray, U: np.ndarray, Udot: np.ndarray,
              stages=None) -> Dynamics:
        """τ, the actuators' velocities, λ_c and the energies at n samples of a motion.

        Args:
            t: the times [s], (n,).
            Q: the configurations (n, nq).
            U: the inputs u(t), (n, m).
            Udot: their rates u̇(t), (n, m).
            stages: ``stages(Q, U) -> (G, ∂(G u)/∂q)`` at the samples, or None where it
                cannot (:func:`dcji_pin.motion.kernel.stages_function`, the compiled
                kernel); without it, or where it gives None, the Python tape.

        Raises:
            SingularActuation: rank S(q) < m at a sample (the first one named).
        """
        system, act = self.system, self.actuators
        Q, U, Udot = (np.asarray(x, dtype=float) for x in (Q, U, Udot))
        h, G = self._h(Q, U, Udot, stages)
        n, m = len(Q), system.m
        model, data = self.robot.model, self.robot.data
        A_raw = np.empty((n, system.constraints.raw.n, system.nv))
        B = np.empty((n, system.nv, act.n))
        M = np.empty((n, system.nv, system.nv))
        potential = np.empty(n)
        for i in range(n):  # Pinocchio at each sample; the linear algebra below is batched
            q = Q[i]
            A_raw[i] = system.constraints.raw_matrix(q)  # computeJointJacobians at q
            B[i] = act.B(q, jacobians_ready=True)
            M[i] = pin.crba(model, data, q)  # (its upper triangle)
            potential[i] = pin.computePotentialEnergy(model, data, q)
        M = np.triu(M) + np.swapaxes(np.triu(M, 1), 1, 2)
        S = np.swapaxes(G, 1, 2) @ B  # Gᵀ B, (n, m, n_a)
        U_s, sigma, Vt = np.linalg.svd(S, full_matrices=False)
        if sigma.shape[1] < m:
            raise SingularActuation(Q[0], float(sigma[0, -1]) if sigma.shape[1] else 0.0,
                                    act.names)
        bad = ~(sigma[:, m - 1] > S_RTOL * np.maximum(sigma[:, 0], 1.0))
        if bad.any():
            i = int(np.argmax(bad))
            raise SingularActuation(Q[i], float(sigma[i, -1]), act.names)
        sigma_S = sigma[:, m - 1].copy()
        det_S = np.linalg.det(S) if act.n == m else None
        Gh = np.einsum("nij,ni->nj", G, h)  # Gᵀ h, (n, m)
        w = np.einsum("nij,ni->nj", U_s[:, :, :m], Gh) / sigma[:, :m]
        tau = np.einsum("nij,ni->nj", Vt[:, :m], w)
        v = np.einsum("nij,nj->ni", G, U)
        omega = np.einsum("nij,ni->nj", B, v)
        rhs = h - np.einsum("nij,nj->ni", B, tau)
        At = np.swapaxes(A_raw, 1, 2)  # (n, nv, l_raw): the least-squares λ_c of Aᵀ λ_c = rhs
        cut = np.finfo(float).eps * max(At.shape[1:])  # as lstsq's rcond=None
        traction = np.einsum("nij,nj->ni", np.linalg.pinv(At, rtol=cut), rhs)
        kinetic = 0.5 * np.einsum("ni,nij,nj->n", v, M, v)
        return Dynamics(np.asarray(t, dtype=float), tau, omega, traction, kinetic, potential,
                        tuple(act.names), tuple(act.units),
                        tuple(system.constraints.labels), sigma_S, det_S,
                        act.effort_limits)


def reduced_dynamics(system: System) -> ReducedDynamics | None:
    """The :class:`ReducedDynamics` of a system whose model file has actuators, else None."""
    return ReducedDynamics(system) if actuators_of(system).n else None
