"""The robot model: a URDF loaded into Pinocchio, on a planar base, with M(q) by CRBA.

Coordinates
-----------
Pinocchio keeps a configuration ``q`` (nq,) and velocities ``v`` (nv,) apart: a continuous
wheel joint has nq = 2 (cos, sin) and nv = 1. The planar base of a wheeled robot is mounted
here as a chain of three 1-dof joints, prismatic-x ``base_x``, prismatic-y ``base_y`` and
revolute-z ``base_theta`` (massless links between them, nq = nv = 3), with the URDF's root
link attached to the last (``pin.appendModel``); not as Pinocchio's ``JointModelPlanar``
(nq = 4, nv = 3, velocity in the body frame), and not as one composite joint (Pinocchio's
kinematic derivatives miss the dependence of a composite joint's own motion subspace on its
configuration: ∂/∂θ of a frame's LOCAL velocity comes out zero; tested in
``tests/robot/test_system_derivatives.py``):

* its coordinates are the paper's (x, y, θ) one-to-one, with θ continuous: the paper's goal
  θ = π sits on the cut of atan2, and a (cos θ, sin θ) pair cannot say whether the robot
  turned by +π or −π;
* its velocity is (ẋ, ẏ, θ̇), so M(q) by CRBA is the paper's M(q) in the paper's coordinates,
  entry by entry, with no change of velocity variables;
* every joint of the model is then *abelian* (prismatic, revolute, continuous), so a model
  has *named coordinates* c ∈ R^nv — x, y, theta, then one angle or length per joint — with
  q = integrate(q_neutral, c) and integrate(q(c), δ) = q(c + δ). The planner integrates in c;
  a continuous joint's angle is unwrapped there.

A URDF's own planar root joint is used as this base (:mod:`dcji_pin.robot.urdf`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import FrameNotFound, JointNotFound, ModelError, UnsupportedJoint
from ..spec import ModelSpec, RobotSpec
from .chart import FREE_FLYER, SPHERICAL, chart_of
from .urdf import BASE_JOINTS, SPHERICAL_BASE_JOINTS, build_model, planar_base_model

__all__ = ["BASE_JOINTS", "JACOBIAN_CHECK_STEP", "RobotModel", "check_jacobian", "check_names",
           "load_robot", "planar_base_model"]

_BASE_COORDS = dict(zip(BASE_JOINTS, ("x", "y", "theta"), strict=True))
_SPHERICAL_COORDS = ("rx", "ry", "rz")
_FREE_FLYER_COORDS = ("x", "y", "z", "rx", "ry", "rz")
_ABELIAN_1DOF = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
                 "JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}
_CONTINUOUS = {"JointModelRUBX", "JointModelRUBY", "JointModelRUBZ",
               "JointModelRevoluteUnboundedUnaligned"}


@dataclass(frozen=True)
class Coordinate:
    """One named coordinate: its name, its velocity index and its joint."""

    name: str
    idx_v: int
    joint: str


class RobotModel:
    """A Pinocchio model of a wheeled robot, with named coordinates and M(q).

    Attributes:
        model: the Pinocchio model.
        data: its data (scratch space owned by this object).
        urdf: the URDF path.
        package_dirs: mesh search directories.
        has_planar_base: whether the model has the planar base joint.
        root_joint: the URDF's planar root joint mapped onto the base, or None (the base,
            if any, was added by dcji-pin).
        coordinates: the named coordinates, one per velocity index (nv,).
    """

    def __init__(self, model: pin.Model, urdf: Path, package_dirs: tuple[Path, ...] = (),
                 has_planar_base: bool = True, locked: tuple[str, ...] = (),
                 q_locked: np.ndarray | None = None, root_joint: str | None = None,
                 root: str | None = None, root_height: float = 0.0):
        self.root_joint = root_joint
        self.root = root if root is not None else ("planar" if has_planar_base else "fixed")
        self.root_height = float(root_height)
        self.model = model
        self.data = model.createData()
        self.urdf = Path(urdf)
        self.package_dirs = tuple(Path(p) for p in package_dirs)
        self.has_planar_base = has_planar_base
        self.locked = locked
        self._q_locked_full = q_locked
        self.coordinates = tuple(self._make_coordinates())
        self.q_neutral = pin.neutral(model)
        self._geom: dict[str, pin.GeometryModel] = {}
        self.chart = chart_of(model)

    # ----------------------------------------------------------------- sizes and names
    @property
    def nq(self) -> int:
        """Dimension of the configuration q."""
        return self.model.nq

    @property
    def nv(self) -> int:
        """Dimension of the velocity v (= number of named coordinates)."""
        return self.model.nv

    @property
    def abelian(self) -> bool:
        """Whether every joint is abelian (ċ = v; else :attr:`chart` maps them)."""
        return self.chart is None

    @property
    def coordinate_names(self) -> list[str]:
        """Names of the coordinates c (nv,): x, y, theta for the base, then joint names."""
        return [c.name for c in self.coordinates]

    @property
    def frame_names(self) -> list[str]:
        """All frame names of the model."""
        return [f.name for f in self.model.frames]

    @property
    def joint_names(self) -> list[str]:
        """All joint names, without 'universe'."""
        return list(self.model.names)[1:]

    @property
    def total_mass(self) -> float:
        """Total mass [kg]."""
        return float(sum(inertia.mass for inertia in self.model.inertias))

    def _make_coordinates(self):
        for jid in range(1, self.model.njoints):
            joint = self.model.joints[jid]
            name = self.model.names[jid]
            kind = joint.shortname()
            if self.has_planar_base and name in _BASE_COORDS:
                yield Coordinate(_BASE_COORDS[name], joint.idx_v, name)
            elif self.root == "xy_spherical" and name in SPHERICAL_BASE_JOINTS[:2]:
                yield Coordinate(name[-1], joint.idx_v, name)
            elif self.root == "xy_spherical" and name == SPHERICAL_BASE_JOINTS[2]:
                for k, axis in enumerate(_SPHERICAL_COORDS):
                    yield Coordinate(axis, joint.idx_v + k, name)
            elif self.root == "free_flyer" and kind == FREE_FLYER and self.model.parents[jid] == 0:
                for k, axis in enumerate(_FREE_FLYER_COORDS):
                    yield Coordinate(axis, joint.idx_v + k, name)
            elif kind in _ABELIAN_1DOF or kind in _CONTINUOUS:
                yield Coordinate(name, joint.idx_v, name)
            else:
                raise UnsupportedJoint(
                    name, kind, "dcji-pin supports prismatic, revolute and continuous joints "
                    "and a planar base (a planar root joint of the URDF, or its own: "
                    "robot.root = \"planar\") or a spherical one (robot.root = "
                    "\"xy_spherical\") or a free flyer (robot.root = \"free_flyer\"); lock it "
                    "with robot.lock_joints or change the URDF")

    # ------------------------------------------------------------------ lookups
    def frame_id(self, name: str) -> int:
        """The id of a frame.

        Raises:
            FrameNotFound: with the valid frame names.
        """
        if not self.model.existFrame(name):
            raise FrameNotFound(name, self.frame_names)
        return self.model.getFrameId(name)

    def joint_id(self, name: str) -> int:
        """The id of a joint.

        Raises:
            JointNotFound: with the valid joint names.
        """
        if not self.model.existJointName(name):
            raise JointNotFound(name, self.joint_names)
        return self.model.getJointId(name)

    def coordinate_index(self, name: str) -> int:
        """The velocity index of a named coordinate.

        Raises:
            JointNotFound: not a coordinate name (lists the valid ones).
        """
        for c in self.coordinates:
            if c.name == name:
                return c.idx_v
        raise JointNotFound(name, self.coordinate_names, "is not a coordinate")

    @property
    def base_v_indices(self) -> np.ndarray:
        """Velocity indices of (x, y, θ) of the planar base, (3,).

        Raises:
            ModelError: the model has no planar base.
        """
        if not self.has_planar_base:
            raise ModelError("the model has no planar base (robot.root = \"fixed\")")
        return np.array([self.coordinate_index(n) for n in ("x", "y", "theta")])

    @property
    def base_q_indices(self) -> np.ndarray:
        """Configuration indices of (x, y, θ) of the planar base, (3,)."""
        idx_v = self.base_v_indices
        out = []
        for i in idx_v:
            joint = next(c.joint for c in self.coordinates if c.idx_v == i)
            out.append(self.model.joints[self.model.getJointId(joint)].idx_q)
        return np.array(out)

    def central_difference(self, f: Callable[[np.ndarray], np.ndarray], q: np.ndarray,
                           h: float = 1e-6) -> np.ndarray:
        """(f(q ⊕ h e_k) − f(q ⊕ −h e_k)) / 2h for every velocity index k: (dim f, nv).

        q ⊕ δ = integrate(q, δ), a step of the named coordinate k (all joints abelian).
        """
        q = np.asarray(q, dtype=float)
        cols = []
        for k in range(self.nv):
            e = np.zeros(self.nv)
            e[k] = h
            plus = np.asarray(f(pin.integrate(self.model, q, e)), dtype=float)
            minus = np.asarray(f(pin.integrate(self.model, q, -e)), dtype=float)
            cols.append(((plus - minus) / (2.0 * h)).reshape(-1))
        return np.column_stack(cols) if cols else np.zeros((0, 0))

    # ------------------------------------------------------------------ coordinates
    def q_map(self) -> Callable[[np.ndarray], np.ndarray]:
        """c (nv,) ↦ q (nq,), as fast as the model allows: integrate(q_neutral, c), or the
        chart's map with a free flyer (:meth:`~dcji_pin.robot.chart.Chart.q_of`)."""
        if self.chart is not None and self.chart.free:
            return self.q_from_coordinates
        return partial(pin.integrate, self.model, self.q_neutral)

    def q_from_coordinates(self, c: np.ndarray) -> np.ndarray:
        """Configuration q (nq,) from named coordinates c (nv,) (a free flyer's position is
        its x, y, z: :mod:`dcji_pin.robot.chart`)."""
        c = np.asarray(c, dtype=float)
        if self.chart is not None and self.chart.free:
            return self.chart.q_of(self.model, self.q_neutral, c)
        return pin.integrate(self.model, self.q_neutral, c)

    def coordinates_from_q(self, q: np.ndarray) -> np.ndarray:
        """Named coordinates c (nv,) from q (nq,); continuous joints' angles in (−π, π]."""
        q = np.asarray(q, dtype=float)
        if self.chart is not None and self.chart.free:
            return self.chart.c_of(self.model, self.q_neutral, q)
        return pin.difference(self.model, self.q_neutral, q)

    def coordinates_from_dict(self, values: dict[str, float]) -> np.ndarray:
        """Named coordinates c (nv,) from a partial {name: value} map (others zero).

        Raises:
            JointNotFound: an unknown coordinate name.
        """
        c = np.zeros(self.nv)
        for name, value in values.items():
            c[self.coordinate_index(name)] = value
        return c

    # ------------------------------------------------------------------ dynamics
    def M(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia matrix M(q) by CRBA, symmetric. M: (nv, nv) [kg, kg·m, kg·m²]."""
        M = pin.crba(self.model, self.data, np.asarray(q, dtype=float))
        return np.triu(M) + np.triu(M, 1).T

    # ------------------------------------------------------------------ geometry
    def geometry(self, kind: str = "visual") -> pin.GeometryModel:
        """The visual (or collision) geometry of the URDF, for this (reduced) model."""
        if kind not in self._geom:
            gtype = pin.GeometryType.VISUAL if kind == "visual" else pin.GeometryType.COLLISION
            full, geom = build_model(self.urdf, self.root, gtype,
                                     [str(p) for p in self.package_dirs], self.locked,
                                     self.root_height)[:2]
            if self.locked:
                ids = [full.getJointId(n) for n in self.locked]
                _, geom = pin.buildReducedModel(full, geom, ids, self._q_locked_full)
            self._geom[kind] = geom
        return self._geom[kind]


def load_robot(spec: RobotSpec | str | Path) -> RobotModel:
    """Load a robot from a :class:`~dcji_pin.spec.RobotSpec` or a URDF path (planar base).

    Raises:
        URDFError: the URDF is missing or malformed.
        JointNotFound: a joint to lock does not exist.
    """
    if not isinstance(spec, RobotSpec):
        path = Path(spec).resolve()
        spec = RobotSpec(urdf=path, package_dirs=(path.parent,))
    planar = spec.root == "planar"
    model, _, root_joint = build_model(spec.urdf, spec.root, locked=tuple(spec.lock_joints),
                                       root_height=spec.root_height)
    q_ref = None
    if spec.lock_joints or spec.lock_values:  # lock_values alone is an error below
        names = list(model.names)[1:]
        ids = []
        for name in spec.lock_joints:
            if not model.existJointName(name):
                raise JointNotFound(name, names)
            ids.append(model.getJointId(name))
        q_ref = pin.neutral(model)
        for name, value in spec.lock_values.items():
            if name not in spec.lock_joints:
                raise JointNotFound(name, list(spec.lock_joints), "is not in robot.lock_joints")
            joint = model.joints[model.getJointId(name)]
            if joint.nq != 1:
                raise JointNotFound(name, list(spec.lock_joints), "is not a 1-dof joint")
            q_ref[joint.idx_q] = value
        model = pin.buildReducedModel(model, ids, q_ref)
    return RobotModel(model, spec.urdf, spec.package_dirs, planar, tuple(spec.lock_joints), q_ref,
                      root_joint, spec.root, spec.root_height)


JACOBIAN_CHECK_STEP = 1e-6
"""Step h of the central differences (f(c + h e_k) − f(c − h e_k)) / 2h in the checks."""


def check_jacobian(robot: RobotModel, f: Callable[[np.ndarray], np.ndarray],
                   jac: np.ndarray, q: np.ndarray, what: str, rtol: float = 1e-6) -> None:
    """Check ``jac`` (n, nv) = ∂f/∂q at q against central differences of f along each c_k.

    The tolerance is rtol · (1 + max |jac| + max |f(q)|); with h = :data:`JACOBIAN_CHECK_STEP`
    the difference quotient is good to ~1e-10 for a smooth f, so only a wrong Jacobian fails.

    Raises:
        DerivativeMismatch: they disagree, or ``jac`` has the wrong shape (names ``what``, q).
    """
    from ..errors import DerivativeMismatch

    q = np.asarray(q, dtype=float)
    jac = np.asarray(jac, dtype=float)
    num = robot.central_difference(f, q, JACOBIAN_CHECK_STEP)
    if jac.shape != num.shape:
        raise DerivativeMismatch(f"{what} (shape {jac.shape}, expected {num.shape})", q,
                                 np.inf, 0.0)
    scale = 1.0 + float(np.max(np.abs(jac), initial=0.0)) + float(
        np.max(np.abs(np.asarray(f(q), dtype=float)), initial=0.0))
    err = float(np.max(np.abs(jac - num), initial=0.0))
    if not err <= rtol * scale:
        raise DerivativeMismatch(what, q, err, rtol * scale)


def check_names(robot: RobotModel, spec: ModelSpec) -> None:
    """Check every frame, joint and coordinate name of a model file against the robot.

    The errors name the model file and the key (``constraints[1].frame``,
    ``problem.q0.phi_1``, ...) and list the valid values for that key.

    Raises:
        FrameNotFound: an unknown frame.
        JointNotFound: an unknown joint or coordinate, or a joint that is not 1-dof where a
            1-dof joint is needed.
        ModelFileError: an input named like a coordinate (the CSV would have two columns of
            that name).
    """
    from ..errors import ModelFileError

    path = str(spec.path)
    frames = robot.frame_names
    one_dof = [n for n in robot.joint_names
               if robot.model.joints[robot.model.getJointId(n)].nv == 1]
    balls = [n for n in robot.joint_names
             if robot.model.joints[robot.model.getJointId(n)].shortname()
             in (SPHERICAL, FREE_FLYER)]

    def frame(name: str, key: str) -> None:
        if not robot.model.existFrame(name):
            raise FrameNotFound(name, frames, path, key)

    def joint(name: str, key: str) -> None:
        if name not in one_dof:
            why = ("is not a 1-dof joint" if robot.model.existJointName(name) else "not found")
            raise JointNotFound(name, one_dof, why, path, key)

    for i, c in enumerate(spec.constraints):
        if c.type in ("no_slip", "angular"):
            frame(c.frame, f"constraints[{i}].frame")
        elif c.type == "rolling" and c.joint not in balls:
            joint(c.joint, f"constraints[{i}].joint")
    for i, u in enumerate(spec.inputs):
        if u.object is not None:  # a row from Python: checked when it is made
            pass
        elif u.joint is not None:
            joint(u.joint, f"inputs[{i}].joint")
        else:
            frame(u.frame, f"inputs[{i}].frame")
        if u.name is not None and u.name in ("t", *robot.coordinate_names):
            raise ModelFileError(path, f"inputs[{i}].name",
                                 f"{u.name!r} is the name of a coordinate (or t): the CSV has "
                                 f"a column of each; choose another name")
    out = spec.output
    if out.frame is not None:  # every output type with a frame
        frame(out.frame, "output.frame")
    coords = robot.coordinate_names
    plain = [c.name for c in robot.coordinates if c.joint not in balls]
    for i, n in enumerate(out.names if out.type == "coordinates" else ()):
        if n not in coords:
            raise JointNotFound(n, coords, "is not a coordinate", path, f"output.names[{i}]")
        if n not in plain:
            raise JointNotFound(n, plain, "is a coordinate of a spherical or free-flyer joint "
                                          "(a component of its rotation vector, or a free "
                                          "flyer's position): use a "
                                          "frame_orientation or frame_placement output", path,
                                f"output.names[{i}]")
    for n in spec.problem.q0:
        if n not in coords:
            raise JointNotFound(n, coords, "is not a coordinate", path, f"problem.q0.{n}")
