"""The constraints of a problem as slacks along a motion, and their penalties as running costs.

Every state or input constraint of a :class:`~dcji_pin.planning.problem.Problem` is a slack s(t)
that must stay ≥ 0 along the motion, in the constraint's own unit:

* clearance of a robot disc (:class:`~dcji_pin.obstacles.ClearanceFrame`, centre p(q),
  radius ρ) from an obstacle with signed distance d: s = d(p(q)) − ρ [m];
* a joint limit of the URDF (:func:`dcji_pin.robot.limits.joint_limits`): s = upper − c_j or
  c_j − lower [rad or m];
* an input bound: s = u_max,i − |u_i(t)| [the input's unit: m/s or rad/s].

The planner asks for more than s ≥ 0: s ≥ σ, the required slack (the problem's ``margin``
[m, rad] for clearances and joint limits, ``margin`` · u_max,i for inputs), and drives the
penalty

    g = (σ − s) / scale,    φ(g) = max(0, g)³,    ℓ(t) = φ(g(t)),    z = ∫₀ᵀ ℓ dt

to zero (``scale``: 1 m, 1 rad, u_max,i, so g is a number). φ is zero exactly where the
constraint holds with its margin, and C² (φ' = 3 max(0, g)², φ'' = 6 max(0, g)): the
integrand and its gradient are continuous across the boundary, so that z and ∇z are exact
on the RK4 nodes' Simpson quadrature and no step sees a kink. A square max(0, g)² is only
C¹ (its Hessian jumps at g = 0); the cube costs nothing more. With one row z_i per
constraint (obstacle × frame, joint side, input) a row is exactly zero, value and gradient,
when its constraint holds: :func:`dcji_pin.planning.state_constraints.enforce` drops it.

q(c) = integrate(q_neutral, c) and every joint is abelian (:mod:`dcji_pin.robot.model`), so the
frames' tangent Jacobians (LOCAL_WORLD_ALIGNED, nv columns) are derivatives in c.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ...errors import ProblemError
from ...motion.costs import RunningCost
from ...motion.dynamics import ReducedDynamics
from ...motion.dynamics_derivatives import torques_and_derivatives
from ...obstacles import BASE_FRAME, ClearanceFrame, Obstacle
from ...robot.actuators import actuators_of
from ...robot.limits import LimitSide, joint_limits

if TYPE_CHECKING:
    from ...robot.system import System

__all__ = ["EXPONENT", "Clearance", "Constraint", "InputBound", "JointLimitSide", "Penalty",
           "build", "frame_points", "phi"]

EXPONENT = 3
"""The penalty's power: φ(g) = max(0, g)^EXPONENT (3: C², see the module docstring)."""


