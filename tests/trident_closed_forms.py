"""The tests' own closed forms of the trident snake (paper section 5): eqs. 43 and 44, the
inertia matrix of the corrected table (docs/paper.md), and τ of eq. 23 from them (the
Coriolis terms by central differences of that M) — written here, not taken from the package.
"""

from __future__ import annotations

import math

import numpy as np

R, L = 0.12, 0.12
M0, MW, RW, D, ML, MM = 0.52, 0.03, 0.02, 0.01, 0.07, 0.055
ALPHA = np.array([-2 * math.pi / 3, 0.0, 2 * math.pi / 3])
I0, I0W = M0 * R**2 / 4, MW * (3 * RW**2 + D**2) / 12
MC = M0 + 3 * (MW + MM + ML)


def M_table(q):
    """M(q) of the corrected table (paper section 5; the errata of docs/paper.md), (6, 6)."""
    th, phi = q[2], q[3:]
    beta, gamma = th + ALPHA, th + ALPHA + phi
    k, mu = L * (MW + ML / 2), MW + ML + MM
    M = np.zeros((6, 6))
    M[0, 0] = M[1, 1] = MC
    M[0, 2] = -k * np.sin(gamma).sum() - R * mu * np.sin(beta).sum()
    M[1, 2] = k * np.cos(gamma).sum() + R * mu * np.cos(beta).sum()
    M[0, 3:] = -k * np.sin(gamma)
    M[1, 3:] = k * np.cos(gamma)
    c = np.cos(phi)
    M[2, 2] = (I0 + 3 * I0W + 3 * MW * (R**2 + L**2) + 2 * MW * R * L * c.sum()
               + ML * (L**2 + 3 * R**2 + R * L * c.sum()) + 3 * MM * R**2)
    M[2, 3:] = I0W + MW * L * (L + R * c) + ML * L * (2 * L + 3 * R * c) / 6
    M[3:, 3:] = np.eye(3) * (I0W + MW * L**2 + ML * L**2 / 3)
    return np.triu(M) + np.triu(M, 1).T


def G43(q):
    """Eq. (43): u = body velocities (vx, vy, ω), (6, 3)."""
    th, phi = q[2], q[3:]
    G = np.zeros((6, 3))
    G[:3] = [[math.cos(th), -math.sin(th), 0], [math.sin(th), math.cos(th), 0], [0, 0, 1]]
    G[3:, 0] = np.sin(phi + ALPHA) / L
    G[3:, 1] = -np.cos(phi + ALPHA) / L
    G[3:, 2] = -(L + R * np.cos(phi)) / L
    return G


def G44(q):
    """Eq. (44): u = joint velocities, (6, 3)."""
    th, phi = q[2], q[3:]
    w = L + R * np.cos(phi)
    s3 = 2 * math.pi / 3
    a = (w[0] * math.sin(phi[2] - phi[1] + s3) + w[1] * math.sin(phi[0] - phi[2] + s3)
         + w[2] * math.sin(phi[1] - phi[0] + s3)) / L**3
    f, g, h = np.zeros(3), np.zeros(3), np.zeros(3)
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        cj, ck = phi[j] + ALPHA[j] + th, phi[k] + ALPHA[k] + th
        f[i] = (w[k] * math.cos(cj) - w[j] * math.cos(ck)) / L**2
        g[i] = (w[k] * math.sin(cj) - w[j] * math.sin(ck)) / L**2
        h[i] = -math.sin(phi[j] - phi[k] + ALPHA[j] - ALPHA[k]) / L**2
    return np.vstack([-np.vstack([f, g, h]) / a, np.eye(3)])


def tau_closed_form(G_of, q, u, udot, eps=1e-6):
    """τ of eq. 23 from the closed forms: q̇ = G u, q̈ = G u̇ + Ġ u, Gᵀ(M q̈ + C q̇) = S τ,
    S = Gᵀ B with B = [0; I3] (the joint motors), C q̇ = Ṁ q̇ − ½ ∂(q̇ᵀ M q̇)/∂q (no gravity
    in the plane), the derivatives by central differences of the closed forms."""
    G = G_of(q)
    qd = G @ u
    Gdot = (G_of(q + eps * qd) - G_of(q - eps * qd)) / (2 * eps)
    qdd = G @ udot + Gdot @ u
    Mdot = (M_table(q + eps * qd) - M_table(q - eps * qd)) / (2 * eps)
    grad = np.array([(qd @ M_table(q + eps * e) @ qd - qd @ M_table(q - eps * e) @ qd)
                     / (2 * eps) for e in np.eye(6)])
    h = M_table(q) @ qdd + Mdot @ qd - 0.5 * grad
    B = np.vstack([np.zeros((3, 3)), np.eye(3)])
    return np.linalg.solve(G.T @ B, G.T @ h)
