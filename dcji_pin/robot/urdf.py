"""A URDF into a Pinocchio model on dcji-pin's planar base (three 1-dof joints x, y, θ).

The URDF's own root joint
-------------------------
Many mobile-robot URDFs carry their base joint: a ``world`` link and a ``planar`` joint to
the robot's root link. Such a root joint *is* used as the base: it is mapped onto the chain
above (its ``<origin>`` becomes the placement of ``base_x``, so the base pose is
origin · (x, y, θ) exactly as Pinocchio's planar joint has it) and the URDF's ``world`` link
is dropped (it must be empty: no inertial, visual or collision, no other joint). The
coordinates are x, y, theta (nq = nv = 3), not Pinocchio's (x, y, cos θ, sin θ) (nq = 4,
nv = 3). The plane is the xy plane of the joint's origin frame (``<axis>`` absent or
0 0 1). :attr:`~dcji_pin.robot.model.RobotModel.root_joint` keeps the URDF joint's name. A planar
root joint named in ``robot.lock_joints`` is locked instead (and dcji-pin's base is added).

A ``floating`` root joint (Pinocchio's free-flyer, nq = 7, nv = 6) is the base of
``robot.root = "free_flyer"`` (kept as Pinocchio parses it, coordinates x, y, z, rx, ry, rz:
:mod:`dcji_pin.robot.chart`); without one, that root adds its own free flyer
``base_free_flyer``. With another root it is refused with
:class:`~dcji_pin.errors.UnsupportedJoint`: a wheeled robot moves in the ground plane, so
make the joint ``planar`` (or remove it and keep ``robot.root = "planar"``), lock it, or say
``robot.root = "free_flyer"``.

Other joints that are not abelian (spherical, a planar joint that is not the root, ...)
are refused with :class:`~dcji_pin.errors.UnsupportedJoint` naming the joint.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import UnsupportedJoint, URDFError

__all__ = ["BASE_JOINTS", "FREE_FLYER_JOINT", "SPHERICAL_BASE_JOINTS", "build_model",
           "free_flyer_base_model", "planar_base_model", "xy_spherical_base_model"]

BASE_JOINTS = ("base_x", "base_y", "base_theta")
"""Names of the planar base's joints; their coordinates are named x, y, theta."""
SPHERICAL_BASE_JOINTS = ("base_x", "base_y", "base_rotation")
"""Names of the joints of ``root = "xy_spherical"``: x, y, then a spherical joint whose
coordinates are its rotation vector rx, ry, rz (:mod:`dcji_pin.robot.chart`)."""


def planar_base_model(placement: pin.SE3 | None = None) -> tuple[pin.Model, int]:
    """The planar base: PX → PY → RZ joints with massless links; returns (model, mount frame).

    Coordinates (x [m], y [m], θ [rad]), nq = nv = 3; the URDF's root link is attached at the
    frame ``base_mount`` of the last joint. ``placement`` (default identity) places the
    plane: the base pose is placement · (x, y, θ).
    """
    joints = (pin.JointModelPX(), pin.JointModelPY(), pin.JointModelRZ())
    return _chain_base(BASE_JOINTS, joints, placement, joint_frames=False)


def xy_spherical_base_model(placement: pin.SE3 | None = None) -> tuple[pin.Model, int]:
    """The base of ``root = "xy_spherical"``: PX → PY → spherical; returns (model, mount frame).

    Coordinates (x [m], y [m], then the rotation vector (rx, ry, rz) [rad] of the spherical
    joint), nq = 2 + 4 (the orientation as a unit quaternion), nv = 2 + 3 (the angular
    velocity in the mounted link's own axes). The URDF's root link is attached at
    ``base_mount``, so its origin is the centre of rotation; ``placement`` places the plane.
    """
    joints = (pin.JointModelPX(), pin.JointModelPY(), pin.JointModelSpherical())
    return _chain_base(SPHERICAL_BASE_JOINTS, joints, placement, joint_frames=True)


FREE_FLYER_JOINT = "base_free_flyer"
"""The free-flyer joint that ``root = "free_flyer"`` adds when the URDF has no floating root."""


def free_flyer_base_model() -> tuple[pin.Model, int]:
    """The base of ``root = "free_flyer"``: one free-flyer joint; returns (model, mount frame).

    Coordinates (x, y, z [m], then the rotation vector rx, ry, rz [rad]), nq = 3 + 4 (the
    orientation a unit quaternion), nv = 6 (the body twist (v, ω) in the mounted link's axes).
    """
    return _chain_base((FREE_FLYER_JOINT,), (pin.JointModelFreeFlyer(),), None,
                       joint_frames=True)


