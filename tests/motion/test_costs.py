"""Running costs: ℓ's partial derivatives, the exact gradient of the discrete C, the energy."""

import types

import numpy as np
import pinocchio as pin
import pytest

import dcji_pin
from dcji_pin.errors import ProblemError
from dcji_pin.motion import costs as fn
from dcji_pin.motion.basis import TrigBasis
from dcji_pin.motion.rollout import Rollout
from dcji_pin.studies.reference.trident_snake import M_printed, paper_q_from_model
from dcji_pin.studies.sweep.tasks import energy as sweep_energy

MODELS = ["trident_snake_body", "trident_snake_joint", "diff_drive"]


def _printed(system):
    robot = system.robot
    return system.with_inertia(lambda q: M_printed(paper_q_from_model(robot, q)))


@pytest.fixture(scope="module", params=[*MODELS, "trident_snake_body+printed M"])
def rollout(request):
    name, _, variant = request.param.partition("+")
    system = dcji_pin.load(name)
    if variant:
        system = _printed(system)
    return Rollout(system, TrigBasis(2.0, system.m, 2), system.c0(), steps=40)


def _lam(rollout, seed=3):
    return 0.3 * np.random.default_rng(seed).normal(size=rollout.s)


def _x_cost(system):
    """ℓ = x² + t u₀² + sin(c_last) (a user cost touching t, c and u)."""
    ix = system.robot.coordinate_index("x")

    def ell(t, c, q, u):
        return c[ix] ** 2 + t * u[0] ** 2 + np.sin(c[-1])

    def l_c(t, c, q, u):
        g = np.zeros_like(c)
        g[ix] += 2 * c[ix]
        g[-1] += np.cos(c[-1])
        return g

    def l_u(t, c, q, u):
        g = np.zeros_like(u)
        g[0] = 2 * t * u[0]
        return g

    return fn.PythonCost("x", ell, l_c, l_u)


def test_energy_partials_against_central_differences(rollout):
    """∂ℓ/∂c (through q(c), G, M) and ∂ℓ/∂u of the energy at random nodes, by differences."""
    system = rollout.system
    robot = system.robot
    rng = np.random.default_rng(7)
    n = 5
    c = 0.4 * rng.normal(size=(n, system.nv))
    u = rng.normal(size=(n, system.m))
    t = np.linspace(0, 1, n)
    energy = fn.Energy()

    def ell(c_, u_):
        q_ = np.array([robot.q_from_coordinates(ci) for ci in c_])
        return energy.terms(system, t, c_, q_, u_)[0]

    q = np.array([robot.q_from_coordinates(ci) for ci in c])
    l0, l_c, l_u = energy.terms(system, t, c, q, u)
    # ℓ = uᵀ F u with F from the system's public F(q)
    np.testing.assert_allclose(l0, [ui @ system.F(qi) @ ui for ui, qi in zip(u, q, strict=True)],
                               rtol=1e-12)
    h = 1e-6
    for k in range(system.nv):
        e = np.zeros(system.nv)
        e[k] = h
        fd = (ell(c + e, u) - ell(c - e, u)) / (2 * h)
        np.testing.assert_allclose(l_c[:, k], fd, rtol=1e-6, atol=1e-8 * np.abs(l0).max())
    for j in range(system.m):
        e = np.zeros(system.m)
        e[j] = h
        fd = (ell(c, u + e) - ell(c, u - e)) / (2 * h)
        np.testing.assert_allclose(l_u[:, j], fd, rtol=1e-7, atol=1e-9 * np.abs(l0).max())


def test_energy_is_the_quadratic_form_of_R(rollout):
    lam = _lam(rollout)
    cv = fn.evaluate(rollout, lam, [fn.Energy()], gradient=False, metric=True)
    R = rollout.evaluate(lam).R
    assert cv.values[0] == pytest.approx(lam @ R @ lam, rel=1e-12)
    assert cv.names == ("energy",)
    result = types.SimpleNamespace(problem=types.SimpleNamespace(
        system=rollout.system, basis=rollout.basis, c0=rollout.c0), steps=rollout.steps, lam=lam)
    assert cv.values[0] == pytest.approx(sweep_energy(result), rel=1e-12)


