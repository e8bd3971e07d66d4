"""One rollout of ċ = G(q(c)) P(t) λ over [0, T]: K(λ), J(λ), R(λ) together (paper, sec. 4).

The state is the vector of named coordinates c ∈ R^nv (see :mod:`dcji_pin.model`: every joint
is abelian, so q(c) = integrate(q_neutral, c) and tangent derivatives are derivatives in c).
The scheme is the classical fixed-step Runge–Kutta 4 with ``steps`` steps of h = T/steps.

What one :meth:`Rollout.evaluate` returns (an :class:`Endogenous`):

* K(λ) = k(q(c_N)) (r,) — the parametric kinematics K̃_{q0,T}(λ);
* J(λ) = C(T) Ξ_N (r, s) — Ξ = ∂c/∂λ propagated through the *same* RK4 steps (the discrete
  variational equation, eqs. 8–11): J is the exact derivative of the K the code computes;
* R(λ) = ∫ Pᵀ F(q(t)) P dt (s, s) — the metric of the DCJI, by composite Simpson on the step
  nodes (trapezoid when ``steps`` is odd), F = Gᵀ M G at every node;
* the trajectory (t, c, ċ, u) on the step nodes.

The mobility matrix J Jᵀ and the DC mobility matrix D = J R⁻¹ Jᵀ follow from J and R.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .basis import Basis
from .errors import ProblemError
from .system import System
from .trajectory import Trajectory

__all__ = ["Endogenous", "Rollout"]


@dataclass
class Endogenous:
    """The endogenous map at λ.

    Attributes:
        lam: λ (s,).
        K: K(λ) = k(q(T)), (r,).
        J: ∂K/∂λ, (r, s), or None when not asked for.
        R: ∫ Pᵀ F P dt, (s, s), or None.
        trajectory: the motion on the step nodes, or None.
        c_T: final named coordinates (nv,).
    """

    lam: np.ndarray
    K: np.ndarray
    J: np.ndarray | None
    R: np.ndarray | None
    trajectory: Trajectory | None
    c_T: np.ndarray

    @property
    def mobility(self) -> np.ndarray:
        """The mobility matrix J Jᵀ (r, r) (eq. 15, parametric)."""
        return self.J @ self.J.T

    @property
    def mobility_dc(self) -> np.ndarray:
        """The DC mobility matrix D = J R⁻¹ Jᵀ (r, r) (eq. 40)."""
        return self.J @ np.linalg.solve(self.R, self.J.T)


def _simpson_weights(n_steps: int, h: float) -> np.ndarray:
    """Quadrature weights on n_steps + 1 equally spaced nodes (Simpson if even)."""
    w = np.full(n_steps + 1, h)
    if n_steps % 2 == 0:
        w[1:-1:2] = 4.0 * h / 3.0
        w[2:-1:2] = 2.0 * h / 3.0
        w[0] = w[-1] = h / 3.0
    else:
        w[0] = w[-1] = h / 2.0
    return w


class Rollout:
    """The endogenous map λ ↦ (K, J, R) of a system, basis, initial configuration and grid.

    Args:
        system: the driftless system.
        basis: the control basis (its m must equal system.m).
        c0: initial named coordinates (nv,); q0 = robot.q_from_coordinates(c0).
        steps: RK4 steps on [0, T].

    Attributes:
        count: how many rollouts were run (for the planners' bookkeeping).
        metric_resolved: whether the quadrature grid resolves the basis, so that R(λ) is
            positive definite (``evaluate(metric=True)`` raises ProblemError otherwise).
    """

    def __init__(self, system: System, basis: Basis, c0: np.ndarray, steps: int = 200):
        if basis.m != system.m:
            raise ProblemError("basis", basis.m, f"the basis has {basis.m} inputs, the system "
                                                 f"{system.m}")
        c0 = np.asarray(c0, dtype=float)
        if c0.shape != (system.nv,):
            raise ProblemError("q0", c0.tolist(), f"expected {system.nv} coordinates "
                                                  f"({', '.join(system.robot.coordinate_names)})")
        if not np.all(np.isfinite(c0)):
            raise ProblemError("q0", c0.tolist(), "must be finite")
        if not (isinstance(steps, (int, np.integer)) and steps >= 1):
            raise ProblemError("steps", steps, "must be an integer >= 1")
        self.system = system
        self.basis = basis
        self.c0 = c0
        self.steps = int(steps)
        self.h = basis.T / self.steps
        self.t = np.linspace(0.0, basis.T, self.steps + 1)
        h = self.h
        # basis values at nodes and at midpoints (RK4 stages 2, 3)
        self._f_node = basis.functions(self.t)  # (N+1, k)
        self._f_mid = basis.functions(self.t[:-1] + 0.5 * h)  # (N, k)
        self._w = _simpson_weights(self.steps, h)
        # R = Σ w_n P_nᵀ F_n P_n is positive definite iff the k basis functions stay
        # independent on the quadrature nodes (F > 0): a trig basis needs steps >= k, since
        # f(0) = f(T); Legendre needs steps + 1 >= k. Fewer steps give a singular R.
        gram = self._f_node.T @ (self._w[:, None] * self._f_node)  # (k, k)
        eig = np.linalg.eigvalsh(gram)
        self.metric_resolved = bool(eig[0] > 1e-10 * eig[-1])
        self.count = 0

    @property
    def s(self) -> int:
        """Dimension of λ."""
        return self.basis.s

    def _check_lam(self, lam) -> np.ndarray:
        lam = np.asarray(lam, dtype=float)
        if lam.shape != (self.s,):
            raise ProblemError("lam", lam.shape, f"expected shape ({self.s},)")
        if not np.all(np.isfinite(lam)):
            raise ProblemError("lam", lam.tolist(), "must be finite")
        return lam

    def evaluate(self, lam: np.ndarray, jacobian: bool = True, metric: bool = True,
                 trajectory: bool = False) -> Endogenous:
        """Run one rollout at λ (s,) and return K and, as asked, J, R and the trajectory.

        A motion that overflows is not an error here: K (and J) come out non-finite, with no
        RuntimeWarning printed, and the planner reports it (Diverged).

        Raises:
            SingularInputError / ConstraintRankError: the system is singular along the path.
            ProblemError: λ has the wrong shape or is not finite; or the metric is asked for
                but the grid is too coarse for the basis (see :attr:`metric_resolved`).
        """
        with np.errstate(over="ignore", invalid="ignore"):
            return self._evaluate(lam, jacobian, metric, trajectory)

    def _evaluate(self, lam, jacobian: bool, metric: bool, trajectory: bool) -> Endogenous:
        lam = self._check_lam(lam)
        if metric and not self.metric_resolved:
            raise ProblemError("steps", self.steps,
                               f"the metric R(λ) would be singular: {self.steps} rollout steps "
                               f"cannot resolve the basis's {self.basis.k} functions per input; "
                               f"use steps >= {self.basis.k}")
        sysm = self.system
        robot = sysm.robot
        nv, m, k = sysm.nv, sysm.m, self.basis.k
        s = m * k
        h = self.h
        N = self.steps
        Lam = lam.reshape(m, k)
        U_node = self._f_node @ Lam.T  # (N+1, m)
        U_mid = self._f_mid @ Lam.T  # (N, m)
        f_node, f_mid = self._f_node, self._f_mid
        q_of = robot.q_from_coordinates
        evaluate = sysm.evaluate

        c = self.c0.copy()
        Xi = np.zeros((nv, s)) if jacobian else None
        keep = trajectory or metric
        C_hist = np.empty((N + 1, nv)) if trajectory else None
        V_hist = np.empty((N + 1, nv)) if trajectory else None
        G_nodes = np.empty((N + 1, nv, m)) if metric else None
        M_nodes = np.empty((N + 1, nv, nv)) if metric else None

        def GP(G, f):
            # G(q) P(t): (nv, s), column block j = G[:, j] f(t)ᵀ
            return (G[:, :, None] * f[None, None, :]).reshape(nv, s)

        for n in range(N):
            q1 = q_of(c)
            e1 = evaluate(q1, U_node[n])
            if keep:
                if trajectory:
                    C_hist[n], V_hist[n] = c, e1.v
                if metric:
                    G_nodes[n] = e1.G
                    M_nodes[n] = sysm.M(q1)
            k1 = e1.v
            c2 = c + 0.5 * h * k1
            if not np.all(np.isfinite(c2)):  # overflow inside the step: as at its end
                c = c2
                break
            e2 = evaluate(q_of(c2), U_mid[n])
            k2 = e2.v
            c3 = c + 0.5 * h * k2
            if not np.all(np.isfinite(c3)):
                c = c3
                break
            e3 = evaluate(q_of(c3), U_mid[n])
            k3 = e3.v
            c4 = c + h * k3
            if not np.all(np.isfinite(c4)):
                c = c4
                break
            e4 = evaluate(q_of(c4), U_node[n + 1])
            k4 = e4.v
            if jacobian:
                d1 = e1.dGu @ Xi + GP(e1.G, f_node[n])
                d2 = e2.dGu @ (Xi + 0.5 * h * d1) + GP(e2.G, f_mid[n])
                d3 = e3.dGu @ (Xi + 0.5 * h * d2) + GP(e3.G, f_mid[n])
                d4 = e4.dGu @ (Xi + h * d3) + GP(e4.G, f_node[n + 1])
                Xi = Xi + (h / 6.0) * (d1 + 2.0 * d2 + 2.0 * d3 + d4)
            c = c + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            if not np.all(np.isfinite(c)):
                break  # reported through K below; the planner treats non-finite K as failure
        self.count += 1

        q_T = q_of(c)
        K = sysm.output_map.value(q_T)
        J = sysm.output_map.jacobian(q_T) @ Xi if jacobian else None
        R = None
        traj = None
        if keep and np.all(np.isfinite(c)):
            e_T = evaluate(q_T, U_node[N])
            if trajectory:
                C_hist[N], V_hist[N] = c, e_T.v
                traj = Trajectory(self.t.copy(), C_hist, U_node.copy(),
                                  tuple(robot.coordinate_names), tuple(sysm.input_labels),
                                  V_hist)
            if metric:
                G_nodes[N] = e_T.G
                M_nodes[N] = sysm.M(q_T)
                F = np.einsum("nai,nab,nbj->nij", G_nodes, M_nodes, G_nodes)  # (N+1, m, m)
                R = np.einsum("n,nab,ni,nj->aibj", self._w, F, f_node, f_node).reshape(s, s)
                R = 0.5 * (R + R.T)
        return Endogenous(lam.copy(), K, J, R, traj, c.copy())

    def K(self, lam: np.ndarray) -> np.ndarray:
        """K(λ) alone (r,) — no Jacobian, no metric."""
        return self.evaluate(lam, jacobian=False, metric=False).K

    def resolution(self) -> dict:
        """The grid of this rollout, for reports."""
        return {"steps": self.steps, "h": self.h, "method": "rk4",
                "quadrature": "simpson" if self.steps % 2 == 0 else "trapezoid",
                "T": self.basis.T, "dt_output": self.h, "s": self.s,
                "harmonics_or_degree": getattr(self.basis, "harmonics",
                                               getattr(self.basis, "degree", None)),
                "nodes": self.steps + 1, "sqrt_eps": math.sqrt(np.finfo(float).eps)}
