"""``[[actuators]]`` of a model file: where the motors act, read and validated (no Pinocchio).

Each actuator is a generalised force τ_i [N or N·m] on the robot, one column of the control
matrix B(q) (nv × n_a) of the equations of motion M q̈ + N = B τ + Aᵀ λ_c (paper, section 2):

* ``joint = "NAME"``: a force or torque on a 1-dof joint (its column of B is the unit vector
  of the joint's velocity);
* ``frame = "NAME"`` with ``component = "fx" | "fy" | "fz" | "tx" | "ty" | "tz"``: one
  component of a wrench applied at the frame, in the frame's LOCAL axes (B's column is
  J_frame(q)ᵀ e_component, J_frame the frame's LOCAL Jacobian).

``name`` (optional) names the actuator in the CSV (column ``tau_<name>``), the results and the
plots. :mod:`dcji_pin.actuators` turns the specifications into B(q).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

__all__ = ["WRENCH_COMPONENTS", "ActuatorSpec", "read_actuators"]

WRENCH_COMPONENTS = ("fx", "fy", "fz", "tx", "ty", "tz")
"""A frame actuator's components: force [N] along, torque [N·m] about the LOCAL x, y, z axes."""

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


@dataclass(frozen=True)
class ActuatorSpec:
    """One actuator: a joint's force/torque, or a component of a wrench at a frame.

    Attributes:
        joint: the 1-dof joint it drives, or None.
        frame: the frame the wrench acts at, or None.
        component: the wrench component (:data:`WRENCH_COMPONENTS`) for a frame actuator.
        name: its name in the CSV, the results and the plots (None: the joint, or
            ``frame_component``).
    """

    joint: str | None = None
    frame: str | None = None
    component: str | None = None
    name: str | None = None

    @property
    def label(self) -> str:
        """The actuator's name: ``name`` if given, else the joint or ``frame_component``."""
        if self.name is not None:
            return self.name
        return self.joint if self.joint is not None else f"{self.frame}_{self.component}"

    @property
    def column(self) -> str:
        """Its trajectory.csv column: ``tau_<label>`` (characters other than letters, digits
        and _ replaced by _)."""
        return "tau_" + re.sub(r"[^A-Za-z0-9_]", "_", self.label)


def read_actuators(rd: Any, raw: Any) -> tuple[ActuatorSpec, ...]:
    """The ``[[actuators]]`` array of a model file (``rd``: the file's field reader).

    Raises:
        ModelFileError: not an array of tables, an unknown key, a missing or mistyped field,
            a component not in :data:`WRENCH_COMPONENTS`, a bad or repeated name.
    """
    if not isinstance(raw, list):
        raise rd.fail("actuators", f"expected an array of tables ([[actuators]]), got "
                                   f"{type(raw).__name__}")
    out: list[ActuatorSpec] = []
    for i, data in enumerate(raw):
        key = f"actuators[{i}]"
        t = rd.table(data, key, {"joint", "frame", "component", "name"})
        name = rd.typed(t, key, "name", str)
        if name is not None and not _NAME.fullmatch(name):
            raise rd.fail(f"{key}.name", f"must be a name of letters, digits and _ not starting "
                                         f"with a digit (it heads the CSV column tau_<name>), "
                                         f"got {name!r}")
        if ("joint" in t) == ("frame" in t):
            raise rd.fail(key, "give exactly one of 'joint' (a 1-dof joint's force or torque) "
                               "or 'frame' with 'component' (one of "
                               f"{', '.join(WRENCH_COMPONENTS)}, in the frame's LOCAL axes)")
        if "joint" in t:
            rd.table(t, key, {"joint", "name"})
            spec = ActuatorSpec(joint=rd.typed(t, key, "joint", str), name=name)
        else:
            rd.table(t, key, {"frame", "component", "name"}, {"frame", "component"})
            spec = ActuatorSpec(frame=rd.typed(t, key, "frame", str),
                                component=rd.choice(t, key, "component", WRENCH_COMPONENTS),
                                name=name)
        if spec.column in [a.column for a in out]:
            raise rd.fail(f"{key}.name" if name else key,
                          f"two actuators are called {spec.label!r} (CSV column "
                          f"{spec.column}): give them different names")
        out.append(spec)
    return tuple(out)
