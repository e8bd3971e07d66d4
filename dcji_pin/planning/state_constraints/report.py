"""Each constraint's worst value along a motion, and the checks of a problem before planning.

:func:`report` measures every constraint of a problem (:func:`~.terms.build`) on a motion:
its smallest slack s (clearance [m], joint-limit margin [rad or m], u_max,i − |u_i|) and
when it is reached. On a planner's result it is meant for the *accurate* motion: the
:class:`~dcji_pin.motion.trajectory.Trajectory` of ``PlanResult.trajectory`` (the continuous motion
sampled on the final grid's nodes) and, with ``motion`` (``PlanResult.certificate.motion``),
the same motion's dense output sampled ``dense`` times finer, so that a dip between the
nodes is seen too.

:func:`check_feasible` raises :class:`~dcji_pin.errors.ConstraintViolation` for what no plan
can change: the start in collision or beyond a limit (or nearer than the margin), the goal
inside an obstacle (when the output fixes the clearance frame's end position: a base pose
with the base's disc, a frame output with that frame's disc) or beyond a joint limit (a
coordinates output), and input bounds that cannot carry the base over the goal's distance
in T (checked where the bound on the base's speed, max ‖G_xy(q) diag(u_max) σ‖ over signs
σ, does not depend on the configuration: then |Δp| ≤ T · that bound is necessary).
"""

from __future__ import annotations

import itertools
import math
from typing import TYPE_CHECKING

import numpy as np

from ...errors import ConstraintViolation, NonholonomicSystemError
from ...obstacles import BASE_FRAME
from .terms import Clearance, Constraint, InputBound, JointLimitSide, build, frame_points

if TYPE_CHECKING:
    from ...motion.trajectory import Trajectory

__all__ = ["check_feasible", "report", "require", "slacks", "worst"]

DENSE = 8
"""How many samples per node interval :func:`report` takes of a dense motion."""
DENSE_MAX = 20_000
"""The most samples :func:`report` takes of a dense motion."""


def _samples(problem, trajectory: Trajectory | None, motion, dense: int):
    """(t, c, q, u) of the trajectory's samples merged with the motion's dense samples."""
    system, basis = problem.system, problem.basis
    parts_t, parts_c, parts_u = [], [], []
    if trajectory is not None:
        parts_t.append(np.asarray(trajectory.t, dtype=float))
        parts_c.append(np.asarray(trajectory.c, dtype=float))
        parts_u.append(np.asarray(trajectory.u, dtype=float))
    if motion is not None:
        n_nodes = len(trajectory.t) - 1 if trajectory is not None else 200
        n = int(min(max(dense * n_nodes, 2), DENSE_MAX))
        t = np.linspace(0.0, basis.T, n + 1)
        c = np.asarray(motion.dense(t)).T.copy()
        c[-1] = motion.c_T
        u = basis.functions(t) @ np.asarray(motion.lam).reshape(system.m, basis.k).T
        parts_t.append(t)
        parts_c.append(c)
        parts_u.append(u)
    t, c, u = np.concatenate(parts_t), np.vstack(parts_c), np.vstack(parts_u)
    q = np.array([system.robot.q_from_coordinates(ci) for ci in c])
    return t, c, q, u


def slacks(problem, constraints: list[Constraint], t, c, q, u) -> list[np.ndarray]:
    """Every constraint's slack at the samples, (n,) each; a frame point's positions are
    computed once for all the obstacles it keeps clear of."""
    system = problem.system
    points: dict = {}
    out = []
    for con in constraints:
        if isinstance(con, Clearance):
            key = (con.fid, con.disc.offset)
            if key not in points:
                points[key] = frame_points(system, q, con.fid, con.disc.offset, False)[0]
            out.append(con.obstacle.signed_distance(points[key]) - con.disc.radius)
        else:
            out.append(con.slack(system, t, c, q, u, derivatives=False)[0])
    return out


def worst(problem, constraints: list[Constraint], t, c, q, u) -> list[tuple[float, float]]:
    """(the smallest slack, its time [s]) of each constraint at the samples."""
    out = []
    for s in slacks(problem, constraints, t, c, q, u):
        i = int(np.argmin(s))
        out.append((float(s[i]), float(t[i])))
    return out


def report(problem, trajectory: Trajectory | None, motion=None,
           dense: int = DENSE) -> list[dict]:
    """Each constraint's worst value along a motion: one dict per constraint.

    Args:
        problem: the problem (its obstacles, clearance frames, joint limits, input bounds).
        trajectory: the motion's samples (t, c, u), e.g. ``PlanResult.trajectory``.
        motion: optionally the accurate motion (:class:`~dcji_pin.motion.continuous.
            ContinuousMotion`, ``PlanResult.certificate.motion``), sampled ``dense`` times
            per node interval of ``trajectory`` (at most :data:`DENSE_MAX` samples) in
            addition to the trajectory's own samples.

    Returns:
        Per constraint: ``kind`` ("clearance", "joint_limit", "input_bound"), ``name``,
        ``unit``, ``required`` (the margin the planner keeps), ``slack`` (the smallest
        slack: clearance d − ρ [m], distance from the limit, u_max − |u|), ``t`` (when),
        ``satisfied`` (slack ≥ 0), and by kind: ``obstacle``, ``frame``, ``radius``,
        ``offset``, ``min_clearance`` [m]; ``joint``, ``side``, ``limit``,
        ``worst_value``; ``input``, ``u_max``, ``max_abs_u``.
    """
    constraints = build(problem)
    if not constraints:
        return []
    t, c, q, u = _samples(problem, trajectory, motion, dense)
    out = []
    for con, (s, at) in zip(constraints, worst(problem, constraints, t, c, q, u), strict=True):
        entry = {**con.describe(), "slack": s, "t": at, "satisfied": bool(s >= 0.0),
                 "samples": len(t)}
        if isinstance(con, Clearance):
            entry["min_clearance"] = s
        elif isinstance(con, JointLimitSide):
            entry["worst_value"] = con.limit - con.sign * s
        elif isinstance(con, InputBound):
            entry["max_abs_u"] = con.u_max - s
        out.append(entry)
    return out