def phi(g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(φ(g), φ'(g)) = (max(0, g)³, 3 max(0, g)²), elementwise."""
    gp = np.maximum(g, 0.0)
    return gp ** EXPONENT, EXPONENT * gp ** (EXPONENT - 1)


def frame_id(system: System, frame: str) -> int:
    """The Pinocchio frame id of a clearance frame (``"base"``: the base's ``base_mount``).

    Raises:
        FrameNotFound: an unknown frame (listing the valid ones).
    """
    robot = system.robot
    if frame == BASE_FRAME and robot.has_planar_base:
        return robot.frame_id("base_mount")
    return robot.frame_id(frame)


_CACHE: dict = {}
_CACHE_SIZE = 16


def frame_points(system: System, q: np.ndarray, fid: int, offset=(0.0, 0.0, 0.0),
                 jacobian: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
    """World XY of a frame's point at every row of q (n, nq): p (n, 2) [m], ∂p/∂c (n, 2, nv).

    p = oMf · offset; its velocity is v_f + ω × (R offset), so ∂p/∂c = J_lin − [R o]ₓ J_ang
    (the frame's LOCAL_WORLD_ALIGNED Jacobian), rows x and y. The last few results are kept
    by the bytes of q (one frame point serves every obstacle it keeps clear of).
    """
    q = np.ascontiguousarray(q, dtype=float)
    model = system.robot.model
    key = (id(model), fid, tuple(offset), jacobian, q.shape, hash(q.tobytes()))
    hit = _CACHE.get(key)  # an entry holds its model: the id cannot be reused meanwhile
    if hit is not None and hit[0] is model and np.array_equal(hit[1], q):
        return hit[2], hit[3]
    P, Jp = _frame_points(system, q, fid, offset, jacobian)
    if len(_CACHE) >= _CACHE_SIZE:
        _CACHE.pop(next(iter(_CACHE)))
    _CACHE[key] = (model, q.copy(), P, Jp)
    return P, Jp


def _frame_points(system: System, q: np.ndarray, fid: int, offset, jacobian: bool):
    model, data = system.robot.model, system.robot.data
    o = np.asarray(offset, dtype=float)
    n = len(q)
    P = np.empty((n, 2))
    Jp = np.empty((n, 2, model.nv)) if jacobian else None
    for i in range(n):
        if jacobian:
            pin.computeJointJacobians(model, data, q[i])  # forward kinematics too
        else:
            pin.forwardKinematics(model, data, q[i])
        M = pin.updateFramePlacement(model, data, fid)
        r = M.rotation @ o
        P[i] = (M.translation + r)[:2]
        if jacobian:
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            lin, ang = J[:3], J[3:]
            # ω × r = −r × ω: rows x, y of −[r]ₓ J_ang
            Jp[i, 0] = lin[0] - (r[1] * ang[2] - r[2] * ang[1])
            Jp[i, 1] = lin[1] - (r[2] * ang[0] - r[0] * ang[2])
    return P, Jp


class Constraint(ABC):
    """One constraint s(t) ≥ 0 along a motion (see the module docstring).

    Attributes:
        kind: "clearance", "joint_limit" or "input_bound".
        name: a name for reports and errors.
        unit: the slack's unit ("m", "rad", or the input's).
        scale: the penalty's scale (g = (σ − s)/scale).
        required: σ, the slack the planner asks for (the margin) [unit].
    """

    kind: str
    name: str
    unit: str
    scale: float
    required: float

    @abstractmethod
    def slack(self, system: System, t: np.ndarray, c: np.ndarray, q: np.ndarray, u: np.ndarray,
              derivatives: bool = True):
        """(s (n,), ∂s/∂c (n, nv), ∂s/∂u (n, m)) at the samples (derivatives: None if not asked)."""

    def describe(self) -> dict:
        """What a report says of the constraint itself."""
        return {"kind": self.kind, "name": self.name, "unit": self.unit,
                "required": self.required}


class Clearance(Constraint):
    """s = d(p(q)) − ρ [m]: a robot disc's clearance from one obstacle."""

    kind, unit, scale = "clearance", "m", 1.0

    def __init__(self, system: System, obstacle: Obstacle, disc: ClearanceFrame, margin: float):
        self.obstacle, self.disc = obstacle, disc
        self.fid = frame_id(system, disc.frame)
        self.required = float(margin)
        self.name = f"{disc.label} / {obstacle}"

    def slack(self, system, t, c, q, u, derivatives=True):
        P, Jp = frame_points(system, q, self.fid, self.disc.offset, derivatives)
        s = self.obstacle.signed_distance(P) - self.disc.radius
        if not derivatives:
            return s, None, None
        s_c = np.einsum("nj,njv->nv", self.obstacle.gradient(P), Jp)
        return s, s_c, np.zeros((len(t), system.m))

    def describe(self) -> dict:
        return {**super().describe(), "obstacle": self.obstacle.to_dict(),
                "frame": self.disc.frame, "radius": self.disc.radius,
                "offset": list(self.disc.offset)}


class JointLimitSide(Constraint):
    """s = upper − c_j (side "upper") or c_j − lower ("lower") [rad or m]: the slack of one
    side of a URDF joint limit (:class:`~dcji_pin.robot.limits.LimitSide`).

    Args:
        limit_side: the side, from :meth:`JointLimit.sides
            <dcji_pin.robot.limits.JointLimit.sides>` (its bound, coordinate and index c_j).
        margin: the slack required [rad or m].
    """

    kind, scale = "joint_limit", 1.0

    def __init__(self, limit_side: LimitSide, margin: float):
        self.limit_side = limit_side
        self.coordinate, self.side = limit_side.coordinate, limit_side.side
        self.limit, self.unit = limit_side.bound, limit_side.unit
        self.index, self.sign = limit_side.index, limit_side.sign
        self.required = float(margin)
        self.name = f"{self.coordinate} {self.side} limit {self.limit:.6g} {self.unit}"

    def slack(self, system, t, c, q, u, derivatives=True):
        s = self.limit_side.slack(c[:, self.index])
        if not derivatives:
            return s, None, None
        s_c = np.zeros((len(t), system.nv))
        s_c[:, self.index] = self.sign
        return s, s_c, np.zeros((len(t), system.m))

    def describe(self) -> dict:
        return {**super().describe(), "joint": self.coordinate, "side": self.side,
                "limit": self.limit}


class InputBound(Constraint):
    """s = u_max,i − |u_i(t)| [the input's unit]."""

    kind = "input_bound"

    def __init__(self, system: System, index: int, u_max: float, margin: float):
        self.index, self.u_max = index, float(u_max)
        self.label = system.input_labels[index]
        self.unit = _input_unit(system, index)
        self.scale = self.u_max
        self.required = float(margin) * self.u_max
        self.name = f"|{self.label}| <= {self.u_max:g}"

    def slack(self, system, t, c, q, u, derivatives=True):
        ui = u[:, self.index]
        s = self.u_max - np.abs(ui)
        if not derivatives:
            return s, None, None
        s_u = np.zeros((len(t), system.m))
        s_u[:, self.index] = -np.sign(ui)
        return s, np.zeros((len(t), system.nv)), s_u

    def describe(self) -> dict:
        return {**super().describe(), "input": self.label, "u_max": self.u_max}


def _input_unit(system: System, index: int) -> str:
    """The unit of input i: m/s (a prismatic joint, a frame's vx, vy, vz) or rad/s."""
    spec = system.inputs[index]
    if spec.object is not None:  # a row written in Python: its own units
        return str(getattr(spec.rows, "unit", "input units"))
    if spec.joint is not None:
        robot = system.robot
        kind = robot.model.joints[robot.joint_id(spec.joint)].shortname()
        return "m/s" if kind.startswith("JointModelP") else "rad/s"
    return "m/s" if spec.component in ("vx", "vy", "vz") else "rad/s"


def build(problem) -> list[Constraint]:
    """The constraints of a problem (empty when it has none): one per obstacle and clearance
    frame, per side of each URDF joint limit (when ``joint_limits``), per bounded input, per
    actuator with an effort bound (when ``effort_limits``)."""
    system = problem.system
    out: list[Constraint] = []
    for obstacle in problem.obstacles:
        for disc in problem.clearance_frames:
            out.append(Clearance(system, obstacle, disc, problem.margin))
    if problem.joint_limits:
        for lim in joint_limits(system.robot).values():
            out.extend(JointLimitSide(side, problem.margin) for side in lim.sides())
    if problem.u_max is not None:
        for i, bound in enumerate(problem.u_max):
            if np.isfinite(bound):
                out.append(InputBound(system, i, bound, problem.margin))
    out.extend(effort_constraints(problem))
    return out


class EffortBound(Constraint):
    """s = τ_max,i − |τ_i(t)| [N or N·m]: actuator i within its effort limit.

    Args:
        system: the system.
        basis: the problem's control basis (for u̇ where only u is given).
        index: the actuator's index.
        limit: τ_max,i > 0.
        margin: the required slack, as a fraction of τ_max,i.
    """

    kind = "effort"
    uses_rates = True

    def __init__(self, system, basis, index: int, limit: float, margin: float):
        act = actuators_of(system)
        self.basis, self.index, self.limit = basis, int(index), float(limit)
        self.label = act.names[index]
        self.unit = act.units[index]
        self.scale = self.limit
        self.required = float(margin) * self.limit
        self.name = f"|tau_{self.label}| <= {self.limit:g} {self.unit}"

    def _rates(self, t: np.ndarray, u: np.ndarray) -> np.ndarray:
        """u̇ at samples where only u = f(t) Λᵀ is given: Λ from the samples (exact when they
        number at least k and f(t) has full column rank), then Ṗ(t) λ."""
        f = self.basis.functions(t)
        if len(t) < self.basis.k or np.linalg.matrix_rank(f) < self.basis.k:
            raise ProblemError("effort_limits", len(t), f"the torques need u' = dP/dt lam, "
                                                        f"at least {self.basis.k} samples")
        Lam_T = np.linalg.lstsq(f, u, rcond=None)[0]  # (k, m)
        return self.basis.rates(t) @ Lam_T

    def slack(self, system, t, c, q, u, derivatives=True):
        s, s_c, s_u, _ = self.slack_rates(system, t, c, q, u, self._rates(t, u), derivatives)
        return s, s_c, s_u

    def slack_rates(self, system, t, c, q, u, udot, derivatives=True):
        """(s, ∂s/∂c, ∂s/∂u, ∂s/∂u̇) at the samples (derivatives: None if not asked)."""
        i = self.index
        if not derivatives:
            dyn = ReducedDynamics(system)
            tau = dyn.along(np.asarray(t), np.asarray(q), u, udot).tau[:, i]
            return self.limit - np.abs(tau), None, None, None
        tau, tau_c, tau_u, tau_ud = torques_and_derivatives(system, q, u, udot)
        sign = -np.sign(tau[:, i])[:, None]
        return (self.limit - np.abs(tau[:, i]), sign * tau_c[:, i], sign * tau_u[:, i],
                sign * tau_ud[:, i])

    def describe(self) -> dict:
        return {**super().describe(), "actuator": self.label, "effort_max": self.limit}


def effort_constraints(problem) -> list[EffortBound]:
    """One :class:`EffortBound` per actuator with a finite bound (none without
    ``effort_limits``)."""
    if not getattr(problem, "effort_limits", False):
        return []
    return [EffortBound(problem.system, problem.basis, i, b, problem.margin)
            for i, b in enumerate(problem.effort_max) if np.isfinite(b)]


@dataclass
class Penalty(RunningCost):
    """ℓ(t) = φ((factor · σ − s(t)) / scale): the running cost of one constraint.

    Attributes:
        constraint: the :class:`Constraint`.
        factor: the multiple of its required slack σ the penalty asks for. The default,
            2, is the constraint stage's (:func:`dcji_pin.planning.state_constraints.enforce` drives
            the penalties for twice the margin it checks); a penalty used as a soft term
            (the optimiser's ``keep``, weighed against a cost) then settles inside the
            doubled margin instead of at the constraint itself: the differential drive
            parking between two circles with ``--optimize energy`` keeps 0.015 m of
            clearance with 2 and violates it by 0.004 m with 1.
    """

    constraint: Constraint
    factor: float = 2.0

    @property
    def name(self) -> str:  # RunningCost's name
        return self.constraint.name

    @property
    def uses_rates(self) -> bool:
        """Whether the constraint depends on u̇ too (an effort bound)."""
        return bool(getattr(self.constraint, "uses_rates", False))

    def rate_terms(self, system, t, c, q, u, udot):
        """(ℓ, ∂ℓ/∂c, ∂ℓ/∂u, ∂ℓ/∂u̇) at the nodes of a constraint of u̇ too."""
        con = self.constraint
        s, s_c, s_u, s_ud = con.slack_rates(system, t, c, q, u, udot)
        g = (self.factor * con.required - s) / con.scale
        value, slope = phi(g)
        d = -slope / con.scale
        return value, d[:, None] * s_c, d[:, None] * s_u, d[:, None] * s_ud

    def terms(self, system, t, c, q, u):
        """(ℓ (N+1,), ∂ℓ/∂c (N+1, nv), ∂ℓ/∂u (N+1, m)) at the nodes."""
        con = self.constraint
        s, s_c, s_u = con.slack(system, t, c, q, u)
        g = (self.factor * con.required - s) / con.scale
        value, slope = phi(g)
        d = -slope / con.scale
        return value, d[:, None] * s_c, d[:, None] * s_u
