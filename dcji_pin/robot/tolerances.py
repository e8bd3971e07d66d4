"""The numerical tolerances of the system's rows: the rank of A(q) and the condition of
N(q) = [A; S], and the check that a configuration is finite before either is computed."""

from __future__ import annotations

import numpy as np

from ..errors.inputs import ProblemError

__all__ = ["COND_MAX", "RANK_RTOL", "finite_configuration"]

RANK_RTOL = 1e-9
"""Relative tolerance of the rank of A(q): σ_i counts when σ_i > RANK_RTOL · max(σ_1, 1)."""
COND_MAX = 1e10
"""[A; S] counts as singular when its 1-norm condition number exceeds this."""


def finite_configuration(q) -> np.ndarray:
    """q as a float array (nq,).

    Raises:
        ProblemError: q has a NaN or an infinity (its rank and singular values are undefined).
    """
    q = np.asarray(q, dtype=float)
    if not np.all(np.isfinite(q)):
        raise ProblemError("q", q.tolist(), "the configuration must be finite (no NaN or inf)")
    return q
