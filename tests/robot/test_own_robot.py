"""A robot that is not shipped, brought as a new user would: a tractor with one trailer.

The test writes its own URDF (a ``world`` link and a ``planar`` root joint, a revolute
hitch with limits) and model file (two axles that must not slide sideways, inputs = the
tractor's forward speed and yaw rate, named; a ``coordinates`` output with the hitch) into
tmp_path, plans, and checks the returned controls u(t) = P(t)λ by its own integration of the
closed form (scipy DOP853, tight tolerances), written here from the geometry alone:

    tractor (rear axle at (x, y), heading θ):  ẋ = v cos θ,  ẏ = v sin θ,  θ̇ = ω
    hitch point p_h = (x, y) − d (cos θ, sin θ); trailer axle p_t = p_h − L_t (cos ψ, sin ψ),
    ψ = θ + β (β the hitch angle). The trailer axle does not slide sideways,
    n_ψ · ṗ_t = 0 with n_ψ = (−sin ψ, cos ψ), which gives
    β̇ = −(v sin β + d ω cos β) / L_t − ω.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from toml_writer import write_model

import dcji_pin
from dcji_pin.errors import FrameNotFound, InputCountError, JointNotFound, ModelFileError
from dcji_pin.motion.limit_violations import limit_violations
from dcji_pin.planning.planner import Problem, plan

D, LT = 0.1, 0.4  # hitch behind the tractor's rear axle [m]; hitch to trailer axle [m]

URDF = f"""<?xml version="1.0"?>
<robot name="tractor_trailer">
  <link name="world"/>
  <joint name="base_joint" type="planar">
    <parent link="world"/><child link="base_link"/><origin xyz="0 0 0.05"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="base_link">
    <inertial><origin xyz="0.12 0 0.05"/><mass value="3.0"/>
      <inertia ixx="0.02" iyy="0.04" izz="0.05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.12 0 0.05"/><geometry><box size="0.35 0.2 0.08"/></geometry></visual>
  </link>
  <joint name="hitch" type="revolute">
    <parent link="base_link"/><child link="trailer"/><origin xyz="-{D} 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-1.5" upper="1.5" effort="1" velocity="1"/>
  </joint>
  <link name="trailer">
    <inertial><origin xyz="-{LT / 2} 0 0.05"/><mass value="1.5"/>
      <inertia ixx="0.01" iyy="0.03" izz="0.03" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="-{LT / 2} 0 0.05"/>
      <geometry><box size="{LT} 0.18 0.06"/></geometry></visual>
  </link>
  <joint name="trailer_axle_joint" type="fixed">
    <parent link="trailer"/><child link="trailer_axle"/><origin xyz="-{LT} 0 0"/>
  </joint>
  <link name="trailer_axle"/>
