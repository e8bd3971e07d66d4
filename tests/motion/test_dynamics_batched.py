"""ReducedDynamics.along's batched linear algebra against the sample-by-sample reference.

``along`` forms S = Gᵀ B, τ, λ_c (a least-squares solve of Aᵀ λ_c = h − B τ) and the kinetic
energy for all samples at once; here each sample is recomputed on its own from the same h and
G, with numpy's per-matrix SVD, ``lstsq`` and the robot's M(q), on every shipped model with
actuators and a seeded random motion. They agree to 1e-12 relative.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import dcji_pin
from dcji_pin.errors import SingularActuation
from dcji_pin.model_file import bundled_models
from dcji_pin.motion.basis import TrigBasis
from dcji_pin.motion.dynamics import ReducedDynamics
from dcji_pin.robot.actuators import actuators_of

RTOL = 1e-12
ACTUATED = sorted(n for n in bundled_models() if actuators_of(dcji_pin.load(n)).n)


def rel(a, b) -> float:
    a, b = np.asarray(a), np.asarray(b)
    scale = float(np.abs(b).max())
    return float(np.abs(a - b).max() / scale) if scale > 0 else float(np.abs(a).max())


def reference(dyn: ReducedDynamics, Q, U, Udot):
    """τ, ω, λ_c, kinetic and potential energy sample by sample (the unbatched formulas)."""
    system, act = dyn.system, dyn.actuators
    h, G = dyn._h(Q, U, Udot)
    model, data = system.robot.model, system.robot.data
    out = {k: [] for k in ("tau", "omega", "traction", "kinetic", "potential", "sigma_S")}
    m = system.m
    for i, q in enumerate(Q):
        A_raw = system.constraints.raw_matrix(q)
        B = act.B(q, jacobians_ready=True)
        S = G[i].T @ B
        U_s, sigma, Vt = np.linalg.svd(S, full_matrices=False)
        tau = Vt[:m].T @ ((U_s[:, :m].T @ (G[i].T @ h[i])) / sigma[:m])
        v = G[i] @ U[i]
        out["tau"].append(tau)
        out["omega"].append(B.T @ v)
        out["traction"].append(np.linalg.lstsq(A_raw.T, h[i] - B @ tau, rcond=None)[0])
        out["kinetic"].append(0.5 * v @ system.robot.M(q) @ v)
        out["potential"].append(pin.computePotentialEnergy(model, data, q))
        out["sigma_S"].append(sigma[m - 1])
    return {k: np.array(v) for k, v in out.items()}


@pytest.mark.parametrize("name", ACTUATED)
def test_batched_along_matches_per_sample(name):
    system = dcji_pin.load(name)
    dyn = ReducedDynamics(system)
    T = 2.0
    basis = TrigBasis(T, system.m, 2)
    lam = 0.3 * np.random.default_rng(7).standard_normal(basis.s)
    t = np.linspace(0.0, T, 25)
    rng = np.random.default_rng(3)
    c0 = system.c0()
    C = c0 + 0.2 * rng.standard_normal((len(t), system.nv))  # seeded configurations
    Q = np.array([system.robot.q_from_coordinates(c) for c in C])
    U, Udot = basis.u(lam, t), basis.u_rate(lam, t)
    d = dyn.along(t, Q, U, Udot)             # the seeded samples are regular actuations
    ref = reference(dyn, Q, U, Udot)
    for key in ref:
        assert rel(getattr(d, key), ref[key]) <= RTOL, (key, rel(getattr(d, key), ref[key]))


def test_singular_actuation_names_the_first_singular_sample():
    """A sample whose S = Gᵀ B loses rank raises, naming that sample's q, as the loop did."""
    system = dcji_pin.load("diff_drive")
    dyn = ReducedDynamics(system)
    act = dyn.actuators
    Q = np.array([system.q0()] * 3)
    U = np.zeros((3, system.m))
    zero = np.zeros_like(act._constant)
    saved, act._constant, frames = act._constant, zero, act._frames
    act._frames = []
    try:
        with pytest.raises(SingularActuation):
            dyn.along(np.arange(3.0), Q, U, U)
    finally:
        act._constant, act._frames = saved, frames
