"""The values a model file is read into: the robot, its wheel constraints, inputs, output map
and default planning problem (:func:`dcji_pin.model_file.read_model_file` reads and checks
them).

These are plain values: they know nothing of Pinocchio. :mod:`dcji_pin.robot.model` and
:mod:`dcji_pin.robot.system` turn a :class:`ModelSpec` into a robot and a control system.
"""

from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .errors.inputs import ProblemError

if TYPE_CHECKING:
    from .obstacles import Circle, ClearanceFrame, Polygon

__all__ = [
    "AUTO",
    "AUTO_PLANNER",
    "AXES",
    "DUBINS_PLANNERS",
    "FRAME_AXES",
    "FRAME_COMPONENTS",
    "GLOBAL_KEYS",
    "PLANNERS",
    "ROOTS",
    "SPACES",
    "UNAVAILABLE",
    "WRENCH_COMPONENTS",
    "ActuatorSpec",
    "BasisSpec",
    "ConstraintSpec",
    "GlobalOptions",
    "InputSpec",
    "ModelSpec",
    "OutputSpec",
    "ProblemSpec",
    "RobotSpec",
]

FRAME_COMPONENTS = ("vx", "vy", "vz", "wx", "wy", "wz")
WRENCH_COMPONENTS = ("fx", "fy", "fz", "tx", "ty", "tz")
"""A frame actuator's components: force [N] along, torque [N·m] about the LOCAL x, y, z axes."""
AXES = ("x", "y", "z")
ROOTS = ("planar", "fixed", "xy_spherical", "free_flyer")
"""``robot.root``: the planar base (x, y, θ), none, x, y and a spherical joint, or a free flyer
(x, y, z and a rotation)."""
FRAME_AXES = ("local", "world")
"""The axes a frame's velocity is written in: its own (LOCAL) or the world's (LWA)."""


@dataclass(frozen=True)
class RobotSpec:
    """Where the URDF is and how the base is mounted.

    Attributes:
        urdf: absolute path of the URDF.
        package_dirs: directories searched for ``package://`` meshes.
        root: "planar" (x, y, θ base: a prismatic-prismatic-revolute chain), "fixed", or
            "xy_spherical" (x, y and a free orientation: prismatic-prismatic-spherical; the
            orientation's coordinates are its rotation vector rx, ry, rz), or "free_flyer"
            (Pinocchio's free-flyer joint, the URDF's floating root joint or one added:
            coordinates x, y, z and the rotation vector rx, ry, rz; q holds the quaternion).
        lock_joints: joints locked at their neutral value (``pin.buildReducedModel``).
        lock_values: values of locked joints other than neutral (joint name → value, in the
            joint's own coordinate: rad or m).
        root_height: "xy_spherical": the height [m] of the centre of rotation (the URDF root
            link's origin) above the plane z = 0.
    """

    urdf: Path
    package_dirs: tuple[Path, ...] = ()
    root: str = "planar"
    lock_joints: tuple[str, ...] = ()
    lock_values: dict[str, float] = field(default_factory=dict)
    root_height: float = 0.0


@dataclass(frozen=True)
class ConstraintSpec:
    """One wheel constraint.

    Attributes:
        type: "no_slip" (a frame's velocity along one of its axes is zero: a passive wheel
            that cannot slide sideways), "rolling" (a wheel spinning on a joint rolls
            without slipping: its contact point with the ground is at rest, two rows),
            "angular" (a component of a frame's angular velocity is zero: a ball that does
            not spin about the vertical) or "python" (rows written in Python).
        frame: the wheel frame (no_slip), the frame (angular), or None.
        axis: the axis of no slip (no_slip: a local axis) or of zero angular velocity
            (angular, in ``axes``), "x" | "y" | "z".
        axes: angular: "local" (the frame's own axes) or "world" (the world's axes).
        joint: the wheel's spin joint (rolling).
        radius: the wheel radius [m] (rolling).
        object: "python": the ``"module:attribute"`` that makes the rows
            (:mod:`dcji_pin.robot.python_objects`), else None.
        params: "python": keyword arguments of that call, as (name, value) pairs.
        folder: "python": the folder the module is looked up in (the model file's).
    """

    type: str
    frame: str | None = None
    axis: str | None = None
    joint: str | None = None
    radius: float | None = None
    axes: str | None = None
    object: str | None = None
    params: tuple[tuple[str, Any], ...] = ()
    folder: Path | None = None


