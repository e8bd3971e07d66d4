"""Goals and horizons no plan can come of, refused before the planner runs.

Two rules, both from what double-precision numbers hold (ε = 2.2e-16, the largest double
1.8e308):

* **Outputs and coordinates resolvable to the certified tolerance**: every component of the
  goal y_d and of the start c0 satisfies |x| · ε ≤ ``tol_continuous``. Doubles near x are
  |x| ε apart, so beyond that the certified end point ‖k(q(T)) − y_d‖ ≤ tol_continuous cannot
  even be written down (with the default tol_continuous = 1e-6: |x| ≤ 4.5e9 m or rad). The
  discrete ``tol`` is not used: a tol no double can meet (1e-300) is a way to run a scheme
  to its iteration limit.
* **A horizon whose powers stay finite**: :data:`T_MIN` ≤ T ≤ :data:`T_MAX`. With the
  normalised basis the inputs scale as 1/T, the sensitivities Ξ as √T to T, the mobility
  matrix J Jᵀ as T to T², and the inverses and condition checks form products of these up
  to the third power; T = 1e100 plans as T = 1 does (the trident snake's default goal: the
  same 35 rollouts), T = 1e300 fails only after every alternative on every grid.

:func:`check_scales` raises :class:`~dcji_pin.errors.OutOfRange` with the rule in its message.
"""

from __future__ import annotations

import numpy as np

from ..errors import OutOfRange

__all__ = ["EPS", "T_MAX", "T_MIN", "check_scales"]

EPS = float(np.finfo(float).eps)
"""The spacing of doubles relative to their size, 2.2e-16."""
T_MIN, T_MAX = 1e-100, 1e100
"""The horizons [s] the planner accepts (see the module docstring)."""


def check_scales(goal: np.ndarray, c0: np.ndarray, T: float, tol: float,
                 tol_option: str = "tol_continuous") -> None:
    """Refuse a goal y_d (r,), start c0 (nv,) or horizon T [s] outside the rules of the module
    (``tol``: the certified tolerance, ``tol_continuous``, named ``tol_option``).

    Raises:
        OutOfRange: naming the field, the value and the rule.
    """
    bound = tol / EPS
    for field, values in (("goal", goal), ("q0", c0)):
        values = np.asarray(values, dtype=float)
        worst = float(np.max(np.abs(values))) if values.size else 0.0
        if worst > bound:
            raise OutOfRange(field, values.tolist(),
                             f"max |{field}_i| = {worst:.3g} is beyond {tol_option} / eps = "
                             f"{bound:.3g}: doubles near it are {worst * EPS:.3g} apart, more "
                             f"than {tol_option} = {tol:g}, so no plan can reach it (the rule: "
                             f"max |{field}_i| * eps <= {tol_option})")
    if not T_MIN <= T <= T_MAX:
        raise OutOfRange("T", T, f"the horizon must lie in [{T_MIN:g}, {T_MAX:g}] s: the "
                                 f"planner forms products of up to the third power of T and "
                                 f"1/T, which doubles hold only there")
