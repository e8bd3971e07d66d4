"""Wheel constraints → Pfaffian rows A(q) (l × nv) from Pinocchio frame Jacobians.

Each row a(q) of A is a linear functional of the velocity v, written as a fixed combination
of components of frame velocities: a(q) v = Σ_k c_k · [J_f(q) v]_{i_k}, with J_f the 6 × nv
Jacobian of frame f in a given reference frame (LOCAL or LOCAL_WORLD_ALIGNED). The same
combination applied to the frame-velocity derivatives ∂(J_f(q) v)/∂q gives ∂(a(q) v)/∂q at
fixed v, exactly. :class:`VelocityRows` does this bookkeeping for any set of such rows; the
input matrix S(q) of :mod:`dcji_pin.robot.system` uses it too.

The rows' q-derivatives are formed, for all stages of a rollout at once, by
:class:`~dcji_pin.motion.tape.StageTape`; :mod:`dcji_pin.studies.reference.derivatives` computes the
same from Pinocchio's ``getFrameVelocityDerivatives`` for the tests.

Constraint kinds
----------------
* ``no_slip`` (frame f, local axis k): [J_f^LOCAL v]_k = 0 — a passive wheel that cannot
  slide along its axle (the trident snake's wheels; their spin is not a joint). One row.
* ``angular`` (frame f, axis k, local or world axes): [J_f v]_{3+k} = 0 with J_f in LOCAL or
  LOCAL_WORLD_ALIGNED — a component of the frame's angular velocity is zero (a ball that
  does not spin about the vertical: ω_z = 0 in world axes). One row.
* ``rolling`` (spin joint j, radius ρ): the contact point, ρ below the wheel centre along
  the world z, is at rest in the ground plane: with (v, ω) the LOCAL_WORLD_ALIGNED velocity
  of the joint frame, v_x − ρ ω_y = 0 and v_y + ρ ω_x = 0. Two rows; three on a free-flyer
  joint (a ball whose centre could leave the plane): v_z = 0 as well.

Constraints from Python
-----------------------
Rows that are not wheel frames come as a :class:`PfaffianRows` object: its ``A(q)`` (n, nv)
and ``dAv(q, v)`` = ∂(A(q) v)/∂q at fixed v (n, nv), both in the tangent space (= in the
named coordinates). ``Constraints(robot, specs, q_ref, rows=[...])`` stacks them under the
model file's rows; each is checked against central differences when registered
(:class:`~dcji_pin.errors.DerivativeMismatch` if ``dAv`` is wrong). The rollout's tape
adds them at every stage (:mod:`dcji_pin.motion.tape`).

Redundant rows (a differential drive's two lateral rows coincide) are reduced by rank: the
rank is the number of singular values σ_i > ``RANK_RTOL`` · max(σ_1, 1), and the reduced rows
are U_lᵀ A_raw (U_l: the first l left singular vectors at the same q; since A_raw v = 0 on the
motion, ∂(U_lᵀ A_raw v)/∂q = U_lᵀ ∂(A_raw v)/∂q there, so U_l need not be differentiated).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import ConstraintRankError, DerivativeMismatch, JointNotFound
from ..spec import AXES, FRAME_COMPONENTS, ConstraintSpec
from .chart import FREE_FLYER, SPHERICAL
from .model import RobotModel, check_jacobian
from .tolerances import RANK_RTOL, finite_configuration

__all__ = ["RANK_RTOL", "Constraints", "PfaffianRows", "VelocityRows", "finite_configuration"]


_RF = {"LOCAL": pin.ReferenceFrame.LOCAL,
       "LOCAL_WORLD_ALIGNED": pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
       "WORLD": pin.ReferenceFrame.WORLD}


@dataclass(frozen=True)
class Term:
    """One term c · [J_f v]_i of a velocity row."""

    frame_id: int
    ref: str
    component: int
    coef: float


class PfaffianRows:
    """Pfaffian rows A(q) v = 0 written in Python (a knife edge, a rolling sphere, ...).

    Subclass it (or give any object with these members) and pass it to
    :class:`Constraints` as ``rows=[...]``.

    Attributes:
        n: the number of rows.
        labels: a label per row (n,), for reports.

    Methods to provide:
        ``A(q)``: the rows at q (nq,), (n, nv).
        ``dAv(q, v)``: ∂(A(q) v)/∂q at fixed v (nv,), in the tangent space (nv columns: the
        derivative along each named coordinate), (n, nv).
    """

    n: int = 0
    labels: Sequence[str] = ()

    def A(self, q: np.ndarray) -> np.ndarray:  # pragma: no cover - the interface
        """A(q), (n, nv)."""
        raise NotImplementedError

    def dAv(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:  # pragma: no cover
        """∂(A(q) v)/∂q at fixed v, (n, nv)."""
        raise NotImplementedError


def check_rows(robot: RobotModel, rows, q_ref: np.ndarray) -> None:
    """Check a :class:`PfaffianRows`: shapes, and dAv against central differences of A(q)v.

    Checked at q_ref and at seeded random coordinates in [−1, 1], each with a seeded random v.

    Raises:
        DerivativeMismatch: dAv disagrees with the central differences (or a shape is wrong).
    """
    rng = np.random.default_rng(1)
    nv, n = robot.nv, int(rows.n)
    if len(rows.labels) != n:
        raise DerivativeMismatch(f"constraint rows {type(rows).__name__}: {len(rows.labels)} "
                                 f"labels for n = {n} rows;", q_ref, np.inf, 0.0)
    for q in (q_ref, robot.q_from_coordinates(rng.uniform(-1.0, 1.0, nv))):
        A = np.asarray(rows.A(q), dtype=float)
        what = f"constraint rows {', '.join(rows.labels)}"
        if A.shape != (n, nv):
            raise DerivativeMismatch(f"{what}: A(q) has shape {A.shape}, expected ({n}, {nv});",
                                     q, np.inf, 0.0)
        v = rng.normal(size=nv)
        check_jacobian(robot, lambda q_, v=v: np.asarray(rows.A(q_), dtype=float) @ v,
                       rows.dAv(q, v), q, f"{what}: d(A v)/dq")


class VelocityRows:
    """Rows of the form Σ_k c_k [J_{f_k} v]_{i_k} + e·v (their q-derivatives:
    :mod:`dcji_pin.motion.tape`).

    Args:
        nv: velocity dimension.
        rows: for each row, a list of :class:`Term` and optionally a constant row (nv,).
        python: rows written in Python, (the index of the first row, the
            :class:`PfaffianRows`); their rows in ``rows`` are placeholders ``([], None)``.
    """

    def __init__(self, nv: int, rows: list[tuple[list[Term], np.ndarray | None]],
                 python: Sequence[tuple[int, PfaffianRows]] = ()):
        self.nv = nv
        self.n = len(rows)
        keys: list[tuple[int, str]] = []
        for terms, _ in rows:
            for t in terms:
                if (t.frame_id, t.ref) not in keys:
                    keys.append((t.frame_id, t.ref))
        self.keys = keys
        self.combination = np.zeros((self.n, 6 * len(keys)))  # (n, 6K)
        self.constant = np.zeros((self.n, nv))  # (n, nv)
        for i, (terms, const) in enumerate(rows):
            for t in terms:
                k = keys.index((t.frame_id, t.ref))
                self.combination[i, 6 * k + t.component] += t.coef
            if const is not None:
                self.constant[i] = const
        self._stack = np.zeros((6 * len(keys), nv))
        self.python: list[tuple[int, PfaffianRows]] = list(python)  # (first row, rows)

    @classmethod
    def concatenate(cls, nv: int, *blocks: VelocityRows) -> VelocityRows:
        """The rows of ``blocks`` one under the other, over the union of their frame keys.

        [A_raw; S] of :mod:`dcji_pin.robot.system` is one such stack: one pass over the frames
        then gives both.
        """
        out = cls(nv, [])
        keys: list[tuple[int, str]] = []
        for b in blocks:
            keys.extend(k for k in b.keys if k not in keys)
        n = sum(b.n for b in blocks)
        out.n, out.keys = n, keys
        out.combination = np.zeros((n, 6 * len(keys)))
        out.constant = np.zeros((n, nv))
        row = 0
        for b in blocks:
            for j, key in enumerate(b.keys):
                k = keys.index(key)
                out.combination[row:row + b.n, 6 * k:6 * k + 6] += b.combination[:, 6 * j:6 * j + 6]
            out.constant[row:row + b.n] = b.constant
            out.python.extend((row + first, obj) for first, obj in b.python)
            row += b.n
        out._stack = np.zeros((6 * len(keys), nv))
        return out

    def matrix(self, model: pin.Model, data: pin.Data, q: np.ndarray | None = None) -> np.ndarray:
        """The rows at the kinematics stored in ``data`` (after computeJointJacobians). (n, nv).

        ``q`` (nq,), the configuration of ``data``, is needed when rows come from Python.
        """
        if not self.keys:
            out = self.constant.copy()
        else:
            for k, (fid, ref) in enumerate(self.keys):
                self._stack[6 * k:6 * k + 6] = pin.getFrameJacobian(model, data, fid, _RF[ref])
            out = self.combination @ self._stack + self.constant
        for first, obj in self.python:
            if q is None:
                raise ValueError("rows from Python need q")
            out[first:first + obj.n] += obj.A(q)
        return out


REFERENCE_OF_AXES = {"local": "LOCAL", "world": "LOCAL_WORLD_ALIGNED"}
"""The reference frame of a frame's velocity in its own axes or in the world's."""


def _constraint_rows(robot: RobotModel, spec: ConstraintSpec):
    if spec.type == "no_slip":
        fid = robot.frame_id(spec.frame)
        return [([Term(fid, "LOCAL", AXES.index(spec.axis), 1.0)], None)], f"no_slip({spec.frame})"
    if spec.type == "angular":
        fid = robot.frame_id(spec.frame)
        axes = spec.axes or "local"
        term = Term(fid, REFERENCE_OF_AXES[axes], 3 + AXES.index(spec.axis), 1.0)
        return [([term], None)], f"angular({spec.frame}.w{spec.axis}, {axes})"
    jid = robot.joint_id(spec.joint)
    joint = robot.model.joints[jid]
    if joint.nv != 1 and joint.shortname() not in (SPHERICAL, FREE_FLYER):
        raise JointNotFound(spec.joint, robot.joint_names,
                            "is not a 1-dof (wheel spin) joint, a spherical (ball) joint or a "
                            "free flyer")
    name = spec.joint
    fid = robot.model.getFrameId(name) if robot.model.existFrame(name) else None
    if fid is None:  # pragma: no cover - Pinocchio adds a frame per joint
        raise JointNotFound(spec.joint, robot.joint_names, "has no frame")
    rho = float(spec.radius)
    vx, vy, wx, wy = (FRAME_COMPONENTS.index(c) for c in ("vx", "vy", "wx", "wy"))
    rows = [
        ([Term(fid, "LOCAL_WORLD_ALIGNED", vx, 1.0), Term(fid, "LOCAL_WORLD_ALIGNED", wy, -rho)],
         None),
        ([Term(fid, "LOCAL_WORLD_ALIGNED", vy, 1.0), Term(fid, "LOCAL_WORLD_ALIGNED", wx, rho)],
         None),
    ]
    if joint.shortname() == FREE_FLYER:  # a free centre: the contact point at rest in 3D
        rows.append(([Term(fid, "LOCAL_WORLD_ALIGNED", FRAME_COMPONENTS.index("vz"), 1.0)],
                     None))
    return rows, f"rolling({spec.joint})"


class Constraints:
    """The Pfaffian constraints A(q) v = 0 of a robot.

    Args:
        robot: the robot.
        specs: the model file's constraints (wheel frames; a ``type = "python"`` one gives
            no rows here: :func:`dcji_pin.robot.system.load` makes its object, by
            :mod:`dcji_pin.robot.python_objects`, and passes it in ``rows``).
        q_ref: the reference configuration (nq,) of the rank (default: neutral).
        rows: constraints written in Python (:class:`PfaffianRows`), stacked under ``specs``'
            rows; each is checked against central differences here.

    Attributes:
        specs: the constraint specifications.
        python: the rows from Python.
        labels: one label per raw row.
        raw: the raw rows (l_raw × nv) as :class:`VelocityRows`.
        rank: the rank l of A at the reference configuration.
        redundant: whether l < l_raw (then every evaluation reduces by SVD).

    Raises:
        DerivativeMismatch: a :class:`PfaffianRows`' dAv disagrees with central differences.
    """

    def __init__(self, robot: RobotModel, specs: tuple[ConstraintSpec, ...] = (),
                 q_ref: np.ndarray | None = None, rows: Sequence[PfaffianRows] = ()):
        self.robot = robot
        self.specs = tuple(specs)
        self.python = tuple(rows)
        q_ref = robot.q_neutral if q_ref is None else np.asarray(q_ref, dtype=float)
        raw: list = []
        self.labels: list[str] = []
        for s in self.specs:
            if s.type == "python":
                continue
            r, label = _constraint_rows(robot, s)
            raw.extend(r)
            self.labels.extend([label] * len(r))
        firsts = []
        for obj in self.python:
            check_rows(robot, obj, q_ref)
            firsts.append(len(raw))
            raw.extend([([], None)] * int(obj.n))
            self.labels.extend(obj.labels)
        self.raw = VelocityRows(robot.nv, raw)
        self.raw.python = list(zip(firsts, self.python, strict=True))
        sigma = np.linalg.svd(self.raw_matrix(q_ref), compute_uv=False)
        self.rank = self.rank_of(sigma)
        self.redundant = self.rank < self.raw.n

    @staticmethod
    def rank_of(sigma: np.ndarray) -> int:
        """Numerical rank from singular values, with :data:`RANK_RTOL`."""
        if sigma.size == 0:
            return 0
        return int(np.sum(sigma > RANK_RTOL * max(float(sigma[0]), 1.0)))

    def raw_matrix(self, q: np.ndarray) -> np.ndarray:
        """The raw rows A_raw(q), (l_raw, nv), before rank reduction."""
        q = finite_configuration(q)
        model, data = self.robot.model, self.robot.data
        pin.computeJointJacobians(model, data, q)
        return self.raw.matrix(model, data, q)

    def reduce(self, A_raw: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """Reduce the raw rows by rank: returns (A (l, nv), W (l, l_raw) or None).

        Raises:
            ConstraintRankError: the rank at q differs from :attr:`rank`.
        """
        if not self.redundant:
            return A_raw, None
        U, sigma, _ = np.linalg.svd(A_raw, full_matrices=False)
        rank = self.rank_of(sigma)
        if rank != self.rank:
            raise ConstraintRankError(q, rank, self.rank, sigma)
        W = U[:, :rank].T
        return W @ A_raw, W

    def check_rank(self, q: np.ndarray, A_raw: np.ndarray | None = None) -> None:
        """Raise :class:`ConstraintRankError` if rank A(q) differs from :attr:`rank`."""
        A_raw = self.raw_matrix(q) if A_raw is None else A_raw
        sigma = np.linalg.svd(A_raw, compute_uv=False)
        rank = self.rank_of(sigma)
        if rank != self.rank:
            raise ConstraintRankError(q, rank, self.rank, sigma)

    def A(self, q: np.ndarray) -> np.ndarray:
        """The Pfaffian matrix A(q), (l, nv), rows reduced by rank (A(q) v = 0 on motions)."""
        q = np.asarray(q, dtype=float)
        A_raw = self.raw_matrix(q)
        if not self.redundant:
            self.check_rank(q, A_raw)
        return self.reduce(A_raw, q)[0]
