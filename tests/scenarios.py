"""Constrained problems shared by the tests (each test checks its result independently)."""

from __future__ import annotations

from dcji_pin.obstacles import Circle
from dcji_pin.planning.planner import Problem


def parking(system) -> Problem:
    """Parallel parking between two round obstacles 0.7 m apart (the robot a 0.1 m disc)."""
    return Problem.from_system(system, goal=(1.0, 0.4, 0.0),
                               obstacles=[Circle((0.65, 0.4), 0.15), Circle((1.35, 0.4), 0.15)],
                               clearance_frames=[("base", 0.1)], margin=0.02)
