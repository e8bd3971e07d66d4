"""dcji-pin: Jacobian-inverse motion planning of non-holonomic robots on Pinocchio.

The usual way through the package::

    import dcji_pin
    system = dcji_pin.load("trident_snake_body")          # model file → System
    problem = dcji_pin.Problem.from_system(system)         # its default planning problem
    result = dcji_pin.plan(problem, dcji_pin.PlannerOptions(inverse="dc"))
    result.metrics, result.trajectory                      # length/area, t, c(t), u(t)
"""

from . import errors
from ._version import __version__ as __version__
from .display.result_plots import save_plan
from .errors import DcjiError
from .motion.basis import LegendreBasis, TrigBasis
from .motion.rollout import Rollout
from .motion.trajectory import Trajectory
from .planning.inverses import Damped, DynamicallyConsistent, MoorePenrose
from .planning.planner import PlannerOptions, PlanResult, Problem, plan
from .results.folder import load_result
from .robot.outputs import PythonOutput
from .robot.system import System, load
from .robot.wheel_constraints import PfaffianRows

__all__ = [
    "Damped",
    "DcjiError",
    "DynamicallyConsistent",
    "LegendreBasis",
    "MoorePenrose",
    "PfaffianRows",
    "PlanResult",
    "PlannerOptions",
    "Problem",
    "PythonOutput",
    "Rollout",
    "System",
    "Trajectory",
    "TrigBasis",
    "errors",
    "load",
    "load_result",
    "plan",
    "save_plan",
]
