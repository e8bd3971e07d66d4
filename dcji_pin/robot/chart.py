"""The named coordinates c of a model with spherical joints: a chart of the configuration manifold.

Every model has named coordinates c ∈ R^nv with q(c) = integrate(q_neutral, c) (see
:mod:`dcji_pin.robot.model`). For abelian joints (prismatic, revolute, continuous) this map is a
group homomorphism, q(c) ⊕ δ = q(c + δ), so ċ = v and tangent derivatives are derivatives in
c. A spherical joint's three coordinates are its *rotation vector* φ (R = exp₃(φ) relative to
the neutral orientation, nq = 4: the quaternion in q; nv = 3: the angular velocity ω in the
joint's own axes), for which exp₃(φ) exp₃(δ) ≠ exp₃(φ + δ). There

    ω = J_r(φ) φ̇,    φ̇ = J_r(φ)⁻¹ ω,
    J_r(φ)  = I − (1 − cos θ)/θ² [φ]× + (θ − sin θ)/θ³ [φ]×²      (θ = |φ|),
    J_r⁻¹(φ) = I + ½ [φ]× + β(θ) [φ]×²,   β(θ) = 1/θ² − (1 + cos θ)/(2θ sin θ),

(J_r is Pinocchio's ``dIntegrate`` at q_neutral, its inverse ``dDifference``), and

    ∂(J_r⁻¹(φ) w)/∂φ = −½ [w]× + β (φ wᵀ + (φ·w) I − 2 w φᵀ) + (β′(θ)/θ) (φ × (φ × w)) φᵀ

at fixed w. The chart is regular for θ < 2π (it covers every rotation, and a continuous
motion keeps its φ continuous through θ = π, where the principal logarithm would jump). The
rollout (:mod:`dcji_pin.motion.rollout`) and the accurate integration
(:mod:`dcji_pin.motion.continuous`) integrate ċ = T(c) v with T = blockdiag(I, J_r⁻¹(φ), ...);
their sensitivities Ξ = ∂c/∂λ become tangent vectors by J_r (∂q/∂λ = J_r(c) Ξ in the tangent
space at q(c)).

The chart's singularity at |φ| = 2π is kept away by re-centring: between steps, a rotation
vector beyond |φ| = 3π/2 is replaced by the same rotation's φ (1 − 2π/|φ|), and the
sensitivities by its Jacobian (:meth:`Chart.recentre`); the coordinates then jump, as an
angle wrapped by 2π does, while q and every output move on continuously.

A free-flyer joint (``robot.root = "free_flyer"``, Pinocchio's ``JointModelFreeFlyer``: nq = 7,
the position p and the orientation's unit quaternion; nv = 6, the body twist (v, ω) in the
joint's own axes) has the six coordinates c = (p, φ): its position x, y, z [m] in the parent's
axes and the rotation vector φ of its orientation, R = exp₃(φ). Its q(c) is not
integrate(q_neutral, c) (that is exp₆, whose translation is not p) but (p, quat(exp₃ φ)), so

    ṗ = R(φ) v,   φ̇ = J_r⁻¹(φ) ω,   ∂(R(φ) w)/∂φ = −R(φ) [w]× J_r(φ)  (fixed w),

and a tangent step δc is the twist (R(φ)ᵀ δp, J_r(φ) δφ): T = blockdiag(R, J_r⁻¹), and the
tangent map J_r of :meth:`Chart.Jr` = blockdiag(Rᵀ, J_r). :meth:`Chart.q_of` and
:meth:`Chart.c_of` are the two maps between c and q.

For a model whose joints are all abelian, :func:`chart_of` returns None and no code path
changes.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

__all__ = ["FREE_FLYER", "RECENTRE", "Chart", "chart_of", "jr", "jr_inv", "jr_inv_derivative"]

SPHERICAL = "JointModelSpherical"
FREE_FLYER = "JointModelFreeFlyer"

RECENTRE = 1.5 * math.pi
"""Beyond this |φ| [rad] a rotation vector is re-centred to the same rotation's 2π − |φ|
(:meth:`Chart.recentre`), between integration steps: J_r⁻¹ grows as |φ| → 2π."""

_SMALL = 1e-3
"""Below this θ [rad] the coefficients are their Taylor series (their closed forms cancel)."""


def _skew(phi: np.ndarray) -> np.ndarray:
    """[φ]× for every row of φ (n, 3): (n, 3, 3)."""
    S = np.zeros((*phi.shape[:-1], 3, 3))
    S[..., 0, 1], S[..., 0, 2], S[..., 1, 2] = -phi[..., 2], phi[..., 1], -phi[..., 0]
    S[..., 1, 0], S[..., 2, 0], S[..., 2, 1] = phi[..., 2], -phi[..., 1], phi[..., 0]
    return S


def _coefficients(theta: np.ndarray):
    """(a, b, β, β′/θ) at every θ (n,): J_r = I − a [φ]× + b [φ]×², J_r⁻¹ = I + ½ [φ]× + β [φ]×²
    (module docstring); Taylor series below :data:`_SMALL`, where the closed forms cancel."""
    theta = np.asarray(theta, dtype=float)
    small = theta < _SMALL
    t = np.where(small, 1.0, theta)  # the closed forms, evaluated away from 0
    half = 0.5 * t
    cot, csc2 = np.cos(half) / np.sin(half), 1.0 / np.sin(half) ** 2
    a = (1.0 - np.cos(t)) / t ** 2
    b = (t - np.sin(t)) / t ** 3
    beta = 1.0 / t ** 2 - cot / (2.0 * t)
    d_beta = (-2.0 / t ** 3 + (t * csc2 + 2.0 * cot) / (4.0 * t ** 2)) / t
    t2 = theta * theta
    a = np.where(small, 0.5 - t2 / 24.0 + t2 * t2 / 720.0, a)
    b = np.where(small, 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0, b)
    beta = np.where(small, 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0, beta)
    d_beta = np.where(small, 1.0 / 360.0 + t2 / 7560.0, d_beta)
    return a, b, beta, d_beta


def jr(phi: np.ndarray) -> np.ndarray:
    """J_r(φ) (..., 3, 3) of φ (..., 3): ω = J_r(φ) φ̇ for R = exp₃(φ) (Pinocchio's ``Jexp3``)."""
    phi = np.asarray(phi, dtype=float)
    a, b, _, _ = _coefficients(np.linalg.norm(phi, axis=-1))
    S = _skew(phi)
    return np.eye(3) - a[..., None, None] * S + b[..., None, None] * (S @ S)


def jr_inv(phi: np.ndarray) -> np.ndarray:
    """J_r⁻¹(φ) (..., 3, 3) of φ (..., 3): φ̇ = J_r⁻¹(φ) ω, regular for |φ| < 2π."""
    phi = np.asarray(phi, dtype=float)
    _, _, beta, _ = _coefficients(np.linalg.norm(phi, axis=-1))
    S = _skew(phi)
    return np.eye(3) + 0.5 * S + beta[..., None, None] * (S @ S)


def jr_inv_derivative(phi: np.ndarray, w: np.ndarray) -> np.ndarray:
    """∂(J_r⁻¹(φ) w)/∂φ at fixed w (..., 3, 3), for φ, w (..., 3) (module docstring)."""
    phi, w = np.asarray(phi, dtype=float), np.asarray(w, dtype=float)
    _, _, beta, d_beta = _coefficients(np.linalg.norm(phi, axis=-1))
    pw = np.sum(phi * w, axis=-1)[..., None, None]
    S = _skew(phi)
    ppw = (S @ (S @ w[..., None]))[..., 0]  # φ × (φ × w)
    outer = np.einsum("...i,...j->...ij", phi, w)
    return (-0.5 * _skew(w)
            + beta[..., None, None] * (outer + pw * np.eye(3)
                                       - 2.0 * np.swapaxes(outer, -1, -2))
            + d_beta[..., None, None] * np.einsum("...i,...j->...ij", ppw, phi))


class Chart:
    """The maps between ċ and v of a model with spherical joints (module docstring).

    Args:
        blocks: the velocity index of each rotation vector's first coordinate (a spherical
            joint's first dof; a free flyer's fourth).
        nv: the velocity dimension.
        free: for each free-flyer joint, (the velocity index of its first dof, the
            configuration index of its first entry): its position block, whose rotation
            vector is the block 3 further on (in ``blocks`` too).
    """

    def __init__(self, blocks: tuple[int, ...], nv: int,
                 free: tuple[tuple[int, int], ...] = ()):
        self.blocks = tuple(int(b) for b in blocks)
        self.nv = int(nv)
        self.free = tuple((int(b), int(iq)) for b, iq in free)

    def q_of(self, model: pin.Model, q_neutral: np.ndarray, c: np.ndarray) -> np.ndarray:
        """q(c) (nq,): integrate(q_neutral, c), with each free flyer's position set to p
        (exp₆'s rotation is exp₃(φ) already; its translation is not p)."""
        q = pin.integrate(model, q_neutral, c)
        for b, iq in self.free:
            q[iq:iq + 3] = c[b:b + 3]
        return q

    def c_of(self, model: pin.Model, q_neutral: np.ndarray, q: np.ndarray) -> np.ndarray:
        """c(q) (nv,): difference(q_neutral, q), with each free flyer's position p."""
        c = pin.difference(model, q_neutral, q)
        for b, iq in self.free:
            c[b:b + 3] = q[iq:iq + 3]
        return c

    def rate(self, c: np.ndarray, v: np.ndarray) -> np.ndarray:
        """ċ = T(c) v, (nv,): J_r⁻¹(φ) ω = ω + ½ φ × ω + β φ × (φ × ω) at each spherical joint."""
        out = np.array(v, dtype=float)
        for b in self.blocks:
            x, y, z = (float(a) for a in c[b:b + 3])
            p, q, r = (float(a) for a in v[b:b + 3])
            theta = math.sqrt(x * x + y * y + z * z)
            if theta < _SMALL:
                t2 = theta * theta
                beta = 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0
            else:
                beta = 1.0 / theta ** 2 - 1.0 / (2.0 * theta * math.tan(0.5 * theta))
            cx, cy, cz = y * r - z * q, z * p - x * r, x * q - y * p        # φ × ω
            out[b] = p + 0.5 * cx + beta * (y * cz - z * cy)
            out[b + 1] = q + 0.5 * cy + beta * (z * cx - x * cz)
            out[b + 2] = r + 0.5 * cz + beta * (x * cy - y * cx)
        for b, _ in self.free:  # ṗ = R(φ) v
            out[b:b + 3] = pin.exp3(np.asarray(c[b + 3:b + 6], dtype=float)) @ v[b:b + 3]
        return out

    def recentre(self, c: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """c with every rotation vector beyond |φ| > :data:`RECENTRE` replaced by the same
        rotation's φ' = φ (1 − 2π/|φ|) (|φ'| = 2π − |φ|), and ∂c'/∂c (nv, nv); None when no
        block is that far. ∂φ'/∂φ = I − 2π (I − n nᵀ)/|φ|, n = φ/|φ|."""
        out, W = None, None
        for b in self.blocks:
            phi = c[b:b + 3]
            theta = float(np.linalg.norm(phi))
            if theta <= RECENTRE:
                continue
            if out is None:
                out, W = np.array(c, dtype=float), np.eye(self.nv)
            n = phi / theta
            out[b:b + 3] = phi - 2.0 * math.pi * n
            W[b:b + 3, b:b + 3] = np.eye(3) - 2.0 * math.pi * (np.eye(3) - np.outer(n, n)) / theta
        return None if out is None else (out, W)

    def _blocks(self, C: np.ndarray, fn) -> np.ndarray:
        """The (n, nv, nv) matrices with fn's blocks (n, 3, 3) at the spherical joints."""
        C = np.atleast_2d(C)
        out = np.zeros((len(C), self.nv, self.nv))
        for b in self.blocks:
            out[:, b:b + 3, b:b + 3] = fn(b)
        return out

    def _rotations(self, C: np.ndarray) -> dict[int, np.ndarray]:
        """R(φ) (n, 3, 3) of each free flyer (by its first velocity index) at every row of C."""
        return {b: np.array([pin.exp3(phi) for phi in C[:, b + 3:b + 6]]) for b, _ in self.free}

    def T(self, C: np.ndarray) -> np.ndarray:
        """T(c) = ∂ċ/∂v at every row of C (n, nv): (n, nv, nv), J_r⁻¹ blocks (and a free
        flyer's R(φ)), else I."""
        C = np.atleast_2d(C)
        out = self._blocks(C, lambda b: jr_inv(C[:, b:b + 3]) - np.eye(3))
        for b, R in self._rotations(C).items():
            out[:, b:b + 3, b:b + 3] = R - np.eye(3)
        return out + np.eye(self.nv)

    def Jr(self, C: np.ndarray) -> np.ndarray:
        """∂q/∂c in the tangent space at every row of C (n, nv): (n, nv, nv), J_r blocks (and
        a free flyer's R(φ)ᵀ)."""
        C = np.atleast_2d(C)
        out = self._blocks(C, lambda b: jr(C[:, b:b + 3]) - np.eye(3))
        for b, R in self._rotations(C).items():
            out[:, b:b + 3, b:b + 3] = np.swapaxes(R, 1, 2) - np.eye(3)
        return out + np.eye(self.nv)

    def rate_derivative(self, C: np.ndarray, V: np.ndarray) -> np.ndarray:
        """∂(T(c) w)/∂c at w = v for every row of C, V (n, nv): (n, nv, nv); a free flyer's
        ∂(R(φ) w)/∂φ = −R [w]× J_r(φ) besides the J_r⁻¹ blocks."""
        C, V = np.atleast_2d(C), np.atleast_2d(V)
        out = self._blocks(C, lambda b: jr_inv_derivative(C[:, b:b + 3], V[:, b:b + 3]))
        for b, R in self._rotations(C).items():
            out[:, b:b + 3, b + 3:b + 6] = -R @ _skew(V[:, b:b + 3]) @ jr(C[:, b + 3:b + 6])
        return out

    def in_coordinates(self, C: np.ndarray, V: np.ndarray, G: np.ndarray,
                       dGu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(∂ċ/∂u, ∂ċ/∂c) of ċ = T(c) G(q(c)) u at n stages: C, V = G u (n, nv), G (n, nv, m),
        ∂(G u)/∂q (n, nv, nv) in the tangent space.

        ∂ċ/∂u = T G (n, nv, m); ∂ċ/∂c = ∂(T w)/∂c|_{w=v} + T ∂(G u)/∂q J_r (n, nv, nv).
        """
        T = self.T(C)
        return T @ G, self.rate_derivative(C, V) + T @ dGu @ self.Jr(C)


def chart_of(model: pin.Model) -> Chart | None:
    """The :class:`Chart` of a model with spherical or free-flyer joints, or None (all joints
    abelian)."""
    joints = [model.joints[j] for j in range(1, model.njoints)]
    free = tuple((j.idx_v, j.idx_q) for j in joints if j.shortname() == FREE_FLYER)
    blocks = tuple(sorted([j.idx_v for j in joints if j.shortname() == SPHERICAL]
                          + [b + 3 for b, _ in free]))
    return Chart(blocks, model.nv, free) if blocks else None
