"""The values a model file is read into: the robot, its wheel constraints, inputs, output map
and default planning problem (:func:`dcji_pin.model_file.read_model_file` reads and checks
them).

These are plain values: they know nothing of Pinocchio. :mod:`dcji_pin.robot.model` and
:mod:`dcji_pin.robot.system` turn a :class:`ModelSpec` into a robot and a control system.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .obstacles import Circle, ClearanceFrame, Polygon

__all__ = [
    "AXES",
    "FRAME_COMPONENTS",
    "BasisSpec",
    "ConstraintSpec",
    "InputSpec",
    "ModelSpec",
    "OutputSpec",
    "ProblemSpec",
    "RobotSpec",
]

FRAME_COMPONENTS = ("vx", "vy", "vz", "wx", "wy", "wz")
AXES = ("x", "y", "z")


@dataclass(frozen=True)
class RobotSpec:
    """Where the URDF is and how the base is mounted.

    Attributes:
        urdf: absolute path of the URDF.
        package_dirs: directories searched for ``package://`` meshes.
        root: "planar" (x, y, θ base: a prismatic-prismatic-revolute chain) or "fixed".
        lock_joints: joints locked at their neutral value (``pin.buildReducedModel``).
        lock_values: values of locked joints other than neutral (joint name → value, in the
            joint's own coordinate: rad or m).
    """

    urdf: Path
    package_dirs: tuple[Path, ...] = ()
    root: str = "planar"
    lock_joints: tuple[str, ...] = ()
    lock_values: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class ConstraintSpec:
    """One wheel constraint.

    Attributes:
        type: "no_slip" (a frame's velocity along one of its axes is zero: a passive wheel
            that cannot slide sideways) or "rolling" (a wheel spinning on a joint rolls
            without slipping: its contact point with the ground is at rest, two rows).
        frame: the wheel frame (no_slip) or None.
        axis: the local axis of no slip, "x" | "y" | "z" (no_slip).
        joint: the wheel's spin joint (rolling).
        radius: the wheel radius [m] (rolling).
    """

    type: str
    frame: str | None = None
    axis: str | None = None
    joint: str | None = None
    radius: float | None = None


@dataclass(frozen=True)
class InputSpec:
    """One input u_i: a linear functional of the velocity, a row of S(q).

    Either a joint velocity (``joint``), or a component of a frame's body-frame (LOCAL)
    spatial velocity (``frame`` + ``component`` in vx, vy, vz [m/s], wx, wy, wz [rad/s]).
    ``name`` (optional) names it in the CSV, the results, the plots and the viewer.
    """

    joint: str | None = None
    frame: str | None = None
    component: str | None = None
    name: str | None = None

    @property
    def label(self) -> str:
        """The input's name: ``name`` if given, else the joint or ``frame.component``."""
        if self.name is not None:
            return self.name
        return self.joint if self.joint is not None else f"{self.frame}.{self.component}"


@dataclass(frozen=True)
class OutputSpec:
    """The output map y = k(q).

    Attributes:
        type: "base_pose" (x [m], y [m], θ [rad], θ continuous), "frame_position" (a frame's
            world position [m], r = 3), "frame_pose" (a frame's planar pose: world x [m],
            y [m] and yaw [rad], r = 3) or "coordinates" (named coordinates, r = len(names)).
            "python" marks an output defined in Python (:class:`~dcji_pin.robot.outputs.PythonOutput`).
        frame: the frame for "frame_position" and "frame_pose".
        names: the coordinate names for "coordinates".
    """

    type: str = "base_pose"
    frame: str | None = None
    names: tuple[str, ...] = ()


@dataclass(frozen=True)
class BasisSpec:
    """The control basis P(t).

    Attributes:
        family: "trig" (1, sin ωt, cos ωt, ..., ω = 2π/T) or "legendre" (shifted Legendre
            polynomials on [0, T]).
        harmonics: trig: number k of harmonics (2k + 1 functions per input); legendre: the
            highest degree (degree + 1 functions per input).
        normalized: orthonormal on [0, T] (∫ PᵀP dt = I_s) when true, raw functions when false.
    """

    family: str = "trig"
    harmonics: int = 2
    normalized: bool = True


@dataclass(frozen=True)
class ProblemSpec:
    """The default planning problem of a model file.

    Attributes:
        q0: named coordinates of the initial configuration (others at neutral).
        goal: the desired output y_d, (r,).
        T: the time horizon [s].
        basis: the control basis.
        lam0: initial λ: "zero", or a list of s numbers.
        obstacles: ``[[problem.obstacles]]``: circles and convex polygons of the XY plane.
        clearance_frames: ``clearance_frames = [{frame = "base", radius = 0.1}]``: the
            robot's discs that keep clear of the obstacles (empty: the base, radius 0).
        margin: the constraints' margin (None: the default, 0.02).
        joint_limits: plan within the URDF's joint limits.
        u_max: input bounds |u_i| ≤ u_max,i (m,), or None.
    """

    q0: dict[str, float] = field(default_factory=dict)
    goal: tuple[float, ...] = ()
    T: float = 1.0
    basis: BasisSpec = field(default_factory=BasisSpec)
    lam0: str | tuple[float, ...] = "zero"
    obstacles: tuple[Circle | Polygon, ...] = ()
    clearance_frames: tuple[ClearanceFrame, ...] = ()
    margin: float | None = None
    joint_limits: bool = False
    u_max: tuple[float, ...] | None = None


@dataclass(frozen=True)
class ModelSpec:
    """A whole model file, validated."""

    path: Path
    name: str
    description: str
    robot: RobotSpec
    constraints: tuple[ConstraintSpec, ...]
    inputs: tuple[InputSpec, ...]
    output: OutputSpec
    problem: ProblemSpec
