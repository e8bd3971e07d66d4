"""dcji-pin: Jacobian-inverse motion planning of non-holonomic robots on Pinocchio."""
from .system import System, load

__all__ = ["System", "load"]
__version__ = "0.1.0"
