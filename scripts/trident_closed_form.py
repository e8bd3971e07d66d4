"""The trident snake's rollout from the paper's closed forms, in vectorised numpy: a cost reference.

``benchmarks/bench_rollout.py`` times one rollout (K, J, R) of the generic Pinocchio path
(:class:`dcji_pin.motion.rollout.Rollout` on the URDF and a model file) against this one, which
computes the same things from the closed forms of section 5 of the paper:

* eq. (43), inputs w = (vx, vy, ω) (the body's velocity in its frame):
  G43(q) = [G1(θ); G2(φ)], G1 = Rz(θ), G2 row i = (sin(φi + αi), −cos(φi + αi), −(l + r cos φi))/l,
  and ∂(G43 w)/∂q has two kinds of non-zero entries only:
  ∂/∂θ of rows x, y: (−sin θ w1 − cos θ w2, cos θ w1 − sin θ w2), and
  ∂/∂φi of row φi: (cos(φi + αi) w1 + sin(φi + αi) w2 + r sin φi w3)/l;
* eq. (44), inputs u = φ̇ (the joint velocities): G44 = [−(1/a) [f; g; h]; I3] with a, f, g,
  h as printed (indices mod 3). Since G44 = G43 G2⁻¹, with w = G2⁻¹ u = G1ᵀ (G44 u)[:3] (the
  body velocity), the derivative of an inverse gives
  ∂(G44 u)/∂q = ∂(G43 w)/∂q − G44 ∂(G2 w)/∂q, all at fixed w;
* M(q) = M_corrected (the kinetic energy of the URDF's bodies), for all nodes at once.

The integrator is the one of the generic path — classical RK4 with ``steps`` steps, the
discrete variational equation for Ξ = ∂c/∂λ (each step Ξ ↦ Φ Ξ + Γ, composed pairwise), Simpson
quadrature for R = ∫ Pᵀ F P dt with F = Gᵀ M G — written out again here, so that the agreement
of K, J, R with the generic path (to ~1e-12) checks both. Coordinates are the paper's
q = (x, y, θ, φ1, φ2, φ3), which are the model's named coordinates (the planar base is three
1-dof joints), so the trajectory needs no conversion beyond a permutation.
"""

from __future__ import annotations

import math

import numpy as np

from dcji_pin.motion.basis import Basis
from dcji_pin.studies.reference.trident_snake import PARAMS, TridentSnakeParameters

__all__ = ["ClosedFormRollout", "G44_printed", "M_corrected_batch", "stage43", "stage44"]


def _constants(p: TridentSnakeParameters):
    alpha = np.asarray(p.alpha, dtype=float)
    return alpha, 1.0 / p.l, p.r / p.l


def stage43(q: np.ndarray, w: np.ndarray, p: TridentSnakeParameters = PARAMS):
    """G43(q) (6, 3), v = G43 w (6,) and ∂(G43(q) w)/∂q (6, 6) at the paper's q (6,)."""
    alpha, inv_l, r_l = _constants(p)
    theta, phi = q[2], q[3:6]
    c, s = math.cos(theta), math.sin(theta)
    w0, w1, w2 = w.tolist()
    pa = phi + alpha
    sp, cp = np.sin(pa), np.cos(pa)
    G = np.empty((6, 3))
    G[0, 0], G[0, 1], G[0, 2] = c, -s, 0.0
    G[1, 0], G[1, 1], G[1, 2] = s, c, 0.0
    G[2] = (0.0, 0.0, 1.0)
    G[3:, 0] = sp * inv_l
    G[3:, 1] = -cp * inv_l
    G[3:, 2] = -1.0 - r_l * np.cos(phi)
    v = G @ w
    D = np.zeros((6, 6))
    D[0, 2] = -s * w0 - c * w1
    D[1, 2] = c * w0 - s * w1
    D.reshape(36)[21::7] = (cp * w0 + sp * w1) * inv_l + (r_l * w2) * np.sin(phi)  # diagonal
    return G, v, D


_J = np.array([1, 2, 0])  # i + 1 (mod 3)
_K = np.array([2, 0, 1])  # i + 2 (mod 3)
_THIRD = 2.0 * math.pi / 3.0
_I3 = np.eye(3)