@dataclass(frozen=True)
class InputSpec:
    """One input u_i: a linear functional of the velocity, a row of S(q).

    Either a joint velocity (``joint``), or a component of a frame's velocity
    (``frame`` + ``component`` in vx, vy, vz [m/s], wx, wy, wz [rad/s]) in the frame's own
    axes (``axes = "local"``, the default: its body-frame LOCAL velocity) or in the world's
    axes (``axes = "world"``: the velocity of the frame's origin and its angular velocity,
    LOCAL_WORLD_ALIGNED). Or (``type = "python"``) a row written in Python: ``object`` =
    "module:attribute" with ``params``, looked up in ``folder`` (the model file's), whose
    call returns a one-row :class:`~dcji_pin.robot.wheel_constraints.PfaffianRows` s(q)
    (1, nv) with u = s(q) v (:mod:`dcji_pin.robot.python_objects`); ``rows`` is that object
    once :func:`dcji_pin.robot.system.load` made it. ``name`` (optional) names it in the
    CSV, the results, the plots and the viewer.
    """

    joint: str | None = None
    frame: str | None = None
    component: str | None = None
    name: str | None = None
    axes: str = "local"
    object: str | None = None
    params: tuple[tuple[str, Any], ...] = ()
    folder: Path | None = None
    rows: Any = field(default=None, compare=False, repr=False)

    @property
    def label(self) -> str:
        """The input's name: ``name`` if given, else the joint, ``frame.component`` or the
        Python object's label."""
        if self.name is not None:
            return self.name
        if self.object is not None:
            labels = getattr(self.rows, "labels", None)
            return str(labels[0]) if labels else self.object
        return self.joint if self.joint is not None else f"{self.frame}.{self.component}"


@dataclass(frozen=True)
class OutputSpec:
    """The output map y = k(q).

    Attributes:
        type: "base_pose" (x [m], y [m], θ [rad], θ continuous), "frame_position" (a frame's
            world position [m], r = 3), "frame_pose" (a frame's planar pose: world x [m],
            y [m] and yaw [rad], r = 3), "coordinates" (named coordinates, r = len(names)),
            "frame_orientation" (a frame's rotation vector [rad], r = 3) or
            "frame_placement" (its position [m] and rotation vector [rad], r = 6).
            "python" marks an output defined in Python
            (:class:`~dcji_pin.robot.outputs.PythonOutput`, or a model file's
            ``object = "module:attribute"``:
            :mod:`dcji_pin.robot.python_objects`).
        frame: the frame for "frame_position", "frame_pose" and the orientation outputs.
        names: the coordinate names for "coordinates" (the component names for "python"; the
            world position axes, "x", "y", "z", for "frame_placement").
        object: "python" from a model file: the ``"module:attribute"`` that makes the output.
        params: keyword arguments of that call, as (name, value) pairs.
        folder: the folder the module is looked up in (the model file's).
        reference: "frame_orientation" and "frame_placement": the rotation vector [rad] of
            the reference rotation the orientation is measured from (None: the identity;
            :mod:`dcji_pin.robot.orientation`).
    """

    type: str = "base_pose"
    frame: str | None = None
    names: tuple[str, ...] = ()
    object: str | None = None
    params: tuple[tuple[str, Any], ...] = ()
    folder: Path | None = None
    reference: tuple[float, float, float] | None = None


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


# --------------------------------------------- [problem.global]: the global stage
PLANNERS = {
    "rrtstar": "RRTstar", "rrtconnect": "RRTConnect", "rrt": "RRT",
    "informed_rrtstar": "InformedRRTstar", "sorrtstar": "SORRTstar", "bitstar": "BITstar",
    "aorrtc": "AORRTC", "fmt": "FMT", "kpiece": "KPIECE1", "bkpiece": "BKPIECE1",
    "lbkpiece": "LBKPIECE1",
}
"""The planner names dcji-pin accepts → the class of ``ompl.geometric``: the geometric
planners of the wheel 2.0.1 that run with a Python validity checker."""
UNAVAILABLE = {
    "prm": "OMPL's PRM grows its roadmap in a second thread, which waits forever for the "
           "Python validity checker (the wheel 2.0.1 holds the interpreter lock in solve)",
    "prmstar": "OMPL's PRM* grows its roadmap in a second thread, which waits forever for "
               "the Python validity checker (the wheel 2.0.1 holds the interpreter lock in "
               "solve)",
    "bfmt": "OMPL 2.0.1's BFMT* crashes (a segmentation fault) on these spaces",
}
"""Planners of the wheel that dcji-pin refuses, and why (found with ompl 2.0.1)."""
DUBINS_PLANNERS = ("rrt", "rrtconnect", "bitstar", "fmt", "kpiece", "bkpiece", "lbkpiece")
"""The planners that run in the Dubins space: the wheel's RRT*, informed RRT*, SORRT*,
AORRTC and PRM* crash there (a segmentation fault in solve)."""
AUTO = "auto"
"""``planner = "auto"``: the local plan first, the global route only when it fails."""
AUTO_PLANNER = "rrtstar"
"""The planner ``"auto"`` searches with (``"bitstar"`` in the Dubins space)."""
SPACES = ("auto", "se2", "reeds_shepp", "dubins")
"""The spaces of the search (the base's SE(2); Reeds–Shepp and Dubins car paths; ``"auto"``:
Reeds–Shepp paths of the base's own turning radius for a base that cannot turn in place, else
SE(2): :func:`dcji_pin.planning.global_route.drive.resolve_space`)."""
GLOBAL_KEYS = ("planner", "time", "checks", "space", "turning_radius", "range", "seed")
"""The keys of ``[problem.global]``."""


