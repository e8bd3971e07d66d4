"""dcji-pin: Jacobian-inverse motion planning of non-holonomic robots on Pinocchio."""
from .results import load_result, save_plan
from .system import System, load

__all__ = ["System", "load", "load_result", "save_plan"]
__version__ = "0.1.0"
