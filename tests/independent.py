"""The tests' own accurate integration of a plan's controls, independent of the planner.

A plan's claims about the real robot (its continuous end-point error, its trajectory) are
checked here by integrating q̇ = G(q) u(t), u(t) = P(t) λ, with scipy's DOP853 at tighter
tolerances than the planner's, on an input matrix G(q) that does not come from the
planner's code path:

* the trident snake: the paper's closed forms, eq. (43) (body inputs) and eq. (44) (joint
  inputs), in the paper's coordinates (:mod:`dcji_pin.studies.reference.trident_snake`);
* any other robot: G = [A; S]⁻¹ [0; I] from :meth:`System.A <dcji_pin.robot.system.System.A>` (the
  constraint rows with their rank reduction) and :meth:`System.S`, solved by numpy, and the
  output from Pinocchio's forward kinematics directly.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp

from dcji_pin.studies.reference import trident_snake as ts

RTOL = 1e-12
ATOL = 1e-13


def _trident_G(system):
    labels = system.input_labels
    if labels == ["base_link.vx", "base_link.vy", "base_link.wz"]:
        return ts.G43
    if labels == ["joint_1", "joint_2", "joint_3"]:
        return ts.G44
    return None


def input_matrix(system):
    """G as a function of the named coordinates c (nv,) -> (nv, m), off the planner's path."""
    G_paper = _trident_G(system)
    robot = system.robot
    if G_paper is not None and robot.nv == 6:
        idx = ts.paper_v_indices(robot)

        def G(c):
            out = np.zeros((robot.nv, system.m))
            out[idx] = G_paper(c[idx])
            return out
        return G

    def G(c):
        q = robot.q_from_coordinates(c)
        N = np.vstack([system.A(q), system.S(q)])
        rhs = np.vstack([np.zeros((system.l, system.m)), np.eye(system.m)])
        return np.linalg.solve(N, rhs)
    return G


def output(system, c: np.ndarray) -> np.ndarray:
    """k(q(c)) (r,) by Pinocchio's forward kinematics (or the base coordinates)."""
    robot = system.robot
    spec = system.output_map.spec
    if spec.type == "base_pose":
        return c[robot.base_v_indices].copy()
    if spec.type == "frame_position":
        model, data = robot.model, robot.model.createData()
        pin.framesForwardKinematics(model, data, robot.q_from_coordinates(c))
        return data.oMf[model.getFrameId(spec.frame)].translation.copy()
    raise NotImplementedError(f"no independent output for {spec.type!r}")


def integrate(problem, lam: np.ndarray, t_eval: np.ndarray | None = None):
    """The plan's motion: scipy's solution object (c(t) in ``sol.y``) of ċ = G(c) P(t) λ."""
    system, basis = problem.system, problem.basis
    G = input_matrix(system)

    def rhs(t, c):
        return G(c) @ basis.u(lam, t)

    sol = solve_ivp(rhs, (0.0, basis.T), problem.c0, method="DOP853", rtol=RTOL, atol=ATOL,
                    t_eval=t_eval)
    assert sol.success, sol.message
    return sol


def end_point_error(result) -> float:
    """‖k(q(T)) − y_d‖ of a PlanResult's λ, by this module's own integration."""
    sol = integrate(result.problem, result.lam)
    y_T = output(result.problem.system, sol.y[:, -1])
    return float(np.linalg.norm(y_T - result.problem.goal))