def require(entries: list[dict], result: object = None) -> None:
    """Raise :class:`~dcji_pin.errors.ConstraintViolation` for the worst entry of a
    :func:`report` whose slack is negative (a plan that violates a constraint is no success).
    """
    bad = [e for e in entries if not e["slack"] >= 0.0]
    if bad:
        e = min(bad, key=lambda x: x["slack"] if x["slack"] == x["slack"] else -math.inf)
        raise ConstraintViolation(e["name"], e["slack"], e["t"],
                                  "the accurate motion violates the constraint", result)


def _speed_bound(system, idx: np.ndarray, u_max: np.ndarray, q: np.ndarray) -> float:
    """max over sign vectors σ of ‖G(q)[idx] diag(u_max) σ‖ (the rows idx of ċ = G u)."""
    B = system.G(q)[idx] * u_max[None, :]
    return max(float(np.linalg.norm(B @ np.array(sig)))
               for sig in itertools.product((-1.0, 1.0), repeat=len(u_max)))


def check_feasible(problem, samples: int = 32) -> None:
    """Raise :class:`~dcji_pin.errors.ConstraintViolation` when no plan can meet a constraint
    (see the module docstring); return None otherwise (which proves nothing more)."""
    system, robot = problem.system, problem.system.robot
    constraints = build(problem)
    if not constraints:
        return
    c0 = problem.c0[None, :]
    q0 = robot.q_from_coordinates(problem.c0)[None, :]
    t0 = np.zeros(1)
    u0 = np.zeros((1, system.m))
    for con in constraints:
        if isinstance(con, InputBound):
            continue
        s = float(con.slack(system, t0, c0, q0, u0, derivatives=False)[0][0])
        if s < 0:
            what = "the start is in collision" if isinstance(con, Clearance) else \
                "the start is beyond the limit"
            raise ConstraintViolation(con.name, s, 0.0, what)
        if s < con.required:
            raise ConstraintViolation(con.name, s, 0.0, f"the start is nearer than the margin "
                                      f"{con.required:g} {con.unit}: lower the margin")
    _check_goal(problem, constraints)
    if problem.u_max is not None and robot.has_planar_base:
        _check_reach(problem, samples)


def _goal_position(problem, con: Clearance) -> np.ndarray | None:
    """The goal's XY of the clearance disc's centre, when the output fixes it."""
    spec = problem.system.output_map.spec
    if any(con.disc.offset):
        return None
    if spec.type == "base_pose" and con.disc.frame == BASE_FRAME:
        return np.asarray(problem.goal[:2], dtype=float)
    if spec.type in ("frame_position", "frame_pose") and con.disc.frame == spec.frame:
        return np.asarray(problem.goal[:2], dtype=float)
    return None


def _check_goal(problem, constraints) -> None:
    spec = problem.system.output_map.spec
    for con in constraints:
        if isinstance(con, Clearance):
            p = _goal_position(problem, con)
            if p is None:
                continue
            s = float(con.obstacle.signed_distance(p)[0] - con.disc.radius)
            label = "inside the obstacle" if s < 0 else "nearer than the margin"
        elif isinstance(con, JointLimitSide) and spec.type == "coordinates" \
                and con.coordinate in spec.names:
            value = float(problem.goal[list(spec.names).index(con.coordinate)])
            s = con.sign * (value - con.limit)
            label = "beyond the limit" if s < 0 else "nearer than the margin"
        else:
            continue
        if s < con.required:
            raise ConstraintViolation(con.name, s, float("nan"), f"the goal is {label}")


def _check_reach(problem, samples: int) -> None:
    """|Δp| ≤ T max ‖G_xy diag(u_max) σ‖ where that bound is the same at every configuration."""
    system, robot = problem.system, problem.system.robot
    spec = system.output_map.spec
    if spec.type != "base_pose":
        return
    u_max = np.asarray(problem.u_max, dtype=float)
    if not np.all(np.isfinite(u_max)) or system.m > 10:
        return
    iv = robot.base_v_indices
    rng = np.random.default_rng(0)
    configs = [problem.c0] + [problem.c0 + rng.uniform(-np.pi, np.pi, robot.nv)
                              for _ in range(samples)]
    try:
        bounds = [_speed_bound(system, iv[:2], u_max, robot.q_from_coordinates(c))
                  for c in configs]
    except NonholonomicSystemError:  # a singular sample: no uniform bound, no conclusion
        return
    if max(bounds) - min(bounds) > 1e-9 * max(max(bounds), 1e-300):
        return  # the bound depends on the configuration: no rigorous conclusion
    need = float(np.linalg.norm(np.asarray(problem.goal[:2]) - problem.c0[iv[:2]]))
    reach = problem.basis.T * bounds[0]
    if need > reach:
        raise ConstraintViolation(
            "input bounds " + ", ".join(f"|{n}| <= {b:g}"
                                        for n, b in zip(system.input_labels, u_max, strict=True)),
            reach - need, float("nan"),
            f"the base must move {need:.4g} m in T = {problem.basis.T:g} s, but with these "
            f"bounds it moves at most {bounds[0]:.4g} m/s, {reach:.4g} m in T")
