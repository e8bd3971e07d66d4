"""dcji-pin: Jacobian-inverse motion planning of non-holonomic robots on Pinocchio.

The usual way through the package::

    import dcji_pin
    system = dcji_pin.load("trident_snake_body")          # model file → System
    problem = dcji_pin.Problem.from_system(system)         # its default planning problem
    result = dcji_pin.plan(problem, dcji_pin.PlannerOptions(inverse="dc"))
    result.metrics, result.trajectory                      # length/area, t, c(t), u(t)
"""

from . import errors
from .basis import LegendreBasis, TrigBasis
from .constraints import PfaffianRows
from .errors import DcjiError
from .inverses import Damped, DynamicallyConsistent, MoorePenrose
from .outputs import PythonOutput
from .planner import PlannerOptions, PlanResult, Problem, plan
from .results import load_result, save_plan
from .rollout import Rollout
from .system import System, load
from .trajectory import Trajectory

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
__version__ = "0.1.0"
