"""State and input constraints: obstacles, joint limits and input bounds, with the end point kept.

* :mod:`.terms`: every constraint as a slack s(t) ≥ 0 along the motion and its penalty
  φ(g) = max(0, g)³ as a :class:`~dcji_pin.motion.costs.RunningCost`;
* :mod:`.report`: each constraint's worst value along a (dense, accurate) motion, and the
  checks that make an infeasible problem an error before planning;
* :mod:`.stage`: the planning stage that drives the penalties to zero while K(λ) = y_d
  (extra outputs with a regularised "imbalanced" Jacobian, or a null-space descent).

The maths and the benchmark: docs, "Constraints".
"""

from .report import check_feasible, report, require
from .stage import METHODS, EnforceOptions, enforce
from .terms import Clearance, Constraint, InputBound, JointLimitSide, Penalty, build

__all__ = ["METHODS", "Clearance", "Constraint", "EnforceOptions", "InputBound",
           "JointLimitSide", "Penalty", "build", "check_feasible", "enforce", "report", "require"]