@dataclass(frozen=True)
class GlobalOptions:
    """How the global stage searches a route (see the module docstring).

    Attributes:
        planner: one of :data:`PLANNERS` or ``"auto"``.
        time: the search's wall-clock limit [s] (> 0).
        checks: the validity checks after which a search that has a route stops (≥ 0).
        space: one of :data:`SPACES`.
        turning_radius: the car paths' turning radius [m] (> 0; ``reeds_shepp``, ``dubins``;
            ``auto`` takes the robot's own).
        range: the planner's longest edge [m] (> 0), or None for OMPL's default.
        seed: OMPL's seed (≥ 0; OMPL is given seed + 1, as it takes no 0).
    """

    planner: str = AUTO_PLANNER
    time: float = 2.0
    checks: int = 50000
    space: str = "auto"
    turning_radius: float = 0.5
    range: float | None = None
    seed: int = 0

    def __post_init__(self):
        def bad(key: str, reason: str):
            raise ProblemError(f"global.{key}", getattr(self, key), reason)

        if self.planner in UNAVAILABLE:
            bad("planner", f"{UNAVAILABLE[self.planner]}; use one of {', '.join(PLANNERS)}")
        if self.planner != AUTO and self.planner not in PLANNERS:
            bad("planner", f"must be auto or one of {', '.join(PLANNERS)}")
        if self.space not in SPACES:
            bad("space", f"must be one of {', '.join(SPACES)}")
        if self.space == "dubins" and self.planner not in (AUTO, *DUBINS_PLANNERS):
            bad("planner", f"crashes OMPL 2.0.1 in the Dubins space; use one of "
                           f"{', '.join(DUBINS_PLANNERS)}")
        for key in ("time", "turning_radius"):
            x = getattr(self, key)
            if isinstance(x, bool) or not (isinstance(x, (int, float)) and math.isfinite(x)
                                           and x > 0):
                bad(key, "must be a finite number > 0" + (" [s]" if key == "time" else " [m]"))
            object.__setattr__(self, key, float(x))
        r = self.range
        if r is not None:
            if isinstance(r, bool) or not (isinstance(r, (int, float)) and math.isfinite(r)
                                           and r > 0):
                bad("range", "must be a finite number > 0 [m] (or absent: OMPL's default)")
            object.__setattr__(self, "range", float(r))
        for key in ("checks", "seed"):
            n = getattr(self, key)
            if isinstance(n, bool) or not (isinstance(n, int) and n >= 0):
                bad(key, "must be an integer >= 0")

    @property
    def search_planner(self) -> str:
        """The planner that searches (:data:`AUTO_PLANNER` for ``"auto"``; ``"bitstar"`` in
        the Dubins space)."""
        if self.planner != AUTO:
            return self.planner
        return "bitstar" if self.space == "dubins" else AUTO_PLANNER

    def to_dict(self) -> dict:
        """The ``[problem.global]`` form (``range`` left out when it is OMPL's default)."""
        d = asdict(self)
        if d["range"] is None:
            del d["range"]
        return d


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
        rest: "none", "start", "end" or "both": u(0) = 0 and/or u(T) = 0
            (:mod:`dcji_pin.motion.rest`).
        effort_limits: plan within the actuators' effort limits |τ_i| ≤ τ_max,i.
        effort_max: the bounds τ_max,i (n_a,) in place of the URDF's, or None.
        global_route: ``[problem.global]``: the global stage's options
            (:class:`GlobalOptions`), or None.
        input_scale: the inputs' typical sizes (m,) [input units], or None (1 each): the
            planner's random perturbations of λ (the start-at-rest rule, other starts) are
            scaled by them, input by input.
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
    rest: str = "none"
    effort_limits: bool = False
    effort_max: tuple[float, ...] | None = None
    global_route: GlobalOptions | None = None
    input_scale: tuple[float, ...] | None = None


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
    actuators: tuple[ActuatorSpec, ...] = ()
