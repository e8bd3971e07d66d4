"""Rest-to-rest plans: u(0) = 0 and/or u(T) = 0 exactly, by planning in a subspace of λ.

u(t) = P(t) λ with P(t) = blockdiag(f(t)ᵀ, ..., f(t)ᵀ) (:mod:`dcji_pin.motion.basis`). The rest
conditions P(0) λ = 0 ("start"), P(T) λ = 0 ("end") or both are, input by input, c λ_i = 0
with the rows c = f(0)ᵀ, f(T)ᵀ (k,). Their null space has an orthonormal basis Z_f
(k × (k − rank c)), and every λ of the subspace is λ = Z μ with Z = blockdiag(Z_f, ..., Z_f)
(s × s'). Then P(t) Z = blockdiag((Z_fᵀ f(t))ᵀ, ...): the subspace is itself a basis, the
functions g(t) = Z_fᵀ f(t) (:class:`RestBasis`). Planning on it, every part of the planner
works in the subspace unchanged: the endogenous Jacobian is J Z, the DCJI metric Zᵀ R Z,
the homotopy, the certification, the state constraints and the optimisation all on μ, and
the start-at-rest rule perturbs μ.

With the trigonometric basis f(T) = f(0) (every function has period T), so "start", "end"
and "both" are the same subspace (one condition per input): a trig plan that starts at rest
also ends at rest. Legendre polynomials give two independent conditions for "both".
"""

from __future__ import annotations

import numpy as np

from ..errors import ProblemError
from .basis import Basis

__all__ = ["REST", "RestBasis", "rest_basis"]

REST = ("none", "start", "end", "both")
"""The values of ``[problem] rest`` and ``--rest``."""
_RANK_RTOL = 1e-10


class RestBasis(Basis):
    """The basis g(t) = Z_fᵀ f(t) of the λ with u(0) = 0 and/or u(T) = 0 (module docstring).

    Args:
        base: the full basis (k functions per input).
        rest: "start", "end" or "both".

    Attributes:
        base: the full basis.
        rest: the rest condition.
        Z_f: the orthonormal null space of the conditions, (k_base, k).

    Raises:
        ProblemError: the conditions leave no function (a basis of one function per input).
    """

    def __init__(self, base: Basis, rest: str):
        if rest not in REST[1:]:
            raise ProblemError("rest", rest, f"must be one of {', '.join(REST)}")
        rows = []
        if rest in ("start", "both") or base.family == "trig":  # trig: f(T) = f(0)
            rows.append(base.functions(0.0))
        if rest in ("end", "both") and base.family != "trig":
            rows.append(base.functions(base.T))
        C = np.array(rows, dtype=float)  # (1 or 2, k_base)
        _, sigma, Vt = np.linalg.svd(C)
        rank = int(np.sum(sigma > _RANK_RTOL * sigma[0]))
        if base.k - rank < 1:
            raise ProblemError("rest", rest, f"a basis of {base.k} function(s) per input has "
                                             f"no non-zero control that is at rest there: use "
                                             f"more harmonics")
        self.base = base
        self.rest = rest
        self.family = base.family
        self.Z_f = Vt[rank:].T.copy()
        super().__init__(base.T, base.m, base.k - rank, base.normalized)

    @property
    def Z(self) -> np.ndarray:
        """Z = blockdiag(Z_f, ..., Z_f), (s_base, s): λ = Z μ."""
        return np.kron(np.eye(self.m), self.Z_f)

    def functions(self, t):
        return self.base.functions(t) @ self.Z_f

    def rates(self, t):
        return self.base.rates(t) @ self.Z_f

    def describe(self) -> dict:
        out = {**self.base.describe(), **super().describe(), "rest": self.rest,
               "k_full": self.base.k}
        out["family"] = self.base.family
        return out


def rest_basis(base: Basis, rest: str) -> Basis:
    """``base`` itself for rest = "none", else its :class:`RestBasis`.

    Raises:
        ProblemError: rest is not one of :data:`REST`, or leaves no function.
    """
    if rest == "none":
        return base
    return RestBasis(base, rest)
