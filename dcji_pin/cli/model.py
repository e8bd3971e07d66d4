"""``dcji-pin model FILE``: what dcji-pin reads from a URDF or a model file, for a person.

FILE is a URDF (``*.urdf`` / ``*.xml``, loaded on the planar base x, y, θ) or a model file
(a path, or the name of a bundled model such as ``trident_snake_body``). The report lists
the joints with their indices in q (nq) and in v (nv), the frames, the bodies with their
masses, the total mass and M(q) at the neutral configuration; for a model file also the
constraint rows, rank l, the m inputs, the output, the URDF's joint limits, and at the model
file's q0 the matrices A(q0) (the raw constraint rows), S(q0), G(q0) and F(q0) = Gᵀ M G, with
row and column names. ``--frame NAME`` prints only that frame's placement at the neutral
configuration.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..model_problem import start_coordinates
from ..robot.limits import joint_limits
from ..robot.model import BASE_JOINTS, RobotModel, load_robot
from ..robot.system import System, load

__all__ = ["format_matrix", "frame_report", "register", "report", "run"]

URDF_SUFFIXES = (".urdf", ".xml")


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``model`` subcommand."""
    parser = subparsers.add_parser(
        "model",
        help="print the joints, frames, masses and M(q) of a URDF or a model file",
        description="Print what dcji-pin reads from a URDF or a model file: the joints "
                    "(indices in q and v), frames, bodies and masses, and M(q) at the neutral "
                    "configuration; for a model file also the constraint rows, rank l, the "
                    "inputs, the output, the joint limits and A(q0), S(q0), G(q0), F(q0) with "
                    "row and column names.",
    )
    parser.add_argument("file", metavar="FILE",
                        help="a URDF (*.urdf, *.xml; loaded on a planar base) or a model file "
                             "(path, or a bundled name such as trident_snake_body)")
    parser.add_argument("--frame", metavar="NAME",
                        help="print only this frame's placement at the neutral configuration")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Load FILE and print the report (or one frame's placement)."""
    robot, system = _load(args.file)
    if args.frame is not None:
        print(frame_report(robot, args.frame))
    else:
        print(report(robot, system))
    return 0


def _load(file: str) -> tuple[RobotModel, System | None]:
    if Path(file).suffix.lower() in URDF_SUFFIXES:
        return load_robot(file), None
    system = load(file)
    return system.robot, system


# ---------------------------------------------------------------------- formatting
def _num(x: float, zero: float) -> str:
    return "0" if abs(x) <= zero else f"{x:.6g}"


def format_matrix(A: np.ndarray, rows: list[str], cols: list[str], indent: str = "  ") -> str:
    """A labelled matrix, right-aligned, 6 significant digits; |a| ≤ 1e-13·max|A| shows as 0."""
    A = np.atleast_2d(np.asarray(A, dtype=float))
    zero = 1e-13 * float(np.max(np.abs(A))) if A.size else 0.0
    cells = [[_num(x, zero) for x in row] for row in A]
    width = max([len(c) for row in cells for c in row] + [len(c) for c in cols])
    head = max(len(r) for r in rows) if rows else 0
    lines = [indent + " " * head + "  " + "  ".join(c.rjust(width) for c in cols)]
    for label, row in zip(rows, cells, strict=True):
        lines.append(indent + label.ljust(head) + "  " + "  ".join(c.rjust(width) for c in row))
    return "\n".join(lines)


def _table(header: list[str], rows: list[list[str]], indent: str = "  ") -> str:
    widths = [max(len(str(x)) for x in col) for col in zip(header, *rows, strict=True)]
    def line(cells) -> str:
        return (indent + "  ".join(str(x).ljust(w)
                                   for x, w in zip(cells, widths, strict=True))).rstrip()

    return "\n".join([line(header), *(line(row) for row in rows)])


def _vec(x: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:.6g}" if abs(v) > 1e-15 else "0" for v in x) + ")"


# ---------------------------------------------------------------------- the report
def _joints(robot: RobotModel) -> str:
    model = robot.model
    coords: dict[str, list[str]] = {}
    for c in robot.coordinates:
        coords.setdefault(c.joint, []).append(c.name)
    rows = []
    for jid in range(1, model.njoints):
        joint, name = model.joints[jid], model.names[jid]
        kind = joint.shortname().removeprefix("JointModel")
        if robot.has_planar_base and name in BASE_JOINTS:
            kind += " (planar base)"
        rows.append([name, kind, str(joint.idx_q), str(joint.nq), str(joint.idx_v),
                     str(joint.nv), ", ".join(coords.get(name, []))])
    return _table(["name", "type", "idx_q", "nq", "idx_v", "nv", "coordinate"], rows)


