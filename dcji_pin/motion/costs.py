"""Running costs C(λ) = ∫₀ᵀ ℓ(t, c, q, u) dt of a rollout, with their exact gradients.

A :class:`RunningCost` gives ℓ and its partial derivatives at the step nodes of a rollout; its
value is *defined* as the composite Simpson quadrature on those nodes with the weights w_n of
the metric R (trapezoid when the step count is odd, :mod:`dcji_pin.motion.rollout`):

    C(λ) = Σ_n w_n ℓ(t_n, c_n, q(c_n), u_n),     u_n = P(t_n) λ,  c_n the RK4 node,

and its gradient is the exact derivative of that discrete definition,

    ∇C(λ) = Σ_n w_n (∂ℓ/∂c|_n Ξ_n + ∂ℓ/∂u|_n P(t_n))    (s,),

with Ξ_n = ∂c_n/∂λ (nv, s) propagated through the *same* RK4 steps as J
(:meth:`Rollout.evaluate(sensitivities=True) <dcji_pin.motion.rollout.Rollout.evaluate>`). The
derivatives in c are tangent derivatives: every joint is abelian (:mod:`dcji_pin.robot.model`).

Costs here:

* :class:`Energy`: ℓ = uᵀ F(q) u, F = Gᵀ M G (eq. 24), so C = λᵀ R(λ) λ exactly — the DCJI's
  own metric as a quadratic form; ∂ℓ/∂c = 2 vᵀ M ∂(G u)/∂c + vᵀ (∂M/∂c) v with v = G u,
  the first from :class:`~dcji_pin.motion.tape.StageTape`, the second from Pinocchio's RNEA
  derivatives (M by CRBA), or by central differences of the system's own ``inertia(q)``
  when it has one (the paper's printed M).
* :class:`PythonCost`: a user's ℓ, ∂ℓ/∂c, ∂ℓ/∂u, one node at a time.
* :class:`SavedCost`: a user's cost read back from results.json, where it is recorded by its
  name and class only (:func:`objective_to_json`): it names the cost, and evaluating it
  raises.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..errors import ProblemError
from .tape import NodeStages, StageTape

if TYPE_CHECKING:
    from ..robot.system import System
    from .rollout import Endogenous, Rollout

__all__ = ["CostValues", "Energy", "PythonCost", "RunningCost", "SavedCost", "evaluate",
           "objective_from_json", "objective_to_json", "values_of"]


class RunningCost(ABC):
    """A running cost C(λ) = ∫₀ᵀ ℓ(t, c, q, u) dt (the quadrature of the module docstring).

    Attributes:
        name: the cost's name in reports.
    """

    name: str = "cost"

    @abstractmethod
    def terms(self, system: System, t: np.ndarray, c: np.ndarray, q: np.ndarray,
              u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """ℓ and its partial derivatives at the nodes.

        Args:
            system: the system.
            t: node times (N+1,) [s].
            c: named coordinates (N+1, nv).
            q: configurations q(c) (N+1, nq).
            u: controls P(t) λ (N+1, m).

        Returns:
            (ℓ (N+1,), ∂ℓ/∂c (N+1, nv), ∂ℓ/∂u (N+1, m)).
        """

    def node_terms(self, system: System, t: np.ndarray, c: np.ndarray, u: np.ndarray,
                   nodes: NodeStages) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`terms` on a rollout's nodes, given what the rollout already formed there
        (``nodes``: q, v, G, ∂(G u)/∂q, M). By default :meth:`terms` with ``nodes.q``; a cost
        that needs more of them (:class:`Energy`) overrides it to save their evaluation."""
        return self.terms(system, t, c, nodes.q, u)


@dataclass
class CostValues:
    """Running costs at λ.

    Attributes:
        names: the costs' names (k,).
        values: C_i(λ) (k,).
        gradient: ∇C_i(λ) (k, s), or None when not asked for.
        endogenous: the rollout at λ (K, J and R as asked, the trajectory, Ξ at the nodes).
    """

    names: tuple[str, ...]
    values: np.ndarray
    gradient: np.ndarray | None
    endogenous: Endogenous