def _chain_base(names, joints, placement: pin.SE3 | None, joint_frames: bool):
    """A chain of ``joints`` with massless links and the frame ``base_mount`` on the last:
    (model, mount frame); ``placement`` places the first joint, ``joint_frames`` adds a frame
    per joint."""
    base = pin.Model()
    parent = 0
    for k, (name, joint) in enumerate(zip(names, joints, strict=True)):
        where = placement if (k == 0 and placement is not None) else pin.SE3.Identity()
        parent = base.addJoint(parent, joint, where, name)
        base.appendBodyToJoint(parent, pin.Inertia.Zero(), pin.SE3.Identity())
        if joint_frames:
            base.addJointFrame(parent)
    mount = base.addFrame(pin.Frame("base_mount", parent, 0, pin.SE3.Identity(),
                                    pin.FrameType.OP_FRAME))
    return base, mount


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
                  "default), or lock it with robot.lock_joints; a body that moves in space "
                  "keeps it with robot.root = \"free_flyer\"")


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


def _root_joint(model: pin.Model, urdf: Path, planar: bool, locked,
                free_flyer: bool = False) -> str | None:
    """The URDF's planar root joint to map onto the base, or (``free_flyer``) its floating
    root joint to keep as the base (None: none); refuses a floating one otherwise."""
    roots = [j for j in range(1, model.njoints) if model.parents[j] == 0]
    mapped = None
    for j in roots:
        name, kind = model.names[j], model.joints[j].shortname()
        if name in locked:
            continue
        if kind == "JointModelFreeFlyer" and free_flyer:
            if len(roots) > 1:
                raise UnsupportedJoint(name, "floating root joint",
                                       "it must be the only joint of the URDF's root link")
            mapped = name
        elif kind == "JointModelFreeFlyer":
            raise UnsupportedJoint(name, "JointModelFreeFlyer (a floating root joint, nq = 7, "
                                         "nv = 6)",
                                   _FLOATING_HINT)
        if kind == "JointModelPlanar":
            if free_flyer:
                raise UnsupportedJoint(name, "planar root joint",
                                       "robot.root = \"free_flyer\" adds a free flyer: drop "
                                       "this joint, or lock it with robot.lock_joints")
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


def build_model(urdf: Path, root_kind: str, geometry_type=None, package_dirs=(), locked=(),
                root_height: float = 0.0):
    """The Pinocchio model of a URDF on its base (``root_kind``: "planar", "xy_spherical",
    "free_flyer" or "fixed"), and its geometry if asked.

    The planar base is the URDF's planar root joint if it has one (not in ``locked``), else
    dcji-pin's own (module docstring); the "xy_spherical" base is placed ``root_height`` [m]
    above the plane. Returns (model, geometry model or None, the URDF root joint mapped onto
    the base or None).
    """
    planar, free_flyer = root_kind == "planar", root_kind == "free_flyer"
    if not urdf.is_file():
        raise URDFError(str(urdf), "no such file")
    model, geom = _parse(urdf, None, geometry_type, package_dirs)
    _check_inertias(model, urdf)
    root = _root_joint(model, urdf, planar, locked, free_flyer)
    if free_flyer:  # the URDF's floating root joint as it is, or one added
        if root is None:
            model, geom = _append_base(free_flyer_base_model(), model, geom)
        return model, geom, root
    placement = None
    if root is not None:
        try:
            xml, placement = _without_planar_root(urdf, root)
        except (ET.ParseError, ValueError, StopIteration, AttributeError) as exc:
            raise URDFError(str(urdf), f"cannot map its planar root joint '{root}': "
                                       f"{exc}") from None
        model, geom = _parse(urdf, xml, geometry_type, package_dirs)
    if root_kind != "fixed":
        model, geom = _append_base(
            planar_base_model(placement) if planar else xy_spherical_base_model(
                pin.SE3(np.eye(3), np.array([0.0, 0.0, root_height]))), model, geom)
    return model, geom, root


def _append_base(base_mount: tuple[pin.Model, int], model: pin.Model, geom):
    """The URDF's model (and geometry) mounted on a base at its frame ``base_mount``."""
    base, mount = base_mount
    if geom is None:
        return pin.appendModel(base, model, mount, pin.SE3.Identity()), None
    return pin.appendModel(base, model, pin.GeometryModel(), geom, mount, pin.SE3.Identity())