def G44_printed(q: np.ndarray, p: TridentSnakeParameters = PARAMS) -> np.ndarray:
    """G44(q) (6, 3) from the printed a, f, g, h (eq. 44), vectorised over the three links."""
    alpha = np.asarray(p.alpha, dtype=float)
    theta, phi = q[2], q[3:6]
    L = p.l + p.r * np.cos(phi)  # (3,) [m]
    pa = phi + alpha
    gam = pa + theta
    cs = np.empty((2, 3))  # cos, sin of φi + αi + θ
    cs[0], cs[1] = np.cos(gam), np.sin(gam)
    fgh = np.empty((3, 3))  # l² (f; g; h)
    fgh[:2] = L[_K] * cs[:, _J] - L[_J] * cs[:, _K]
    fgh[2] = -np.sin(pa[_J] - pa[_K])
    a_l2 = float(L @ np.sin(phi[_K] - phi[_J] + _THIRD)) / p.l  # a l²
    G = np.empty((6, 3))
    G[:3] = fgh * (-1.0 / a_l2)
    G[3:] = _I3
    return G


def stage44(q: np.ndarray, u: np.ndarray, p: TridentSnakeParameters = PARAMS):
    """G44(q) (6, 3), v = G44 u (6,) and ∂(G44(q) u)/∂q (6, 6) at the paper's q (6,)."""
    alpha, inv_l, r_l = _constants(p)
    G = G44_printed(q, p)
    v = G @ u
    theta, phi = q[2], q[3:6]
    c, s = math.cos(theta), math.sin(theta)
    v0, v1, v2 = v[:3].tolist()
    w0, w1 = c * v0 + s * v1, -s * v0 + c * v1  # w = G1(θ)ᵀ v[:3]: the body velocity
    pa = phi + alpha
    d = (np.cos(pa) * w0 + np.sin(pa) * w1) * inv_l + (r_l * v2) * np.sin(phi)  # ∂(G2 w)/∂φ
    D = np.zeros((6, 6))
    D[0, 2] = -s * w0 - c * w1
    D[1, 2] = c * w0 - s * w1
    D[:3, 3:] = G[:3] * (-d)  # − G44 ∂(G2 w)/∂q; rows 3..5 cancel (u does not depend on q)
    return G, v, D


def M_corrected_batch(Q: np.ndarray, p: TridentSnakeParameters = PARAMS) -> np.ndarray:
    """M_corrected at every row of Q (n, 6) (the paper's q): (n, 6, 6), symmetric."""
    n = len(Q)
    alpha = np.asarray(p.alpha, dtype=float)
    r, l, mw, ml, mm = p.r, p.l, p.mw, p.ml, p.mm  # noqa: E741
    k = l * (mw + ml / 2.0)
    mu = mw + ml + mm
    phi = Q[:, 3:6]
    beta = Q[:, 2:3] + alpha
    gamma = beta + phi
    sg, cg, cphi = np.sin(gamma), np.cos(gamma), np.cos(phi)
    M = np.zeros((n, 6, 6))
    M[:, 0, 0] = M[:, 1, 1] = p.mc
    M[:, 0, 2] = -k * sg.sum(axis=1) - r * mu * np.sin(beta).sum(axis=1)
    M[:, 1, 2] = k * cg.sum(axis=1) + r * mu * np.cos(beta).sum(axis=1)
    M[:, 0, 3:] = -k * sg
    M[:, 1, 3:] = k * cg
    csum = cphi.sum(axis=1)
    M[:, 2, 2] = (p.I0 + 3.0 * p.I0w + 3.0 * mw * (r**2 + l**2) + 2.0 * mw * r * l * csum
                  + ml * (l**2 + 3.0 * r**2 + r * l * csum) + 3.0 * mm * r**2)
    M[:, 2, 3:] = p.I0w + mw * l * (l + r * cphi) + ml * l * (2.0 * l + 3.0 * r * cphi) / 6.0
    M[:, 3, 3] = M[:, 4, 4] = M[:, 5, 5] = p.I0w + mw * l**2 + ml * l**2 / 3.0
    return M + np.swapaxes(np.triu(M, 1), 1, 2)


def _simpson(n_steps: int, h: float) -> np.ndarray:
    w = np.full(n_steps + 1, h)
    if n_steps % 2 == 0:
        w[1:-1:2], w[2:-1:2] = 4.0 * h / 3.0, 2.0 * h / 3.0
        w[0] = w[-1] = h / 3.0
    else:
        w[0] = w[-1] = h / 2.0
    return w


def _compose(Phi: np.ndarray, Gam: np.ndarray) -> np.ndarray:
    """Ξ_N of Ξ_{n+1} = Φ_n Ξ_n + Γ_n (Ξ_0 = 0), composing consecutive steps pairwise."""
    while len(Phi) > 1:
        odd = len(Phi) % 2
        end = len(Phi) - odd
        P_new = Phi[1:end:2] @ Phi[0:end:2]
        G_new = Phi[1:end:2] @ Gam[0:end:2] + Gam[1:end:2]
        if odd:
            P_new, G_new = np.concatenate([P_new, Phi[-1:]]), np.concatenate([G_new, Gam[-1:]])
        Phi, Gam = P_new, G_new
    return Gam[0]


