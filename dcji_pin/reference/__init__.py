"""Closed-form references from the paper, used only to test the generic Pinocchio path.

Nothing in the product (system, planner, CLI ``plan`` / ``paper``) calls these: the robot's
M(q) comes from CRBA on the URDF and G(q) from the constraints of the model file. The
closed forms here are the independent check that the URDF and the model files describe the
paper's robot (:mod:`dcji_pin.reference.trident_snake`).
"""

from .trident_snake import (
    G43,
    G44,
    INERTIA_ENTRIES,
    PAPER_COORDINATES,
    PARAMS,
    InertiaEntry,
    M_corrected,
    M_printed,
    TridentSnakeParameters,
    a_phi,
    model_q_from_paper,
    model_v_from_paper,
    paper_G_from_system,
    paper_M_from_robot,
    paper_q_from_model,
    paper_v_from_model,
    paper_v_indices,
)

__all__ = [
    "G43",
    "G44",
    "INERTIA_ENTRIES",
    "PAPER_COORDINATES",
    "PARAMS",
    "InertiaEntry",
    "M_corrected",
    "M_printed",
    "TridentSnakeParameters",
    "a_phi",
    "model_q_from_paper",
    "model_v_from_paper",
    "paper_G_from_system",
    "paper_M_from_robot",
    "paper_q_from_model",
    "paper_v_from_model",
    "paper_v_indices",
]
