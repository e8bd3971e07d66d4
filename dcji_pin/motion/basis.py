"""Control bases P(t) (m × s): u(t) = P(t) λ (paper, eq. 38).

P(t) = blockdiag(P_1(t), ..., P_m(t)), every P_i(t) = [f_1(t), ..., f_k(t)] the same k
functions, s = m k. λ is laid out input by input: λ = (λ_1 (k,), ..., λ_m (k,)), so that
u(t) = Λ f(t) with Λ = λ.reshape(m, k).

Families:

* :class:`TrigBasis`: 1, sin ωt, cos ωt, ..., sin hωt, cos hωt with ω = 2π/T (k = 2h + 1).
  Orthonormal on [0, T] (∫ PᵀP dt = I_s, as the paper says) when ``normalized``: 1/√T,
  √(2/T) sin, √(2/T) cos; raw otherwise.
* :class:`LegendreBasis`: shifted Legendre polynomials P_n(2t/T − 1), n = 0..degree
  (k = degree + 1); orthonormal with the factor √((2n + 1)/T).

The normalisation changes the Moore–Penrose inverse (its metric on λ is the identity) but not
the DCJI (its metric R(λ) transforms with the basis).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.polynomial import legendre as npleg

from ..errors import ProblemError

if TYPE_CHECKING:
    from ..spec import BasisSpec

__all__ = ["MAX_FUNCTIONS", "Basis", "LegendreBasis", "TrigBasis", "make_basis"]


MAX_FUNCTIONS = 1_000_000
"""The most functions per input a basis may have: its metric holds k² numbers per grid node
and the grid needs at least k nodes, so a larger basis fits in no machine's memory (the plan's
estimate, :mod:`dcji_pin.motion.resources`, refuses far smaller ones)."""


def _check_size(k: int, field: str, value: int) -> None:
    if k > MAX_FUNCTIONS:
        raise ProblemError(field, value, f"k = {k} functions per input, more than any plan can "
                                         f"hold (MAX_FUNCTIONS = {MAX_FUNCTIONS})")


class Basis:
    """A control basis on [0, T] for m inputs with k functions each (s = m k).

    Attributes:
        T: horizon [s].
        m: number of inputs.
        k: functions per input.
        normalized: orthonormal on [0, T].
    """

    family = "base"

    def __init__(self, T: float, m: int, k: int, normalized: bool = True):
        if not (isinstance(T, (int, float)) and math.isfinite(T) and T > 0):
            raise ProblemError("T", T, "the horizon must be a finite number > 0")
        if m < 1:
            raise ProblemError("m", m, "at least one input is needed")
        if k < 1:
            raise ProblemError("basis", k, "at least one function per input is needed")
        self.T = float(T)
        self.m = int(m)
        self.k = int(k)
        self.normalized = bool(normalized)

    @property
    def s(self) -> int:
        """Dimension of λ, s = m k."""
        return self.m * self.k

    def functions(self, t: np.ndarray | float) -> np.ndarray:
        """f(t): values of the k functions, (k,) for scalar t or (N, k) for t (N,)."""
        raise NotImplementedError

    def rates(self, t: np.ndarray | float) -> np.ndarray:
        """ḟ(t) [1/s]: the functions' time derivatives, shaped as :meth:`functions`."""
        raise NotImplementedError

    def u_rate(self, lam: np.ndarray, t: np.ndarray | float) -> np.ndarray:
        """u̇(t) = Ṗ(t) λ: (m,) for scalar t, (N, m) for t (N,)."""
        Lam = np.asarray(lam, dtype=float).reshape(self.m, self.k)
        return self.rates(t) @ Lam.T

    def P(self, t: float) -> np.ndarray:
        """P(t), (m, s), block diagonal."""
        f = self.functions(float(t))
        return np.kron(np.eye(self.m), f[None, :])

    def u(self, lam: np.ndarray, t: np.ndarray | float) -> np.ndarray:
        """u(t) = P(t) λ: (m,) for scalar t, (N, m) for t (N,)."""
        Lam = np.asarray(lam, dtype=float).reshape(self.m, self.k)
        f = self.functions(t)
        return f @ Lam.T

    def describe(self) -> dict:
        """A JSON-ready description."""
        return {"family": self.family, "T": self.T, "m": self.m, "k": self.k, "s": self.s,
                "normalized": self.normalized}


