"""Closed-form references from the paper, used only to test the generic Pinocchio path.

Nothing in the product (system, planner, CLI ``plan`` / ``paper``) calls these: the robot's
M(q) comes from CRBA on the URDF and G(q) from the constraints of the model file. The
closed forms here are the independent check that the URDF and the model files describe the
paper's robot (:mod:`dcji_pin.studies.reference.trident_snake`).
"""

from . import trident_snake
from .trident_snake import *  # noqa: F403 - the names of trident_snake.__all__

__all__ = list(trident_snake.__all__)
