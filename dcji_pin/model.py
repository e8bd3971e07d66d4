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

The URDF's own root joint
-------------------------
Many mobile-robot URDFs carry their base joint: a ``world`` link and a ``planar`` joint to
the robot's root link. Such a root joint *is* used as the base: it is mapped onto the chain
above (its ``<origin>`` becomes the placement of ``base_x``, so the base pose is
origin · (x, y, θ) exactly as Pinocchio's planar joint has it) and the URDF's ``world`` link
is dropped (it must be empty: no inertial, visual or collision, no other joint). The
coordinates are x, y, theta (nq = nv = 3), not Pinocchio's (x, y, cos θ, sin θ) (nq = 4,
nv = 3). The plane is the xy plane of the joint's origin frame (``<axis>`` absent or
0 0 1). :attr:`RobotModel.root_joint` keeps the URDF joint's name. A planar root joint
named in ``robot.lock_joints`` is locked instead (and dcji-pin's base is added).

A ``floating`` root joint (Pinocchio's free-flyer, nq = 7, nv = 6) is refused with
:class:`~dcji_pin.errors.UnsupportedJoint`: a wheeled robot moves in the ground plane, so
make the joint ``planar`` (or remove it and keep ``robot.root = "planar"``), or lock it.

Other joints that are not abelian (spherical, a planar joint that is not the root, ...)
are refused with :class:`~dcji_pin.errors.UnsupportedJoint` naming the joint.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .errors import FrameNotFound, JointNotFound, ModelError, UnsupportedJoint, URDFError
from .spec import ModelSpec, RobotSpec

__all__ = ["BASE_JOINTS", "JACOBIAN_CHECK_STEP", "RobotModel", "check_jacobian", "check_names",
           "load_robot", "planar_base_model"]

BASE_JOINTS = ("base_x", "base_y", "base_theta")
"""Names of the planar base's joints; their coordinates are named x, y, theta."""
_BASE_COORDS = dict(zip(BASE_JOINTS, ("x", "y", "theta"), strict=True))
_ABELIAN_1DOF = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
                 "JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}
_CONTINUOUS = {"JointModelRUBX", "JointModelRUBY", "JointModelRUBZ",
               "JointModelRevoluteUnboundedUnaligned"}


def planar_base_model(placement: pin.SE3 | None = None) -> tuple[pin.Model, int]:
    """The planar base: PX → PY → RZ joints with massless links; returns (model, mount frame).

    Coordinates (x [m], y [m], θ [rad]), nq = nv = 3; the URDF's root link is attached at the
    frame ``base_mount`` of the last joint. ``placement`` (default identity) places the
    plane: the base pose is placement · (x, y, θ).
    """
    base = pin.Model()
    parent = 0
    joints = (pin.JointModelPX(), pin.JointModelPY(), pin.JointModelRZ())
    for k, (name, joint) in enumerate(zip(BASE_JOINTS, joints, strict=True)):
        where = placement if (k == 0 and placement is not None) else pin.SE3.Identity()
        parent = base.addJoint(parent, joint, where, name)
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
        root_joint: the URDF's planar root joint mapped onto the base, or None (the base,
            if any, was added by dcji-pin).
        coordinates: the named coordinates, one per velocity index (nv,).
    """

    def __init__(self, model: pin.Model, urdf: Path, package_dirs: tuple[Path, ...] = (),
                 has_planar_base: bool = True, locked: tuple[str, ...] = (),
                 q_locked: np.ndarray | None = None, root_joint: str | None = None):
        self.root_joint = root_joint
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
                raise UnsupportedJoint(
                    name, kind, "dcji-pin supports prismatic, revolute and continuous joints "
                    "and a planar base (a planar root joint of the URDF, or its own: "
                    "robot.root = \"planar\"); lock it with robot.lock_joints or change the "
                    "URDF")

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
                                      [str(p) for p in self.package_dirs], self.locked)[:2]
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


def _parse(urdf: Path, xml: str | None, geometry_type, package_dirs):
    """Pinocchio's model (and geometry) of a URDF file, or of its text ``xml`` if given."""
    failure: Exception | None = None
    model = geom = None
    with _urdfdom_messages() as messages:
        try:
            if xml is None:
                model = pin.buildModelFromUrdf(str(urdf))
            else:
                model = pin.buildModelFromXML(xml)
            if geometry_type is not None:
                if xml is None:
                    geom = pin.buildGeomFromUrdf(model, str(urdf), geometry_type,
                                                 package_dirs=list(package_dirs))
                else:
                    geom = pin.buildGeomFromUrdfString(model, xml, geometry_type,
                                                       package_dirs=list(package_dirs))
        except (ValueError, RuntimeError) as exc:
            failure = exc
    errors = [m[len("Error:"):].strip() for m in messages if m.startswith("Error:")]
    if failure is not None or errors:
        # urdfdom's own message says where the file is wrong; pin's only that it is. urdfdom
        # also reports some errors and goes on (a mass "abc" becomes 0): those are refused too.
        reason = errors[0] if errors else (str(failure).strip().splitlines() or [""])[0]
        raise URDFError(str(urdf), f"cannot be parsed: {reason or type(failure).__name__}")
    if messages and xml is None:  # warnings: hand them on (once)
        print("\n".join(messages), file=sys.stderr)
    return model, geom


_FLOATING_HINT = ("a wheeled robot moves in the ground plane: make this root joint "
                  "type=\"planar\" (it then becomes the base x, y, theta), or remove it and "
                  "its world link (dcji-pin adds its planar base: robot.root = \"planar\", the "
                  "default), or lock it with robot.lock_joints")


def _without_planar_root(urdf: Path, joint_name: str) -> tuple[str, pin.SE3]:
    """The URDF's text without its planar root joint and world link; and the joint's origin.

    Raises:
        UnsupportedJoint: the world link is not empty, has other joints, or the plane is not
            the origin frame's xy plane.
    """
    tree = ET.parse(urdf)
    robot = tree.getroot()
    joint = next(j for j in robot.findall("joint") if j.get("name") == joint_name)
    parent = joint.find("parent").get("link")
    world = next(link for link in robot.findall("link") if link.get("name") == parent)
    others = [j.get("name") for j in robot.findall("joint")
              if j is not joint and j.find("parent") is not None
              and j.find("parent").get("link") == parent]
    if others or any(world.find(tag) is not None for tag in ("inertial", "visual", "collision")):
        raise UnsupportedJoint(
            joint_name, "planar root joint",
            f"its parent link '{parent}' must be empty (no inertial, visual or collision) and "
            f"carry only this joint (it also carries: {', '.join(others) or 'none'}), since "
            f"dcji-pin drops it and maps the joint onto its base x, y, theta")
    axis = joint.find("axis")
    if axis is not None:
        a = np.array([float(x) for x in axis.get("xyz", "1 0 0").split()])
        if a.shape != (3,) or np.linalg.norm(a[:2]) > 1e-9 * np.linalg.norm(a) or a[2] <= 0:
            raise UnsupportedJoint(joint_name, "planar root joint",
                                   f"its <axis xyz> is {axis.get('xyz')}: the plane of motion "
                                   f"must be the xy plane of its <origin> frame (axis 0 0 1)")
    origin = joint.find("origin")
    placement = pin.SE3.Identity()
    if origin is not None:
        xyz = np.array([float(x) for x in origin.get("xyz", "0 0 0").split()])
        rpy = np.array([float(x) for x in origin.get("rpy", "0 0 0").split()])
        placement = pin.SE3(pin.rpy.rpyToMatrix(*rpy), xyz)
    robot.remove(joint)
    robot.remove(world)
    return ET.tostring(robot, encoding="unicode"), placement


def _root_joint(model: pin.Model, urdf: Path, planar: bool, locked) -> str | None:
    """The URDF's planar root joint to map onto the base (None: none); refuses a floating one."""
    roots = [j for j in range(1, model.njoints) if model.parents[j] == 0]
    mapped = None
    for j in roots:
        name, kind = model.names[j], model.joints[j].shortname()
        if name in locked:
            continue
        if kind == "JointModelFreeFlyer":
            raise UnsupportedJoint(name, "JointModelFreeFlyer (a floating root joint, nq = 7, "
                                         "nv = 6)",
                                   _FLOATING_HINT)
        if kind == "JointModelPlanar":
            if not planar:
                raise UnsupportedJoint(
                    name, "planar root joint",
                    "robot.root = \"fixed\" says the robot has no base: drop robot.root (the "
                    "default, \"planar\", uses this joint as the base x, y, theta) or lock it "
                    "with robot.lock_joints")
            if len(roots) > 1:
                raise UnsupportedJoint(name, "planar root joint",
                                       "it must be the only joint of the URDF's root link")
            mapped = name
    return mapped


def _check_inertias(model, urdf: Path) -> None:
    """URDFError unless every body has a finite mass >= 0 and a finite, positive semidefinite
    rotational inertia (a negative mass makes M(q) indefinite, and the DCJI's metric with it),
    and every link of the URDF a mass >= 0 (a negative one hides in a merged body)."""
    try:
        links = ET.parse(urdf).getroot().iter("link")
    except (ET.ParseError, OSError):
        links = ()  # urdfdom read it; its messages name any problem
    for link in links:
        mass = link.find("inertial/mass")
        try:
            value = float(mass.get("value", "0")) if mass is not None else 0.0
        except ValueError:
            continue
        if not value >= 0:
            raise URDFError(str(urdf), f"link '{link.get('name')}' has mass {value:g}: masses "
                                       f"must be >= 0 and inertias positive semidefinite")
    for i in range(model.njoints):  # 0: the root link and what is fixed to it
        Y = model.inertias[i]
        inertia, lever = np.asarray(Y.inertia), np.asarray(Y.lever)
        if not (np.isfinite(Y.mass) and np.all(np.isfinite(inertia))
                and np.all(np.isfinite(lever))):
            eig = "not finite"
        else:
            values = np.linalg.eigvalsh(inertia)
            if Y.mass >= 0 and values.min() >= -1e-9 * max(1.0, float(np.abs(values).max())):
                continue
            eig = ", ".join(f"{v:.4g}" for v in values)
        body = f"joint '{model.names[i]}'" if i else "the root link"
        raise URDFError(str(urdf), f"the body of {body} has mass {Y.mass:g} "
                                   f"and rotational inertia eigenvalues {eig}: masses must be "
                                   f">= 0 and inertias positive semidefinite")


def _build_model(urdf: Path, planar: bool, geometry_type=None, package_dirs=(), locked=()):
    """The Pinocchio model of a URDF on the planar base (if asked), and its geometry if asked.

    The base is the URDF's planar root joint if it has one (not in ``locked``), else
    dcji-pin's own (module docstring). Returns (model, geometry model or None, the URDF root
    joint mapped onto the base or None).
    """
    if not urdf.is_file():
        raise URDFError(str(urdf), "no such file")
    model, geom = _parse(urdf, None, geometry_type, package_dirs)
    _check_inertias(model, urdf)
    root = _root_joint(model, urdf, planar, locked)
    placement = None
    if root is not None:
        try:
            xml, placement = _without_planar_root(urdf, root)
        except (ET.ParseError, ValueError, StopIteration, AttributeError) as exc:
            raise URDFError(str(urdf), f"cannot map its planar root joint '{root}': "
                                       f"{exc}") from None
        model, geom = _parse(urdf, xml, geometry_type, package_dirs)
    if planar:
        base, mount = planar_base_model(placement)
        if geom is None:
            model = pin.appendModel(base, model, mount, pin.SE3.Identity())
        else:
            model, geom = pin.appendModel(base, model, pin.GeometryModel(), geom, mount,
                                          pin.SE3.Identity())
    return model, geom, root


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
    model, _, root_joint = _build_model(spec.urdf, planar, locked=tuple(spec.lock_joints))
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
                      root_joint)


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
    from .errors import DerivativeMismatch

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
    from .errors import ModelFileError

    path = str(spec.path)
    frames = robot.frame_names
    one_dof = [n for n in robot.joint_names
               if robot.model.joints[robot.model.getJointId(n)].nv == 1]

    def frame(name: str, key: str) -> None:
        if not robot.model.existFrame(name):
            raise FrameNotFound(name, frames, path, key)

    def joint(name: str, key: str) -> None:
        if name not in one_dof:
            why = ("is not a 1-dof joint" if robot.model.existJointName(name) else "not found")
            raise JointNotFound(name, one_dof, why, path, key)

    for i, c in enumerate(spec.constraints):
        if c.type == "no_slip":
            frame(c.frame, f"constraints[{i}].frame")
        elif c.type == "rolling":
            joint(c.joint, f"constraints[{i}].joint")
    for i, u in enumerate(spec.inputs):
        if u.joint is not None:
            joint(u.joint, f"inputs[{i}].joint")
        else:
            frame(u.frame, f"inputs[{i}].frame")
        if u.name is not None and u.name in ("t", *robot.coordinate_names):
            raise ModelFileError(path, f"inputs[{i}].name",
                                 f"{u.name!r} is the name of a coordinate (or t): the CSV has "
                                 f"a column of each; choose another name")
    out = spec.output
    if out.frame is not None:
        frame(out.frame, "output.frame")
    coords = robot.coordinate_names
    for i, n in enumerate(out.names):
        if n not in coords:
            raise JointNotFound(n, coords, "is not a coordinate", path, f"output.names[{i}]")
    for n in spec.problem.q0:
        if n not in coords:
            raise JointNotFound(n, coords, "is not a coordinate", path, f"problem.q0.{n}")