</robot>
"""


def model_data(urdf) -> dict:
    return {
        "name": "tractor_trailer",
        "robot": {"urdf": str(urdf)},
        "constraints": [{"type": "no_slip", "frame": "base_link", "axis": "y"},
                        {"type": "no_slip", "frame": "trailer_axle", "axis": "y"}],
        "inputs": [{"name": "v", "frame": "base_link", "component": "vx"},
                   {"name": "omega", "frame": "base_link", "component": "wz"}],
        "output": {"type": "coordinates", "names": ["x", "y", "theta", "hitch"]},
        "problem": {"q0": {"x": 0.0}, "goal": [1.0, 0.4, 0.0, 0.0], "T": 8.0,
                    "lam0": [0.1, 0, 0, 0, 0, 0.05, 0, 0, 0, 0]},
    }


@pytest.fixture()
def files(tmp_path):
    urdf = tmp_path / "tractor_trailer.urdf"
    urdf.write_text(URDF)
    return urdf, tmp_path


def closed_form(c, u):
    """ċ of c = (x, y, θ, β) under u = (v, ω) (module docstring)."""
    _, _, theta, beta = c
    v, w = u
    return np.array([v * np.cos(theta), v * np.sin(theta), w,
                     -(v * np.sin(beta) + D * w * np.cos(beta)) / LT - w])


def axle_points(c):
    """World (x, y) of the tractor's and the trailer's axle middles at c = (x, y, θ, β)."""
    x, y, theta, beta = c
    psi = theta + beta
    hitch = np.array([x - D * np.cos(theta), y - D * np.sin(theta)])
    return np.array([x, y]), hitch - LT * np.array([np.cos(psi), np.sin(psi)])


def test_plan_keeps_both_axles_from_sliding_by_its_own_integration(files):
    urdf, folder = files
    system = dcji_pin.load(write_model(folder, model_data(urdf)))
    assert system.robot.root_joint == "base_joint"
    assert system.robot.coordinate_names == ["x", "y", "theta", "hitch"]
    problem = Problem.from_system(system)
    result = plan(problem)
    assert result.success
    basis, lam = problem.basis, np.asarray(result.lam)

    def u_of(t):
        return (basis.functions(np.atleast_1d(t)) @ lam.reshape(system.m, -1).T)[0]

    traj = result.trajectory
    assert traj.input_labels == ["v", "omega"]
    np.testing.assert_allclose([u_of(t) for t in traj.t[::10]], traj.u[::10], atol=1e-12)
    sol = solve_ivp(lambda t, c: closed_form(c, u_of(t)), (0.0, basis.T), np.zeros(4),
                    method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    assert sol.success
    np.testing.assert_allclose(sol.y[:, -1], [1.0, 0.4, 0.0, 0.0], atol=1e-6)  # trailer straight
    np.testing.assert_allclose(traj.c, sol.sol(traj.t).T, atol=1e-5)
    # along the integrated motion, each axle's middle moves along its own heading only
    h = 1e-5
    for t in np.linspace(0.0, basis.T, 101)[1:-1]:
        c = sol.sol(t)
        (tr0, tl0), (tr1, tl1) = axle_points(sol.sol(t - h)), axle_points(sol.sol(t + h))
        for p_dot, heading in (((tr1 - tr0) / (2 * h), c[2]), ((tl1 - tl0) / (2 * h), c[2] + c[3])):
            assert abs(-np.sin(heading) * p_dot[0] + np.cos(heading) * p_dot[1]) < 1e-6
    # the hitch limit (±1.5 rad) is checked against the integrated hitch angle
    beta = sol.sol(np.linspace(0.0, basis.T, 2001))[3]
    assert bool(limit_violations(system.robot, traj)) == bool(np.max(np.abs(beta)) > 1.5)


def test_the_new_users_mistakes_say_where(files):
    urdf, folder = files
    data = model_data(urdf)
    data["constraints"][1]["frame"] = "trailor_axle"
    path = write_model(folder, data)
    with pytest.raises(FrameNotFound) as info:
        dcji_pin.load(path)
    err = info.value
    assert (err.path, err.key) == (str(path), "constraints[1].frame")
    assert "trailer_axle" in err.frames and str(path) in str(err)
    assert "[constraints[1].frame]" in str(err)

    data = model_data(urdf)
    data["problem"]["q0"] = {"hitsch": 0.1}
    with pytest.raises(JointNotFound) as info:
        dcji_pin.load(write_model(folder, data))
    assert info.value.key == "problem.q0.hitsch"
    assert info.value.joints == ["x", "y", "theta", "hitch"]

    data = model_data(urdf)
    data["constraints"][1]["radius"] = 0.05  # a key of "rolling", not of "no_slip"
    with pytest.raises(ModelFileError) as info:
        dcji_pin.load(write_model(folder, data))
    assert info.value.key == "constraints[1]"
    assert "allowed: axis, frame, type" in info.value.reason and "joint" not in info.value.reason

    data = model_data(urdf)
    del data["constraints"][1]  # the trailer's axle forgotten
    with pytest.raises(InputCountError) as info:
        dcji_pin.load(write_model(folder, data))
    assert "add 1 input(s), or add 1 independent constraint(s)" in str(info.value)