def _bodies(robot: RobotModel) -> str:
    model = robot.model
    rows = []
    for jid in range(1, model.njoints):
        inertia = model.inertias[jid]
        links = [f.name for f in model.frames
                 if f.type == pin.FrameType.BODY and f.parentJoint == jid]
        if inertia.mass == 0.0 and not links:
            continue
        rows.append([model.names[jid], ", ".join(links) or "-", f"{inertia.mass:.6g}",
                     _vec(inertia.lever), f"{inertia.inertia[2, 2]:.6g}"])
    return _table(["joint", "links (URDF, merged)", "mass [kg]", "com [m, joint frame]",
                   "Izz at com [kg·m²]"], rows)


def _frames(robot: RobotModel) -> str:
    model = robot.model
    rows = [[f.name, str(f.type).rsplit(".", 1)[-1], model.names[f.parentJoint]]
            for f in model.frames]
    return _table(["name", "type", "parent joint"], rows)


def report(robot: RobotModel, system: System | None = None) -> str:
    """The whole report of a robot (and of its model file's system, if given)."""
    names = robot.coordinate_names
    q_n = robot.q_neutral
    out = []
    if system is not None and system.spec is not None:
        spec = system.spec
        out.append(f"model file  {spec.path}")
        out.append(f"name        {spec.name}" + (f": {spec.description}" if spec.description
                                                 else ""))
    out.append(f"URDF        {robot.urdf}")
    if robot.root == "free_flyer":
        joint = (f"the URDF's floating root joint '{robot.root_joint}'"
                 if robot.root_joint is not None else "joint base_free_flyer added by dcji-pin")
        base = (f"free_flyer ({joint}, coordinates x, y, z [m] and the rotation vector rx, ry, "
                f"rz [rad]; q holds the position and the orientation's unit quaternion, v the "
                f"body twist in its own axes)")
    elif robot.root_joint is not None:
        base = (f"planar: the URDF's root joint '{robot.root_joint}' as the joints "
                + ", ".join(BASE_JOINTS) + " (coordinates x [m], y [m], theta [rad])")
    elif robot.has_planar_base:
        base = ("planar (joints " + ", ".join(BASE_JOINTS) + " added by dcji-pin, coordinates "
                "x [m], y [m], theta [rad])")
    elif robot.root == "xy_spherical":
        base = ("xy_spherical (joints base_x, base_y, base_rotation added by dcji-pin, "
                "coordinates x [m], y [m] and the rotation vector rx, ry, rz [rad]; the "
                "orientation a unit quaternion in q)")
    else:
        base = "fixed"
    out.append(f"base        {base}")
    if robot.locked:
        out.append(f"locked      {', '.join(robot.locked)}")
    out.append(f"sizes       nq = {robot.nq}, nv = {robot.nv}")
    out.append("")
    out.append(f"Joints ({robot.model.njoints - 1}):")
    out.append(_joints(robot))
    out.append("")
    out.append("Bodies (one per joint; URDF links fixed to each other are merged):")
    out.append(_bodies(robot))
    out.append(f"Total mass  {robot.total_mass:.6g} kg")
    out.append("")
    out.append(f"Frames ({len(robot.model.frames)}):")
    out.append(_frames(robot))
    out.append("")
    out.append(f"M(q) at the neutral configuration, (nv × nv) = ({robot.nv} × {robot.nv}) "
               "[kg, kg·m, kg·m²]:")
    out.append(f"  q_neutral = {_vec(q_n)}")
    out.append(format_matrix(robot.M(q_n), names, names))
    if system is not None:
        out.append("")
        out.extend(_system_report(system))
    return "\n".join(out)