class ClosedFormRollout:
    """λ ↦ (K, J, R) of the trident snake from the closed forms, like :class:`Rollout`.

    Args:
        inputs: "body" (eq. 43) or "joint" (eq. 44).
        basis: the control basis (m = 3).
        q0: the paper's initial q (6,).
        steps: RK4 steps on [0, T].
        params: the robot's parameters.
    """

    def __init__(self, inputs: str, basis: Basis, q0: np.ndarray, steps: int,
                 params: TridentSnakeParameters = PARAMS):
        if inputs not in ("body", "joint"):
            raise ValueError(f"inputs must be 'body' or 'joint', got {inputs!r}")
        self.stage = stage43 if inputs == "body" else stage44
        self.basis, self.params = basis, params
        self.q0 = np.asarray(q0, dtype=float)
        self.steps = int(steps)
        self.h = basis.T / self.steps
        t = np.linspace(0.0, basis.T, self.steps + 1)
        self.f_node = basis.functions(t)  # (N+1, k)
        self.f_mid = basis.functions(t[:-1] + 0.5 * self.h)  # (N, k)
        self.f_stage = np.stack([self.f_node[:-1], self.f_mid, self.f_mid, self.f_node[1:]], 1)
        w = _simpson(self.steps, self.h)
        k = basis.k
        self.wff = (w[:, None, None] * self.f_node[:, :, None]
                    * self.f_node[:, None, :]).reshape(self.steps + 1, k * k)

    def evaluate(self, lam: np.ndarray) -> dict:
        """K (3,), J (3, s), R (s, s) and the node coordinates c (N+1, 6) at λ (s,)."""
        m, k = self.basis.m, self.basis.k
        s, N, h = m * k, self.steps, self.h
        hh, h6 = 0.5 * h, h / 6.0
        Lam = np.asarray(lam, dtype=float).reshape(m, k)
        U_node, U_mid = self.f_node @ Lam.T, self.f_mid @ Lam.T
        stage, p = self.stage, self.params
        q = self.q0.copy()
        C = np.empty((N + 1, 6))
        G_nodes = np.empty((N + 1, 6, m))
        Gs: list[np.ndarray] = []
        Ds: list[np.ndarray] = []
        for n in range(N):
            G1, k1, D1 = stage(q, U_node[n], p)
            C[n], G_nodes[n] = q, G1
            G2, k2, D2 = stage(q + hh * k1, U_mid[n], p)
            G3, k3, D3 = stage(q + hh * k2, U_mid[n], p)
            G4, k4, D4 = stage(q + h * k3, U_node[n + 1], p)
            Gs.extend((G1, G2, G3, G4))
            Ds.extend((D1, D2, D3, D4))
            q = q + h6 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        C[N] = q
        G_nodes[N] = stage(q, U_node[N], p)[0]
        # Ξ: each RK4 step is Ξ ↦ Φ Ξ + Γ; d_i = A_i (Ξ + a_i h d_{i−1}) + G_i P(t_i)
        G4s = np.array(Gs).reshape(N, 4, 6, m)
        A = np.array(Ds).reshape(N, 4, 6, 6)
        B = (G4s[..., None] * self.f_stage[:, :, None, None, :]).reshape(N, 4, 6, s)
        P1, Q1 = A[:, 0], B[:, 0]
        P2, Q2 = A[:, 1] + hh * (A[:, 1] @ P1), B[:, 1] + hh * (A[:, 1] @ Q1)
        P3, Q3 = A[:, 2] + hh * (A[:, 2] @ P2), B[:, 2] + hh * (A[:, 2] @ Q2)
        P4, Q4 = A[:, 3] + h * (A[:, 3] @ P3), B[:, 3] + h * (A[:, 3] @ Q3)
        Xi = _compose(np.eye(6) + h6 * (P1 + 2.0 * P2 + 2.0 * P3 + P4),
                      h6 * (Q1 + 2.0 * Q2 + 2.0 * Q3 + Q4))
        # R = Σ_n w_n P_nᵀ F_n P_n, F = Gᵀ M G
        M = M_corrected_batch(C, p)
        F = np.swapaxes(G_nodes, 1, 2) @ (M @ G_nodes)
        R = (F.reshape(N + 1, m * m).T @ self.wff).reshape(m, m, k, k)
        R = R.transpose(0, 2, 1, 3).reshape(s, s)
        return {"K": q[:3].copy(), "J": Xi[:3].copy(), "R": 0.5 * (R + R.T), "c": C}