def values_of(rollout: Rollout, E: Endogenous, costs: Sequence[RunningCost]) -> CostValues:
    """The costs of an already evaluated rollout E (with ``trajectory=True``; the gradient
    also needs ``sensitivities=True``)."""
    traj = E.trajectory
    if traj is None:
        raise ProblemError("trajectory", None, "the running costs need the rollout's "
                           "trajectory (evaluate(..., trajectory=True))")
    system, basis = rollout.system, rollout.basis
    t, c, u = traj.t, traj.c, traj.u
    nodes = E.nodes
    if nodes is None:
        robot = system.robot
        q = np.array([robot.q_from_coordinates(cn) for cn in c])  # (N+1, nq)
    w = rollout._w  # (N+1,) the metric's quadrature weights
    f = rollout._f_node  # (N+1, k) basis functions at the nodes
    n_cost, s = len(costs), basis.s
    values = np.empty(n_cost)
    grad = np.empty((n_cost, s)) if E.Xi is not None else None
    for i, cost in enumerate(costs):
        if nodes is None:
            ell, l_c, l_u = cost.terms(system, t, c, q, u)
        else:
            ell, l_c, l_u = cost.node_terms(system, t, c, u, nodes)
        values[i] = float(w @ ell)
        if grad is not None:
            wc = w[:, None] * l_c  # (N+1, nv)
            g = np.einsum("na,nas->s", wc, E.Xi)
            g += ((w[:, None] * l_u).T @ f).reshape(s)  # Σ w ∂ℓ/∂u P: λ laid out (m, k)
            grad[i] = g
    return CostValues(tuple(cost.name for cost in costs), values, grad, E)


def evaluate(rollout: Rollout, lam: np.ndarray, costs: Sequence[RunningCost],
             gradient: bool = True, metric: bool = False) -> CostValues:
    """C_i(λ) (k,) and, with ``gradient``, ∇C_i(λ) (k, s) from one rollout at λ (s,).

    The rollout also gives K(λ), and with ``gradient`` J(λ) (and R(λ) with ``metric``), in
    :attr:`CostValues.endogenous`.

    Raises:
        ProblemError: λ has the wrong shape; SingularInputError: as the rollout.
    """
    E = rollout.evaluate(lam, jacobian=gradient, metric=metric, trajectory=True,
                         sensitivities=gradient)
    if E.trajectory is None:  # the motion diverged
        k = len(costs)
        return CostValues(tuple(c.name for c in costs), np.full(k, np.nan),
                          np.full((k, rollout.s), np.nan) if gradient else None, E)
    return values_of(rollout, E, costs)


class Energy(RunningCost):
    """E(λ) = ∫₀ᵀ uᵀ F(q) u dt = λᵀ R(λ) λ [J·s for SI inputs]: twice the kinetic energy.

    ℓ = vᵀ M(q) v with v = G(q) u (nv,); ∂ℓ/∂u = 2 F u, ∂ℓ/∂c = 2 vᵀ M ∂(G u)/∂c +
    vᵀ (∂M/∂c) v. M is the system's: CRBA, whose vᵀ (∂M/∂c_k) v is row vᵀ of
    ∂(M(q) a)/∂q at a = v by ``pin.computeRNEADerivatives`` (zero velocity, zero gravity, on a
    copy of the model); or the system's ``inertia(q)``, differentiated by central differences
    (step ``fd_step`` in c), the only derivative a bare function gives.
    """

    name = "energy"

    def __init__(self, fd_step: float = 1e-6):
        self.fd_step = float(fd_step)
        self._rnea: dict[int, tuple] = {}
        self._tapes: dict[tuple[int, int], tuple] = {}

    def _rnea_model(self, system: System):
        key = id(system.robot.model)
        if key not in self._rnea:
            model = pin.Model(system.robot.model)
            model.gravity.setZero()
            self._rnea[key] = (system.robot.model, model, model.createData())
        return self._rnea[key][1:]

    def terms(self, system, t, c, q, u):
        n = len(t)
        key = (id(system), n)
        if key not in self._tapes:
            self._tapes[key] = (system, StageTape(system, n))  # keeps system alive with its id
        tape = self._tapes[key][1]
        tape.reset()
        for qn, un in zip(q, u, strict=True):
            tape.velocity(qn, un)
        _, G, D = tape.finish(derivatives=True)  # (n, nv, m), ∂(G u)/∂q (n, nv, nv)
        return self._terms(system, c, NodeStages(np.asarray(q), tape.v.copy(), G, D, None))

    def node_terms(self, system, t, c, u, nodes):
        if nodes.dGu is None:  # a rollout without J: its stages lack ∂(G u)/∂q
            return self.terms(system, t, c, nodes.q, u)
        return self._terms(system, c, nodes)

    def _terms(self, system, c, nodes: NodeStages):
        """ℓ, ∂ℓ/∂c, ∂ℓ/∂u from the nodes' q, v = G u, G, ∂(G u)/∂q (and M when given)."""
        q, V, G, D = nodes.q, nodes.v, nodes.G, nodes.dGu
        n, nv = len(q), system.nv
        M = nodes.M if nodes.M is not None else system.M_batch(q)  # (n, nv, nv)
        Mv = np.einsum("nij,nj->ni", M, V)
        ell = np.einsum("ni,ni->n", V, Mv)
        l_u = 2.0 * np.einsum("nia,ni->na", G, Mv)
        l_c = 2.0 * np.einsum("ni,nik->nk", Mv, D)
        dM = np.empty((n, nv))  # vᵀ (∂M/∂c_k) v
        if system.inertia is None:
            model, data = self._rnea_model(system)
            zero = np.zeros(nv)
            for i in range(n):
                pin.computeRNEADerivatives(model, data, q[i], zero, V[i])
                dM[i] = V[i] @ data.dtau_dq
        else:
            robot, hstep = system.robot, self.fd_step
            for i in range(n):
                for k in range(nv):
                    e = np.zeros(nv)
                    e[k] = hstep
                    Mp = np.asarray(system.inertia(robot.q_from_coordinates(c[i] + e)))
                    Mm = np.asarray(system.inertia(robot.q_from_coordinates(c[i] - e)))
                    dM[i, k] = V[i] @ ((Mp - Mm) @ V[i]) / (2.0 * hstep)
        return ell, l_c + dM, l_u