def test_gradient_is_the_exact_derivative_of_the_discrete_cost(rollout):
    lam = _lam(rollout, 5)
    costs = [fn.Energy(), _x_cost(rollout.system)]
    cv = fn.evaluate(rollout, lam, costs)
    assert cv.gradient.shape == (2, rollout.s)
    h = 1e-6

    def value(x):
        return fn.evaluate(rollout, x, costs, gradient=False).values

    fd = np.column_stack([(value(lam + h * e) - value(lam - h * e)) / (2 * h)
                          for e in np.eye(rollout.s)])
    for i in range(2):
        assert np.abs(fd[i] - cv.gradient[i]).max() <= 1e-6 * np.abs(cv.gradient[i]).max()
    # the same rollout gives K and J as the plain one
    E = rollout.evaluate(lam, metric=False)
    np.testing.assert_array_equal(cv.endogenous.J, E.J)


def test_node_sensitivities_are_the_derivatives_of_the_nodes(rollout):
    lam = _lam(rollout, 9)
    E = rollout.evaluate(lam, metric=False, trajectory=True, sensitivities=True)
    assert E.Xi.shape == (rollout.steps + 1, rollout.system.nv, rollout.s)
    np.testing.assert_array_equal(E.Xi[0], 0.0)
    h = 1e-6
    for j in (0, rollout.s // 2, rollout.s - 1):
        e = np.zeros(rollout.s)
        e[j] = h
        cp = rollout.evaluate(lam + e, jacobian=False, metric=False, trajectory=True).trajectory.c
        cm = rollout.evaluate(lam - e, jacobian=False, metric=False, trajectory=True).trajectory.c
        fd = (cp - cm) / (2 * h)
        assert np.abs(fd - E.Xi[:, :, j]).max() <= 1e-7 * max(np.abs(fd).max(), 1e-3)
    # J = C(T) Ξ_N, unchanged by the option
    J = rollout.system.output_jacobian(rollout.system.robot.q_from_coordinates(E.c_T)) @ E.Xi[-1]
    np.testing.assert_allclose(J, E.J, atol=1e-12 * np.abs(E.J).max())
    np.testing.assert_array_equal(rollout.evaluate(lam, metric=False).J, E.J)


def test_energy_converges_to_an_independent_integral():
    """E on a fine grid equals ∫ uᵀ Gᵀ M G u dt of an independent accurate motion
    (DOP853, G of tests/independent.py, M by CRBA on the Pinocchio model directly)."""
    import independent
    from scipy.integrate import solve_ivp

    for name in MODELS:
        system = dcji_pin.load(name)
        basis = TrigBasis(2.0, system.m, 2)
        problem = types.SimpleNamespace(system=system, basis=basis, c0=system.c0())
        lam = 0.3 * np.random.default_rng(2).normal(size=basis.s)
        G = independent.input_matrix(system)
        model, data = system.robot.model, system.robot.model.createData()

        def rhs(t, z, G=G, model=model, data=data, system=system, basis=basis, lam=lam):
            c = z[:-1]
            v = G(c) @ basis.u(lam, t)
            M = pin.crba(model, data, system.robot.q_from_coordinates(c))
            M = np.triu(M) + np.triu(M, 1).T
            return np.r_[v, v @ M @ v]

        sol = solve_ivp(rhs, (0, 2.0), np.r_[problem.c0, 0.0], method="DOP853",
                        rtol=1e-12, atol=1e-13)
        E_ref = sol.y[-1, -1]
        E_grid = fn.evaluate(Rollout(system, basis, system.c0(), 400), lam, [fn.Energy()],
                             gradient=False).values[0]
        assert E_grid == pytest.approx(E_ref, rel=1e-7), name


def test_python_cost_quadrature_and_errors():
    system = dcji_pin.load("diff_drive")
    r = Rollout(system, TrigBasis(2.0, system.m, 2), system.c0(), steps=40)
    lam = _lam(r)
    E = r.evaluate(lam, metric=False, trajectory=True)
    u0 = E.trajectory.u[:, 0]
    t = E.trajectory.t
    # ℓ = u₀² alone (no configuration): Simpson of the controls on the nodes
    cost = fn.PythonCost("u0", lambda t, c, q, u: u[0] ** 2, None, lambda t, c, q, u: [2 * u[0], 0])
    w = np.full(41, 0.05)
    w[1:-1:2], w[2:-1:2], w[0], w[-1] = 4 * 0.05 / 3, 2 * 0.05 / 3, 0.05 / 3, 0.05 / 3
    assert fn.evaluate(r, lam, [cost], gradient=False).values[0] == pytest.approx(
        w @ u0 ** 2, rel=1e-13)
    assert t[-1] == 2.0
    bad = fn.PythonCost("bad", lambda t, c, q, u: np.nan)
    with pytest.raises(ProblemError):
        fn.evaluate(r, lam, [bad])
    with pytest.raises(ProblemError):
        fn.values_of(r, r.evaluate(lam), [cost])


def test_a_cost_is_recorded_by_name_and_read_back():
    """objective_to_json / objective_from_json: names pass through, Energy comes back as
    Energy, a user's cost as a SavedCost that names it and refuses to be evaluated."""
    Energy, PythonCost, SavedCost = fn.Energy, fn.PythonCost, fn.SavedCost
    objective_to_json, objective_from_json = fn.objective_to_json, fn.objective_from_json
    assert objective_to_json(None) is None and objective_to_json("energy") == "energy"
    assert objective_from_json("energy") == "energy" and objective_from_json(None) is None
    assert isinstance(objective_from_json(objective_to_json(Energy())), Energy)
    user = PythonCost("effort", l=lambda t, c, q, u: float(u @ u))
    record = objective_to_json(user)
    assert record == {"name": "effort", "class": "dcji_pin.motion.costs.PythonCost"}
    saved = objective_from_json(record)
    assert saved == SavedCost("effort", "dcji_pin.motion.costs.PythonCost")
    assert objective_to_json(saved) == record                  # the round trip is stable
    with pytest.raises(ProblemError, match="by name only"):
        saved.terms(None, np.zeros(2), np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 2)))
    with pytest.raises(ProblemError, match="optimize"):
        objective_from_json({"name": 3})


