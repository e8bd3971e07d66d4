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
``tests/test_system_derivatives.py``):

* its coordinates are the paper's (x, y, θ) one-to-one, with θ continuous: the paper's goal
  θ = π sits on the cut of atan2, and a (cos θ, sin θ) pair cannot say whether the robot
  turned by +π or −π;
* its velocity is (ẋ, ẏ, θ̇), so M(q) by CRBA is the paper's M(q) in the paper's coordinates,
  entry by entry, with no change of velocity variables;
* every joint of the model is then *abelian* (prismatic, revolute, continuous), so a model
  has *named coordinates* c ∈ R^nv — x, y, theta, then one angle or length per joint — with
  q = integrate(q_neutral, c) and integrate(q(c), δ) = q(c + δ). The planner integrates in c;
  a continuous joint's angle is unwrapped there.

Joints that are not abelian (free-flyer, spherical, Pinocchio's planar) are refused with a
:class:`~dcji_pin.errors.ModelError` naming the joint.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .errors import FrameNotFound, JointNotFound, ModelError, URDFError
from .spec import RobotSpec

__all__ = ["BASE_JOINTS", "RobotModel", "load_robot", "planar_base_model"]

BASE_JOINTS = ("base_x", "base_y", "base_theta")
"""Names of the planar base's joints; their coordinates are named x, y, theta."""
_BASE_COORDS = dict(zip(BASE_JOINTS, ("x", "y", "theta")))
_ABELIAN_1DOF = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
                 "JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}
_CONTINUOUS = {"JointModelRUBX", "JointModelRUBY", "JointModelRUBZ",
               "JointModelRevoluteUnboundedUnaligned"}


def planar_base_model() -> tuple[pin.Model, int]:
    """The planar base: PX → PY → RZ joints with massless links; returns (model, mount frame).

    Coordinates (x [m], y [m], θ [rad]), nq = nv = 3; the URDF's root link is attached at the
    frame ``base_mount`` of the last joint.
    """
    base = pin.Model()
    parent = 0
    joints = (pin.JointModelPX(), pin.JointModelPY(), pin.JointModelRZ())
    for name, joint in zip(BASE_JOINTS, joints):
        parent = base.addJoint(parent, joint, pin.SE3.Identity(), name)
        base.appendBodyToJoint(parent, pin.Inertia.Zero(), pin.SE3.Identity())
    mount = base.addFrame(pin.Frame("base_mount", parent, 0, pin.SE3.Identity(),
                                    pin.FrameType.OP_FRAME))
    return base, mount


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
        coordinates: the named coordinates, one per velocity index (nv,).
    """

    def __init__(self, model: pin.Model, urdf: Path, package_dirs: tuple[Path, ...] = (),
                 has_planar_base: bool = True, locked: tuple[str, ...] = (),
                 q_locked: np.ndarray | None = None):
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
            elif kind in _ABELIAN_1DOF or kind in _CONTINUOUS:
                yield Coordinate(name, joint.idx_v, name)
            else:
                raise ModelError(
                    f"joint '{name}' is a {kind}: dcji-pin supports prismatic, revolute and "
                    f"continuous joints and its own planar base (robot.root = \"planar\"); "
                    f"lock it with robot.lock_joints or change the URDF"
                )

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

    # ------------------------------------------------------------------ coordinates
    def q_from_coordinates(self, c: np.ndarray) -> np.ndarray:
        """Configuration q (nq,) from named coordinates c (nv,)."""
        return pin.integrate(self.model, self.q_neutral, np.asarray(c, dtype=float))

    def coordinates_from_q(self, q: np.ndarray) -> np.ndarray:
        """Named coordinates c (nv,) from q (nq,); continuous joints' angles in (−π, π]."""
        return pin.difference(self.model, self.q_neutral, np.asarray(q, dtype=float))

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
            full, geom = _build_model(self.urdf, self.has_planar_base, gtype,
                                      [str(p) for p in self.package_dirs])
            if self.locked:
                ids = [full.getJointId(n) for n in self.locked]
                _, geom = pin.buildReducedModel(full, geom, ids, self._q_locked_full)
            self._geom[kind] = geom
        return self._geom[kind]


@contextlib.contextmanager
def _urdfdom_messages():
    """Collect what the URDF parser (urdfdom, via console_bridge) prints on file descriptor 2.

    Yields a list, filled on exit with one entry per message ("Error: ...", "Warning: ...";
    the "at line N in file.cpp" lines dropped), so that a malformed URDF ends as one line.
    Without a usable descriptor 2 nothing is collected.
    """
    messages: list[str] = []
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):
        yield messages
        return
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield messages
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            for line in sink.read().decode(errors="replace").splitlines():
                line = line.strip()
                if line and not line.startswith("at line "):
                    messages.append(line)


def _build_model(urdf: Path, planar: bool, geometry_type=None, package_dirs=()):
    """The Pinocchio model of a URDF (on the planar base if asked), and its geometry if asked.

    Returns the model, or (model, geometry model) when ``geometry_type`` is given.
    """
    if not urdf.is_file():
        raise URDFError(str(urdf), "no such file")
    failure: Exception | None = None
    with _urdfdom_messages() as messages:
        try:
            model = pin.buildModelFromUrdf(str(urdf))
            geom = None
            if geometry_type is not None:
                geom = pin.buildGeomFromUrdf(model, str(urdf), geometry_type,
                                             package_dirs=list(package_dirs))
        except (ValueError, RuntimeError) as exc:
            failure = exc
    errors = [m[len("Error:"):].strip() for m in messages if m.startswith("Error:")]
    if failure is not None or errors:
        # urdfdom's own message says where the file is wrong; pin's only that it is. urdfdom
        # also reports some errors and goes on (a mass "abc" becomes 0): those are refused too.
        reason = errors[0] if errors else (str(failure).strip().splitlines() or [""])[0]
        raise URDFError(str(urdf), f"cannot be parsed: {reason or type(failure).__name__}")
    if messages:  # warnings: hand them on
        print("\n".join(messages), file=sys.stderr)
    if planar:
        base, mount = planar_base_model()
        if geom is None:
            model = pin.appendModel(base, model, mount, pin.SE3.Identity())
        else:
            model, geom = pin.appendModel(base, model, pin.GeometryModel(), geom, mount,
                                          pin.SE3.Identity())
    return model if geometry_type is None else (model, geom)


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
    model = _build_model(spec.urdf, planar)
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
    return RobotModel(model, spec.urdf, spec.package_dirs, planar, tuple(spec.lock_joints), q_ref)
