"""G(q) of the trident snake: eq. (43) and eq. (44) against the generic System.G(q).

The generic path builds G from the model file's wheel constraints (no-slip rows from
Pinocchio frame Jacobians) and its inputs; the paper's closed forms are independent of it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import dcji_pin
from dcji_pin.studies.reference import trident_snake as ts

ROOT = Path(__file__).resolve().parents[2]
TOL = 1e-12
A_MIN = 20.0
"""Samples with |a(φ)| below this [1/m²] are rejected (eq. 44 divides by a; a(0) ≈ 361)."""


def configurations(seed: int, n: int = 20, a_min: float = 0.0) -> np.ndarray:
    """n paper configurations (n, 6), θ in ±3π, φi in ±π, with |a(φ)| ≥ a_min."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        q = np.concatenate([rng.uniform(-2.0, 2.0, 2), rng.uniform(-3 * math.pi, 3 * math.pi, 1),
                            rng.uniform(-math.pi, math.pi, 3)])
        if abs(ts.a_phi(q)) >= a_min:
            out.append(q)
    return np.array(out)


@pytest.fixture(scope="module")
def body():
    return dcji_pin.load(ROOT / "models" / "trident_snake_body.toml")


@pytest.fixture(scope="module")
def joint():
    return dcji_pin.load(ROOT / "models" / "trident_snake_joint.toml")


def test_eq43_equals_generic_G(body):
    qs = configurations(43)
    assert np.abs(qs[:, 2]).max() > 2 * math.pi
    for q in qs:
        np.testing.assert_allclose(ts.paper_G_from_system(body, q), ts.G43(q), rtol=0, atol=TOL)


def test_eq44_equals_generic_G(joint):
    qs = configurations(44, a_min=A_MIN)
    for q in qs:
        np.testing.assert_allclose(ts.paper_G_from_system(joint, q), ts.G44(q), rtol=0, atol=TOL)


def test_eq44_is_eq43_under_the_feedback_v_equals_G2_u():
    # joint angle control: q̇ = G43(q) v with φ̇ = G2(φ) v = u, i.e. G44 = G43 G2⁻¹
    for q in configurations(4344, n=10, a_min=A_MIN):
        G = ts.G43(q)
        np.testing.assert_allclose(ts.G44(q), G @ np.linalg.inv(G[3:]), rtol=0, atol=1e-11)


def test_a_vanishes_with_det_G2():
    # a(φ) = 0 is the singularity of eq. (44): it is proportional to det G2(φ)
    ratios = []
    for q in configurations(7, n=10, a_min=1.0):
        ratios.append(np.linalg.det(ts.G43(q)[3:]) / ts.a_phi(q))
    np.testing.assert_allclose(ratios, ratios[0], rtol=1e-9)


def test_model_inputs_are_the_papers(body, joint):
    assert body.input_labels == ["base_link.vx", "base_link.vy", "base_link.wz"]
    assert joint.input_labels == ["joint_1", "joint_2", "joint_3"]
    assert body.l == joint.l == 3 and body.m == joint.m == 3


def test_G_needs_the_papers_six_coordinates():
    with pytest.raises(ValueError, match=r"\(6,\)"):
        ts.G43(np.zeros(3))
    with pytest.raises(ValueError, match=r"\(6,\)"):
        ts.G44(np.zeros((6, 1)))
