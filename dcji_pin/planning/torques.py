"""The torques along a plan: τ(t) of the reduced dynamics (eq. 23) on the plan's accurate motion.

q(t) and u(t) are the plan's trajectory (the accurate, continuous motion of λ sampled at the
final grid's nodes), u̇(t) = Ṗ(t) λ the basis's derivative; :class:`~dcji_pin.motion.dynamics.
ReducedDynamics` gives τ, the actuators' velocities and the traction forces at every sample.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..errors import SingularActuation
from ..motion.dynamics import Dynamics, ReducedDynamics
from ..motion.kernel import stages_function
from ..motion.trajectory import Trajectory
from ..robot.actuators import actuators_of

__all__ = ["dynamics_of_motion", "summary_line", "torques_along"]


def dynamics_of_motion(problem, lam: np.ndarray, traj: Trajectory,
                       kernel: str | None = "auto") -> Dynamics:
    """The :class:`~dcji_pin.motion.dynamics.Dynamics` at the samples of ``traj`` (a motion of λ),
    with G and ∂(G u)/∂q at the samples on the compiled kernel unless ``kernel`` is "python".

    Raises:
        ProblemError: the system has no actuators.
        SingularActuation: S(q) loses rank at a sample.
    """
    system, basis = problem.system, problem.basis
    robot = system.robot
    Q = np.array([robot.q_from_coordinates(c) for c in traj.c])
    stages = stages_function(system, "python" if kernel == "python" else "auto")
    return ReducedDynamics(system).along(traj.t, Q, traj.u, basis.u_rate(lam, traj.t), stages)


def torques_along(problem, lam: np.ndarray, traj: Trajectory, events: list[str],
                  kernel: str | None = "auto") -> tuple[Trajectory, dict]:
    """The trajectory with its τ columns and results.json's ``dynamics`` record.

    A system without actuators, or with its own M(q) (``System.inertia``, as ``dcji-pin
    paper`` runs the paper's printed M: the URDF's RNEA would not be its dynamics), gets
    (traj, {}); where S(q) loses rank the plan keeps no torques and ``events`` says why.
    """
    act = actuators_of(problem.system)
    if act.n == 0 or problem.system.inertia is not None:
        return traj, {}
    try:
        dyn = dynamics_of_motion(problem, lam, traj, kernel)
    except SingularActuation as exc:
        events.append(f"no torques: {exc}")
        return traj, {}
    if getattr(problem, "effort_max", None) is not None:  # the problem's bounds, not the URDF's
        dyn = replace(dyn, effort_limits=np.asarray(problem.effort_max, dtype=float))
    crossing = dyn.singular_crossing()
    if crossing is not None:
        events.append(f"the actuators cannot drive this motion: S = G^T B is singular between "
                      f"t = {crossing[0]:.4g} and {crossing[1]:.4g} s (det S changes sign), "
                      f"where the torques are unbounded; the torques are those at the samples")
    return replace(traj, tau=dyn.tau, tau_names=tuple(act.columns)), dyn.record()


def summary_line(record: dict) -> str:
    """The plan summary's line on the torques (a ``dynamics`` record)."""
    worst = max(record["actuators"], key=lambda a: a["peak"])
    line = (f"peak |tau| {worst['peak']:.4g} {worst['unit']} ({worst['name']} at t = "
            f"{worst['peak_t']:.3g} s), peak power {record['power_peak']:.4g} W, energy drawn "
            f"{record['energy_drawn']:.4g} J")
    if record["traction"]:
        row = max(record["traction"], key=lambda r: r["peak"])
        line += f", peak traction {row['peak']:.4g} N ({row['constraint']})"
    over = [a for a in record["actuators"] if not a.get("within_limit", True)]
    if over:
        line += "; beyond the effort limit: " + ", ".join(
            f"{a['name']} ({a['peak']:.3g} > {a['effort_limit']:.3g} {a['unit']})" for a in over)
    crossing = record.get("actuation", {}).get("singular_between")
    if crossing:
        line += f"; S singular between t = {crossing[0]:.3g} and {crossing[1]:.3g} s"
    return line