class PythonCost(RunningCost):
    """A running cost written in Python, one node at a time.

    Args:
        name: its name in reports.
        l: ℓ(t [s], c (nv,), q (nq,), u (m,)) -> float.
        l_c: ∂ℓ/∂c (t, c, q, u) -> (nv,) (derivatives in the named coordinates), or None
            when ℓ does not depend on the configuration.
        l_u: ∂ℓ/∂u (t, c, q, u) -> (m,), or None when ℓ does not depend on the controls.

    The gradient of C is only as right as l_c and l_u: check them against finite differences
    (``tests/motion/test_costs.py`` shows how).
    """

    def __init__(self, name: str, l: Callable, l_c: Callable | None = None,  # noqa: E741
                 l_u: Callable | None = None):
        self.name = str(name)
        self._l, self._l_c, self._l_u = l, l_c, l_u

    def terms(self, system, t, c, q, u):
        n = len(t)
        ell = np.array([float(self._l(t[i], c[i], q[i], u[i])) for i in range(n)])
        l_c = np.zeros((n, c.shape[1]))
        l_u = np.zeros((n, u.shape[1]))
        for i in range(n):
            if self._l_c is not None:
                l_c[i] = self._l_c(t[i], c[i], q[i], u[i])
            if self._l_u is not None:
                l_u[i] = self._l_u(t[i], c[i], q[i], u[i])
        if not (np.all(np.isfinite(ell)) and np.all(np.isfinite(l_c))
                and np.all(np.isfinite(l_u))):
            raise ProblemError(self.name, None, "the cost or its derivatives are not finite")
        return ell, l_c, l_u


class SavedCost(RunningCost):
    """A user's running cost known by its record only (results.json keeps a cost's name and
    class, not its code): it says which cost a saved plan lowered; it cannot be evaluated.

    Attributes:
        name: the cost's name.
        kind: its class's qualified name (``module.Class``).
    """

    def __init__(self, name: str, kind: str):
        self.name, self.kind = str(name), str(kind)

    def __repr__(self) -> str:
        return f"SavedCost(name={self.name!r}, kind={self.kind!r})"

    def __eq__(self, other) -> bool:
        return isinstance(other, SavedCost) and (self.name, self.kind) == (other.name,
                                                                            other.kind)

    def __hash__(self) -> int:
        return hash((self.name, self.kind))

    @property
    def reason(self) -> str:
        """Why it cannot be evaluated."""
        return (f"the running cost {self.name!r} ({self.kind}) was read back from a saved "
                f"result, which records a user's cost by name only; give the RunningCost "
                f"object itself to plan again")

    def terms(self, system, t, c, q, u):
        """Raises ProblemError: a saved cost has no ℓ."""
        raise ProblemError("optimize", self.name, self.reason)


def objective_to_json(optimize: str | RunningCost | None) -> str | dict | None:
    """``PlannerOptions.optimize`` as results.json records it: None or a built-in name as
    it is; a :class:`RunningCost` object as ``{"name": ..., "class": "module.Class"}``."""
    if optimize is None or isinstance(optimize, str):
        return optimize
    if isinstance(optimize, SavedCost):
        return {"name": optimize.name, "class": optimize.kind}
    kind = type(optimize)
    return {"name": optimize.name, "class": f"{kind.__module__}.{kind.__qualname__}"}


def objective_from_json(value) -> str | RunningCost | None:
    """The inverse of :func:`objective_to_json`: None or a name as it is; a cost record of
    :class:`Energy` as ``Energy()``, any other as a :class:`SavedCost`.

    Raises:
        ProblemError: ``value`` is none of these.
    """
    if value is None or isinstance(value, str):
        return value
    if (isinstance(value, dict) and isinstance(value.get("name"), str)
            and isinstance(value.get("class"), str)):
        if value["class"] == f"{Energy.__module__}.{Energy.__qualname__}":
            return Energy()
        return SavedCost(value["name"], value["class"])
    raise ProblemError("optimize", value, 'must be null, a name, or {"name": ..., "class": ...}')