class TrigBasis(Basis):
    """Trigonometric series: constant + ``harmonics`` harmonics, ω = 2π/T."""

    family = "trig"

    def __init__(self, T: float, m: int, harmonics: int = 2, normalized: bool = True):
        if harmonics < 0:
            raise ProblemError("harmonics", harmonics, "must be >= 0")
        _check_size(2 * harmonics + 1, "harmonics", harmonics)
        self.harmonics = int(harmonics)
        super().__init__(T, m, 2 * harmonics + 1, normalized)
        self.omega = 2.0 * math.pi / self.T
        if normalized:
            self._scale = np.array([1.0 / math.sqrt(self.T)]
                                   + [math.sqrt(2.0 / self.T)] * (2 * self.harmonics))
        else:
            self._scale = np.ones(self.k)
        self._n = np.repeat(np.arange(1, self.harmonics + 1), 2)
        self._omegas = [float(w) for w in (self._n * self.omega)[0::2]]  # nω, n = 1..h

    def functions(self, t):
        if isinstance(t, float):  # one time (the continuous integration's every call)
            out = [1.0]
            for w in self._omegas:  # the phases t · nω, as the vectorised path rounds them
                out += (math.sin(t * w), math.cos(t * w))
            return np.array(out) * self._scale
        t_arr = np.asarray(t, dtype=float)
        ph = np.multiply.outer(t_arr, self._n * self.omega)  # (..., 2h)
        out = np.empty((*t_arr.shape, self.k))
        out[..., 0] = 1.0
        out[..., 1::2] = np.sin(ph[..., 0::2])
        out[..., 2::2] = np.cos(ph[..., 1::2])
        return out * self._scale

    def rates(self, t):
        t_arr = np.asarray(t, dtype=float)
        w = self._n * self.omega  # (2h,): nω for each sin, cos pair
        ph = np.multiply.outer(t_arr, w)
        out = np.zeros((*t_arr.shape, self.k))
        out[..., 1::2] = w[0::2] * np.cos(ph[..., 0::2])
        out[..., 2::2] = -w[1::2] * np.sin(ph[..., 1::2])
        return out * self._scale

    def describe(self) -> dict:
        return {**super().describe(), "harmonics": self.harmonics}


class LegendreBasis(Basis):
    """Shifted Legendre polynomials of degree 0..``degree`` on [0, T]."""

    family = "legendre"

    def __init__(self, T: float, m: int, degree: int = 4, normalized: bool = True):
        if degree < 0:
            raise ProblemError("degree", degree, "must be >= 0")
        _check_size(degree + 1, "degree", degree)
        self.degree = int(degree)
        super().__init__(T, m, degree + 1, normalized)
        n = np.arange(self.k)
        self._scale = np.sqrt((2 * n + 1) / self.T) if normalized else np.ones(self.k)

    def functions(self, t):
        t_arr = np.asarray(t, dtype=float)
        x = 2.0 * t_arr / self.T - 1.0
        out = npleg.legvander(x.ravel(), self.degree).reshape(*x.shape, self.k)  # (..., k)
        return out * self._scale

    def rates(self, t):
        t_arr = np.asarray(t, dtype=float)
        x = 2.0 * t_arr / self.T - 1.0
        # d/dt P_n(x) = (2/T) P_n'(x): the derivative's Legendre coefficients, column by column
        d = npleg.legder(np.eye(self.k), axis=0) if self.k > 1 else np.zeros((1, 1))
        d = np.vstack([d, np.zeros((self.k - d.shape[0], self.k))])
        V = npleg.legvander(x.ravel(), self.degree) @ d
        return V.reshape(*x.shape, self.k) * (2.0 / self.T) * self._scale

    def describe(self) -> dict:
        return {**super().describe(), "degree": self.degree}


def make_basis(spec: BasisSpec, T: float, m: int) -> Basis:
    """A basis from a model file's :class:`~dcji_pin.spec.BasisSpec`."""
    if spec.family == "trig":
        return TrigBasis(T, m, spec.harmonics, spec.normalized)
    if spec.family == "legendre":
        return LegendreBasis(T, m, spec.harmonics, spec.normalized)
    raise ProblemError("basis.family", spec.family, "must be 'trig' or 'legendre'")
