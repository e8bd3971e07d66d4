"""A planning problem: drive a system from c0 to the output y_d over [0, T] (validated once)."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import FrameNotFound, ProblemError
from ..model_file import bundled_models
from ..model_problem import start_coordinates
from ..motion.basis import Basis, make_basis
from ..motion.rest import rest_basis
from ..obstacles import BASE_FRAME, Circle, ClearanceFrame, Polygon, obstacle_from_dict
from ..robot.limits import joint_limits as urdf_joint_limits
from ..spec import BasisSpec, GlobalOptions

if TYPE_CHECKING:
    from ..robot.system import System

__all__ = ["DEFAULT_MARGIN", "Problem", "clearance_frame_names", "model_reference"]

DEFAULT_MARGIN = 0.02
"""The constraints' default margin: 0.02 m of clearance, 0.02 rad (or m) from a joint limit,
2 % of u_max,i below an input bound (:mod:`dcji_pin.planning.state_constraints`)."""


@dataclass
class Problem:
    """A planning problem: drive ``system`` from c0 to the output y_d over [0, T].

    Attributes:
        system: the driftless system.
        goal: y_d, (r,).
        basis: the control basis (m × s).
        c0: initial named coordinates (nv,).
        lam0: initial λ (s,).
        model: a name for reports (the model file).
        obstacles: circles and convex polygons of the XY plane to keep clear of
            (:mod:`dcji_pin.obstacles`).
        clearance_frames: the robot's discs that keep clear of them (default: the base,
            radius 0).
        margin: the clearance the planner keeps beyond 0 [m]; also its margin from a joint
            limit [rad or m] and, as a fraction of u_max,i, below an input bound.
        joint_limits: whether the URDF's joint limits are planning constraints.
        u_max: input bounds |u_i(t)| ≤ u_max,i (m,) (inf: unbounded), or None.
        effort_limits: whether |τ_i(t)| ≤ τ_max,i are planning constraints.
        effort_max: the effort bounds τ_max,i (n_a,) (inf: none): the URDF's, or the model
            file's / caller's ``effort_max``.
        global_route: the global stage's options
            (:class:`~dcji_pin.spec.GlobalOptions`: OMPL's route first), or
            None (the local planner alone).
    """

    system: System
    goal: np.ndarray
    basis: Basis
    c0: np.ndarray
    lam0: np.ndarray
    model: str = ""
    obstacles: tuple[Circle | Polygon, ...] = ()
    clearance_frames: tuple[ClearanceFrame, ...] = (ClearanceFrame(),)
    margin: float = DEFAULT_MARGIN
    joint_limits: bool = False
    u_max: np.ndarray | None = None
    effort_limits: bool = False
    effort_max: np.ndarray | None = None
    global_route: GlobalOptions | None = None

    def __post_init__(self):
        # an orientation output is measured on the chart centred at the goal, so that the
        # error y − y_d is log₃(R_dᵀ R) (dcji_pin.robot.orientation); others are unchanged
        if hasattr(self.system, "centred_on"):
            self.system = self.system.centred_on(self.goal)

    @property
    def lam_scale(self) -> np.ndarray:
        """The scale (s,) of a random perturbation of λ: each input's ``input_scale``
        (:attr:`System.input_scale <dcji_pin.robot.system.System.input_scale>`, 1 unless the model
        file says) on each of its basis functions."""
        return np.repeat(self.system.input_scale, self.basis.k)

    @property
    def has_state_constraints(self) -> bool:
        """Whether the problem has obstacles, joint limits, input or effort bounds to plan
        for."""
        return (bool(self.obstacles) or self.joint_limits or self.u_max is not None
                or self.effort_limits)

    @classmethod
    def from_system(cls, system: System, goal=None, T: float | None = None,
                    harmonics: int | None = None, family: str | None = None,
                    normalized: bool | None = None, c0: dict | np.ndarray | None = None,
                    lam0=None, obstacles=None, clearance_frames=None,
                    margin: float | None = None, joint_limits: bool | None = None,
                    u_max=None, rest: str | None = None, effort_limits: bool | None = None,
                    effort_max=None, global_route: GlobalOptions | bool | None = None) -> Problem:
        """The model file's default problem, with any field overridden.

        Args:
            system: the system (its model file's ``[problem]`` gives the defaults).
            goal: y_d (r,) in the output's units.
            T: the horizon [s].
            harmonics, family, normalized: the basis (see :func:`dcji_pin.motion.basis.make_basis`).
            c0: the initial named coordinates, as {name: value} (missing names are 0) or
                (nv,) values in :attr:`RobotModel.coordinate_names
                <dcji_pin.robot.model.RobotModel.coordinate_names>` order (not a Pinocchio q).
            lam0: the initial λ (s,), or "zero".
            obstacles: obstacles (:class:`~dcji_pin.obstacles.Circle`,
                :class:`~dcji_pin.obstacles.Polygon`, or their dict forms) in place of the
                model file's.
            clearance_frames: the robot's discs that keep clear of the obstacles:
                :class:`~dcji_pin.obstacles.ClearanceFrame`, ``{"frame": .., "radius": ..}``
                or (frame, radius) (default: the model file's, else the base with radius 0).
            margin: the constraints' margin (default: the model file's, else
                :data:`DEFAULT_MARGIN`).
            joint_limits: plan within the URDF's joint limits (default: the model file's).
            u_max: input bounds (m,) (a number: the same for every input; None: the model
                file's, if any).
            rest: "none", "start", "end" or "both": plan with u(0) = 0 and/or u(T) = 0 in
                the subspace of λ that keeps them (:class:`~dcji_pin.rest.RestBasis`; λ0 and
                the saved λ are then its μ); default: the model file's, else "none".
            effort_limits: plan within |τ_i| ≤ τ_max,i (default: the model file's).
            effort_max: the bounds τ_max,i (n_a,) in place of the URDF's effort limits
                (default: the model file's, else the URDF's).
            global_route: the global stage (:class:`~dcji_pin.spec.
                GlobalOptions`; None: the model file's ``[problem.global]``, if any; False:
                none).

        Raises:
            ProblemError: a wrong dimension, a non-finite value, T <= 0, s < r, ...
            FrameNotFound: a clearance frame the robot does not have.
        """
        spec = system.spec.problem if system.spec is not None else None
        if spec is None and (goal is None or T is None):
            raise ProblemError("goal", goal, "the system has no default problem: give goal and T")
        goal = _floats("goal", spec.goal if goal is None else goal)
        if goal.shape != (system.r,):
            names = ", ".join(system.output_map.names)
            raise ProblemError("goal", goal.tolist(),
                               f"expected {system.r} values ({names})")
        if not np.all(np.isfinite(goal)):
            raise ProblemError("goal", goal.tolist(), "must be finite (no NaN or inf)")
        T = _floats("T", spec.T if T is None else T)
        if T.shape != () or not (math.isfinite(T) and T > 0):
            raise ProblemError("T", T.tolist(), "the horizon must be a finite number > 0")
        bspec = (spec.basis if spec is not None else None) or BasisSpec()
        T = float(T)
        if harmonics is not None and (isinstance(harmonics, bool)
                                      or not isinstance(harmonics, (int, np.integer))):
            raise ProblemError("harmonics", harmonics, "must be an integer >= 0")
        bspec = BasisSpec(family or bspec.family,
                          bspec.harmonics if harmonics is None else int(harmonics),
                          bspec.normalized if normalized is None else bool(normalized))
        if rest is None:
            rest = spec.rest if spec is not None else "none"
        basis = rest_basis(make_basis(bspec, T, system.m), rest)
        if basis.s < system.r:
            raise ProblemError("basis", basis.s, f"s = {basis.s} < r = {system.r}: the basis is "
                                                 f"too small for the output")
        if c0 is None:
            c0 = start_coordinates(system.spec, system.robot)
        elif isinstance(c0, dict):
            try:
                c0 = system.robot.coordinates_from_dict(c0)
            except (TypeError, ValueError):
                raise ProblemError("q0", c0, "expected numbers") from None
        else:
            c0 = _floats("q0", c0)
        if c0.shape != (system.nv,):
            raise ProblemError("q0", np.asarray(c0).tolist(),
                               f"expected {system.nv} coordinates "
                               f"({', '.join(system.robot.coordinate_names)})")
        if not np.all(np.isfinite(c0)):
            raise ProblemError("q0", c0.tolist(), "must be finite (no NaN or inf)")
        if lam0 is None:
            lam0 = spec.lam0 if spec is not None else "zero"
        if isinstance(lam0, str):
            if lam0 != "zero":
                raise ProblemError("lam0", lam0, "must be 'zero' or s numbers")
            lam0 = np.zeros(basis.s)
        lam0 = _floats("lam0", lam0)
        if lam0.shape != (basis.s,):
            raise ProblemError("lam0", lam0.tolist(), f"expected s = {basis.s} numbers")
        if not np.all(np.isfinite(lam0)):
            raise ProblemError("lam0", lam0.tolist(), "must be finite (no NaN or inf)")
        model = str(system.spec.path) if system.spec is not None else ""
        constraints = _constraint_data(system, spec, obstacles, clearance_frames, margin,
                                       joint_limits, u_max)
        if global_route is None:
            global_route = spec.global_route if spec is not None else None
        if global_route is not None and not isinstance(global_route, (GlobalOptions, bool)):
            raise ProblemError("global", global_route, "expected GlobalOptions, None or False")
        from ..robot.actuators import effort_bounds

        efforts = effort_bounds(system, spec, effort_limits, effort_max)
        return cls(system, goal, basis, c0, lam0, model, *constraints, *efforts,
                   global_route=global_route or None)


def _constraint_data(system: System, spec, obstacles, frames, margin, joint_limits, u_max):
    """(obstacles, clearance_frames, margin, joint_limits, u_max), validated (see from_system)."""
    if obstacles is None:
        obstacles = spec.obstacles if spec is not None else ()
    out_obstacles = []
    for o in obstacles:
        out_obstacles.append(o if isinstance(o, (Circle, Polygon)) else obstacle_from_dict(o))
    from_file = frames is None and spec is not None and bool(spec.clearance_frames)
    if frames is None:
        frames = (spec.clearance_frames if spec is not None else ()) or ()
    out_frames = []
    for f in frames:
        if isinstance(f, ClearanceFrame):
            out_frames.append(f)
        elif isinstance(f, dict):
            unknown = sorted(set(f) - {"frame", "radius", "offset"})
            if unknown or "frame" not in f:
                raise ProblemError("clearance_frames", f, "expected {frame, radius, offset}")
            out_frames.append(ClearanceFrame(f["frame"], f.get("radius", 0.0),
                                             f.get("offset", (0.0, 0.0, 0.0))))
        elif isinstance(f, (tuple, list)) and len(f) == 2:
            out_frames.append(ClearanceFrame(f[0], f[1]))
        else:
            raise ProblemError("clearance_frames", f, "expected a ClearanceFrame, a "
                               "{frame, radius} table or a (frame, radius) pair")
    robot = system.robot
    if not out_frames and robot.has_planar_base:
        out_frames = [ClearanceFrame()]
    if out_obstacles and not out_frames:
        raise ProblemError("clearance_frames", [], "the robot has no planar base: name the "
                           "frames that keep clear of the obstacles")
    valid = clearance_frame_names(robot)
    for i, f in enumerate(out_frames):
        if f.frame == BASE_FRAME and BASE_FRAME not in valid:
            raise ProblemError("clearance_frames", f.frame, "the robot has no planar base: "
                               "name a frame")
        if f.frame not in valid:
            if from_file:
                raise FrameNotFound(f.frame, valid, str(system.spec.path),
                                    f"problem.clearance_frames[{i}].frame")
            raise FrameNotFound(f.frame, valid)
    if margin is None:
        margin = spec.margin if spec is not None and spec.margin is not None else DEFAULT_MARGIN
    margin_a = _floats("margin", margin)
    if margin_a.shape != () or not (math.isfinite(margin_a) and margin_a >= 0):
        raise ProblemError("margin", margin, "must be a finite number >= 0")
    if joint_limits is None:
        joint_limits = bool(spec.joint_limits) if spec is not None else False
    if not isinstance(joint_limits, (bool, np.bool_)):
        raise ProblemError("joint_limits", joint_limits, "must be true or false")
    if joint_limits and not urdf_joint_limits(robot):
        raise ProblemError("joint_limits", True, "the URDF gives no joint limits (<limit "
                           "lower upper> on a revolute or prismatic joint) to plan within")
    if u_max is None and spec is not None:
        u_max = spec.u_max
    if u_max is not None:
        u_max = _floats("u_max", u_max)
        if u_max.size == 1:
            u_max = np.full(system.m, float(u_max.reshape(-1)[0]))
        if u_max.shape != (system.m,):
            raise ProblemError("u_max", u_max.tolist(), f"expected {system.m} bounds "
                               f"({', '.join(system.input_labels)}) or one for all")
        if np.any(np.isnan(u_max)) or not np.all(u_max > 0):
            raise ProblemError("u_max", u_max.tolist(), "every bound must be > 0 (inf: none)")
    return (tuple(out_obstacles), tuple(out_frames), float(margin_a), bool(joint_limits),
            u_max)



def clearance_frame_names(robot) -> list[str]:
    """The names a :class:`~dcji_pin.obstacles.ClearanceFrame` may take on ``robot``:
    ``"base"`` (with a planar base) and the model's frames."""
    names = list(robot.frame_names)
    if robot.has_planar_base and BASE_FRAME not in names:
        names.insert(0, BASE_FRAME)
    return names


def _floats(field: str, value) -> np.ndarray:
    """``value`` as a float array; ProblemError naming ``field`` when it is not numbers."""
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ProblemError(field, value, "expected numbers") from None


def model_reference(model_path: str | os.PathLike) -> str:
    """What a result records as its ``model``: a bundled model's name, or the absolute path.

    Args:
        model_path: the model file (as ``Problem.model`` holds it: ``spec.path``).
    """
    path = Path(model_path).resolve()
    for name, bundled in bundled_models().items():
        if bundled.resolve() == path:
            return name
    return str(path)
