"""Right inverses of the parametric Jacobian J (r × s), interchangeable objects.

* :class:`MoorePenrose`: J# = Jᵀ (J Jᵀ)⁻¹ — min ‖Δλ‖ (eq. 19, parametric); its mobility
  matrix is J Jᵀ (eq. 15).
* :class:`DynamicallyConsistent`: J# = R⁻¹ Jᵀ (J R⁻¹ Jᵀ)⁻¹ (eq. 40) — min Δλᵀ R Δλ, the
  kinetic-energy metric of the reduced inertia F; its mobility matrix is D = J R⁻¹ Jᵀ.
  It satisfies the consistency condition J R⁻¹ (I − Jᵀ J#ᵀ) = 0 (eq. 37).
* :class:`Damped`: the singularity-robust form W⁻¹ Jᵀ (J W⁻¹ Jᵀ + μ² I)⁻¹ of either metric
  (W = I or R); not an exact right inverse (J J# = I − μ² (·)⁻¹), but bounded near
  singularities.

Every inverse also returns σ_min of its mobility matrix, which the planner compares with its
singularity threshold. The mobility matrices are symmetric positive semi-definite, so σ_min is
their smallest eigenvalue; since R > 0, D and J Jᵀ lose rank together. A matrix that cannot be
factored at all (a zero row of J, an exactly singular R) raises
:class:`~dcji_pin.errors.SingularMatrixError` with its σ_min and σ_max, never a bare
``LinAlgError`` and never a non-finite J#.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..errors import SingularMatrixError

__all__ = ["INVERSES", "Damped", "DynamicallyConsistent", "InverseResult", "JacobianInverse",
           "MoorePenrose", "make_inverse"]


@dataclass
class InverseResult:
    """J# and the health of the mobility matrix it came from.

    Attributes:
        Jsharp: the right inverse, (s, r).
        sigma_min: smallest singular value of the mobility matrix (r, r).
        sigma_max: largest singular value of the mobility matrix.
    """

    Jsharp: np.ndarray
    sigma_min: float
    sigma_max: float

    @property
    def condition(self) -> float:
        """σ_max / σ_min of the mobility matrix (inf when singular)."""
        return self.sigma_max / self.sigma_min if self.sigma_min > 0 else float("inf")


class JacobianInverse:
    """Base class: ``inverse(J, R)`` returns an :class:`InverseResult`."""

    name = "base"
    uses_metric = False

    def mobility(self, J: np.ndarray, R: np.ndarray | None) -> np.ndarray:
        """The mobility matrix of this inverse, (r, r)."""
        raise NotImplementedError

    def inverse(self, J: np.ndarray, R: np.ndarray | None = None) -> InverseResult:
        """J# (s, r) for J (r, s) and, for the DC metric, R (s, s)."""
        raise NotImplementedError

    def __call__(self, J: np.ndarray, R: np.ndarray | None = None) -> np.ndarray:
        return self.inverse(J, R).Jsharp

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


def _eig_range(A: np.ndarray) -> tuple[float, float]:
    w = np.linalg.eigvalsh(0.5 * (A + A.T))
    return float(max(w[0], 0.0)), float(w[-1])


def _solve_spd(A: np.ndarray, B: np.ndarray, name: str) -> np.ndarray:
    """A⁻¹ B for symmetric positive definite A (Cholesky; LU if Cholesky fails).

    Raises:
        SingularMatrixError: neither factorisation works or the solution is not finite
            (``name`` says which matrix A is).
    """
    try:
        return sla.cho_solve(sla.cho_factor(A), B)
    except np.linalg.LinAlgError:
        pass
    try:
        X = np.linalg.solve(A, B)
    except np.linalg.LinAlgError:
        X = None
    if X is None or not np.all(np.isfinite(X)):
        lo, hi = _eig_range(A)
        raise SingularMatrixError(name, lo, hi)
    return X


class MoorePenrose(JacobianInverse):
    """The Jacobian pseudoinverse J# = Jᵀ (J Jᵀ)⁻¹."""

    name = "MP"

    def mobility(self, J, R=None):
        return J @ J.T

    def inverse(self, J, R=None):
        A = J @ J.T
        lo, hi = _eig_range(A)
        return InverseResult(_solve_spd(A, J, "J Jᵀ").T, lo, hi)


class DynamicallyConsistent(JacobianInverse):
    """The DCJI J# = R⁻¹ Jᵀ (J R⁻¹ Jᵀ)⁻¹ with R = ∫ Pᵀ F P dt (eq. 40)."""

    name = "DC"
    uses_metric = True

    def mobility(self, J, R=None):
        return J @ _solve_spd(R, J.T, "R")

    def inverse(self, J, R=None):
        if R is None:
            raise ValueError("the DCJI needs the metric R(λ)")
        RinvJt = _solve_spd(R, J.T, "R")  # (s, r)
        D = J @ RinvJt
        lo, hi = _eig_range(D)
        return InverseResult(RinvJt @ _solve_spd(D, np.eye(D.shape[0]), "J R⁻¹ Jᵀ"), lo, hi)


class Damped(JacobianInverse):
    """Singularity-robust inverse W⁻¹ Jᵀ (J W⁻¹ Jᵀ + μ² I)⁻¹, W = I ("mp") or R ("dc").

    Args:
        damping: μ (units of the output).
        metric: "dc" (W = R) or "mp" (W = I).
    """

    name = "damped"

    def __init__(self, damping: float = 1e-3, metric: str = "dc"):
        if not damping >= 0:
            raise ValueError(f"damping must be >= 0, got {damping}")
        if metric not in ("dc", "mp"):
            raise ValueError(f"metric must be 'dc' or 'mp', got {metric!r}")
        self.damping = float(damping)
        self.metric = metric
        self.uses_metric = metric == "dc"

    def mobility(self, J, R=None):
        return J @ _solve_spd(R, J.T, "R") if self.metric == "dc" else J @ J.T

    def inverse(self, J, R=None):
        WinvJt = _solve_spd(R, J.T, "R") if self.metric == "dc" else J.T
        A = J @ WinvJt
        lo, hi = _eig_range(A)
        A_damped = A + self.damping**2 * np.eye(A.shape[0])
        name = "J R⁻¹ Jᵀ + μ² I" if self.metric == "dc" else "J Jᵀ + μ² I"
        return InverseResult(WinvJt @ _solve_spd(A_damped, np.eye(A.shape[0]), name), lo, hi)

    def __repr__(self) -> str:
        return f"Damped(damping={self.damping}, metric={self.metric!r})"


INVERSES = {"mp": MoorePenrose, "dc": DynamicallyConsistent, "damped": Damped}


def make_inverse(name: str, damping: float = 1e-3) -> JacobianInverse:
    """An inverse by name: "mp", "dc" or "damped" (DC metric, damping μ).

    Raises:
        ProblemError: unknown name.
    """
    from ..errors import ProblemError

    key = name.lower() if isinstance(name, str) else None
    if key not in INVERSES:
        raise ProblemError("inverse", name, f"must be one of {', '.join(INVERSES)}")
    return Damped(damping) if key == "damped" else INVERSES[key]()