def test_energy_from_the_rollouts_nodes_equals_its_own_evaluation(rollout):
    """The energy's terms from the stages the rollout already formed at its nodes
    (Endogenous.nodes: q, v, G, ∂(G u)/∂q, M) equal those it forms itself from (t, c, q, u),
    with and without the metric's M; so do a user's cost's (the default node_terms)."""
    system = rollout.system
    lam = _lam(rollout)
    energy = fn.Energy()
    for metric in (True, False):
        E = rollout.evaluate(lam, metric=metric, trajectory=True, sensitivities=True)
        assert E.nodes is not None and (E.nodes.M is not None) == metric
        traj = E.trajectory
        q = np.array([system.robot.q_from_coordinates(c) for c in traj.c])
        np.testing.assert_array_equal(E.nodes.q, q)
        own = energy.terms(system, traj.t, traj.c, q, traj.u)
        from_nodes = energy.node_terms(system, traj.t, traj.c, traj.u, E.nodes)
        for a, b in zip(own, from_nodes, strict=True):
            np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-12 * np.abs(a).max())
    cost = _x_cost(system)
    for a, b in zip(cost.terms(system, traj.t, traj.c, q, traj.u),
                    cost.node_terms(system, traj.t, traj.c, traj.u, E.nodes), strict=True):
        np.testing.assert_array_equal(a, b)
    K_only = rollout.evaluate(lam, jacobian=False, metric=False, trajectory=True)
    assert K_only.nodes.dGu is None             # no J: the energy forms ∂(G u)/∂q itself
    for a, b in zip(own, energy.node_terms(system, traj.t, traj.c, traj.u, K_only.nodes),
                    strict=True):
        np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-12 * np.abs(a).max())
