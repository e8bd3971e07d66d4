"""The singular-start message says "at rest" only at rest; thresholds are readable; the
start-at-rest rule's perturbation is scaled by the model file's ``problem.input_scale``."""

from __future__ import annotations

import numpy as np
import pytest

import dcji_pin
from dcji_pin.errors import InputCountError, ModelFileError, SingularJacobian
from dcji_pin.model_file import bundled_models
from dcji_pin.planning.planner import moving_start


def test_at_rest_the_message_says_so():
    system = dcji_pin.load("diff_drive")
    p = dcji_pin.Problem.from_system(system, lam0=np.zeros(10))
    with pytest.raises(SingularJacobian) as info:
        dcji_pin.plan(p, dcji_pin.PlannerOptions(rest_perturbation=0.0, restarts=0))
    text = str(info.value)
    assert "the robot is at rest (λ0 = 0)" in text
    assert "(singular_rtol × sigma_max, sigma_max = " in text and "e+00" not in text
    rtol = dcji_pin.PlannerOptions().singular_rtol
    assert info.value.sigma_max > 0
    assert info.value.threshold == pytest.approx(rtol * info.value.sigma_max, rel=1e-12)


def test_a_moving_singular_start_is_not_called_at_rest():
    # the differential drive driving straight ahead: both wheels at the same constant speed
    # cannot reach sideways to first order either (J has rank 2), but it is not at rest
    system = dcji_pin.load("diff_drive")
    lam0 = np.zeros(10)
    lam0[0] = lam0[5] = 1.0
    p = dcji_pin.Problem.from_system(system, goal=[0.0, 0.3, 0.0], lam0=lam0)
    try:
        dcji_pin.plan(p, dcji_pin.PlannerOptions(rest_perturbation=0.0, restarts=0,
                                                 singular_rtol=0.5))
    except SingularJacobian as exc:
        assert exc.iteration == 0
        assert "at rest" not in str(exc) and "which moves the robot" in str(exc)
    else:  # pragma: no cover - the threshold above makes J(λ0) count as singular
        pytest.fail("J(λ0) should count as singular with singular_rtol = 0.5")


def test_input_count_error_names_the_other_ways_out():
    err = InputCountError(2, 3, 4, 1)
    assert 'type = "angular"' in str(err) and "PfaffianRows" in str(err)


def test_input_scale_of_the_shipped_models_is_one():
    for name in bundled_models():
        system = dcji_pin.load(name)
        np.testing.assert_array_equal(system.input_scale, np.ones(system.m))
        p = dcji_pin.Problem.from_system(system)
        np.testing.assert_array_equal(p.lam_scale, np.ones(p.basis.s))


def _model(tmp_path, scale):
    src = bundled_models()["diff_drive"]
    urdf = (src.parent.parent / "urdf" / "diff_drive.urdf").as_posix()
    text = src.read_text().replace('urdf = "../urdf/diff_drive.urdf"', f'urdf = "{urdf}"')
    text = text.replace("[problem]\n", f"[problem]\ninput_scale = {scale}\n")
    path = tmp_path / "dd.toml"
    path.write_text(text)
    return path


def test_the_perturbations_scale_with_the_inputs(tmp_path):
    system = dcji_pin.load(_model(tmp_path, "[2.0, 0.5]"))
    np.testing.assert_array_equal(system.input_scale, [2.0, 0.5])
    p = dcji_pin.Problem.from_system(system, lam0=np.zeros(10))
    np.testing.assert_array_equal(p.lam_scale, [2.0] * 5 + [0.5] * 5)
    xi = moving_start(np.zeros(10), 1.0, 0, 1)
    np.testing.assert_array_equal(moving_start(np.zeros(10), 1.0, 0, 1, p.lam_scale),
                                  p.lam_scale * xi)
    result = dcji_pin.plan(p)     # the start-at-rest rule with the scaled perturbation
    first = next(e for e in result.events if "start-at-rest" in e)
    k = int(first.split("xi_")[1].split()[0])
    xi_k = np.random.default_rng([0, k]).standard_normal(10)
    np.testing.assert_array_equal(result.history[0].lam, 0.1 * (p.lam_scale * xi_k))
    system = dcji_pin.load(_model(tmp_path, "3.0"))
    np.testing.assert_array_equal(system.input_scale, [3.0, 3.0])
    for bad in ("0.0", "[1.0, 2.0, 3.0]"):
        with pytest.raises(ModelFileError):
            dcji_pin.load(_model(tmp_path, bad)).input_scale  # noqa: B018