def _system_report(system: System) -> list[str]:
    robot = system.robot
    names = robot.coordinate_names
    cons = system.constraints
    out = [f"Constraints A(q) v = 0: {cons.raw.n} rows, rank l = {system.l}"
           + (" (rows reduced by rank)" if cons.redundant else "") + ":"]
    out.extend(f"  {k + 1}. {label}" for k, label in enumerate(cons.labels))
    out.append(f"Inputs u (m = nv - l = {system.nv} - {system.l} = {system.m}):")
    for k, (label, spec_) in enumerate(zip(system.input_labels, system.inputs, strict=True)):
        what = spec_.joint if spec_.joint is not None else f"{spec_.frame}.{spec_.component}" \
            + (" in world axes" if spec_.axes == "world" else "")
        if spec_.object is not None:
            what = f"python {spec_.object}"
        out.append(f"  u{k + 1} = {label}" + (f" ({what})" if label != what else ""))
    spec = system.output_map.spec
    kind = spec.type + (f" of {spec.frame}" if spec.frame else "")
    lims = joint_limits(robot)
    if lims:
        out.append("Joint limits (URDF <limit>; reported, kept with --joint-limits):")
        out.extend(f"  {n}: [{lim.lower:.6g}, {lim.upper:.6g}] {lim.unit}"
                   for n, lim in lims.items())
    out.append(f"Output y = k(q): {kind}, r = {system.r}: {', '.join(system.output_map.names)}")
    c0 = start_coordinates(system.spec, robot)
    q0 = robot.q_from_coordinates(c0)
    out.append("")
    out.append("q0 (problem.q0 of the model file), named coordinates c0:")
    out.append("  " + ", ".join(f"{n} = {v:.6g}" for n, v in zip(names, c0, strict=True)))
    labels = _input_columns(system)
    A_raw = cons.raw_matrix(q0)
    rows = [f"{k + 1}. {label}" for k, label in enumerate(cons.labels)]
    out.append(f"A(q0), the raw constraint rows, (rows × nv) = ({cons.raw.n} × {system.nv})"
               + (f", rank {system.l}" if cons.redundant else "") + ":")
    out.append(format_matrix(A_raw, rows, names))
    out.append(f"S(q0), the input rows (u = S v), (m × nv) = ({system.m} × {system.nv}):")
    out.append(format_matrix(system.S(q0), labels, names))
    out.append(f"G(q0), (nv × m) = ({system.nv} × {system.m}):")
    out.append(format_matrix(system.G(q0), names, labels))
    out.append(f"F(q0) = Gᵀ M G, (m × m) = ({system.m} × {system.m}):")
    out.append(format_matrix(system.F(q0), labels, labels))
    out.extend(_actuator_report(system, q0, labels))
    return out


def _actuator_report(system: System, q0: np.ndarray, labels: list[str]) -> list[str]:
    """The actuators, B(q0) and eq. 23's S(q0) = Gᵀ B (none without ``[[actuators]]``)."""
    from ..robot.actuators import actuators_of

    act = actuators_of(system)
    if act.n == 0:
        return ["Actuators: none ([[actuators]] of the model file): no torques"]
    out = [f"Actuators tau (n_a = {act.n}), columns of B(q):"]
    for k, (s, unit) in enumerate(zip(act.specs, act.units, strict=True)):
        what = s.joint if s.joint is not None else f"{s.frame} {s.component} (LOCAL)"
        limit = act.effort_limits[k]
        out.append(f"  {s.column} [{unit}]: {what}"
                   + (f", effort limit {limit:.6g}" if math.isfinite(limit) else ""))
    B = act.B(q0)
    G = system.G(q0)
    out.append(f"B(q0), (nv × n_a) = ({system.nv} × {act.n}):")
    out.append(format_matrix(B, list(system.robot.coordinate_names), act.columns))
    out.append(f"S(q0) = Gᵀ B of eq. 23 (F u' + P = S tau), (m × n_a) = ({system.m} × "
               f"{act.n}):")
    out.append(format_matrix(G.T @ B, labels, act.columns))
    return out


def _input_columns(system: System) -> list[str]:
    """u1 (name), u2 (name), ...: a column label per input."""
    return [f"u{k + 1}" + (f" ({label})" if label != f"u{k + 1}" else "")
            for k, label in enumerate(system.input_labels)]


def frame_report(robot: RobotModel, name: str) -> str:
    """One frame's world placement at the neutral configuration.

    Raises:
        FrameNotFound: an unknown frame (the error lists the valid frames).
    """
    fid = robot.frame_id(name)
    model, data = robot.model, robot.data
    pin.framesForwardKinematics(model, data, robot.q_neutral)
    frame = model.frames[fid]
    oMf = data.oMf[fid]
    rpy = pin.rpy.matrixToRpy(oMf.rotation)
    R = format_matrix(oMf.rotation, ["", "", ""], ["", "", ""], indent="    ").splitlines()[1:]
    lines = [
        f"frame {frame.name} ({str(frame.type).rsplit('.', 1)[-1]}, parent joint "
        f"{model.names[frame.parentJoint]}) at the neutral configuration, in the world:",
        f"  translation [m]   {_vec(oMf.translation)}",
        f"  rpy [rad]         {_vec(rpy)}  (yaw {math.degrees(rpy[2]):.6g}°)",
        "  rotation",
        *R,
    ]
    return "\n".join(lines)
