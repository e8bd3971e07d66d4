"""M(q) of the trident snake: the paper's closed forms against CRBA on the bundled URDF.

The corrected closed form must equal CRBA entry by entry; the printed form must disagree
with CRBA on exactly the entries that the errata table (INERTIA_ENTRIES) says are wrong.
"""

from __future__ import annotations

import importlib.util
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import dcji_pin
from dcji_pin.studies.reference import trident_snake as ts

ROOT = Path(__file__).resolve().parents[2]
TOL = 1e-12


def configurations(seed: int, n: int = 20) -> np.ndarray:
    """n paper configurations (x, y, θ, φ1, φ2, φ3), (n, 6); θ well beyond ±π."""
    rng = np.random.default_rng(seed)
    q = np.empty((n, 6))
    q[:, :2] = rng.uniform(-2.0, 2.0, (n, 2))
    q[:, 2] = rng.uniform(-3.0 * math.pi, 3.0 * math.pi, n)
    q[:, 3:] = rng.uniform(-math.pi, math.pi, (n, 3))
    q[0] = [0.5, 0.5, math.pi, 0.0, 0.0, 0.0]  # the paper's goal heading, on atan2's cut
    q[1, 2] = -2.5 * math.pi
    return q


@pytest.fixture(scope="module")
def robot():
    return dcji_pin.load(ROOT / "models" / "trident_snake_body.toml").robot


@pytest.fixture(scope="module")
def qs():
    return configurations(20171204)


def test_corrected_form_equals_crba(robot, qs):
    assert np.abs(qs[:, 2]).max() > 2.0 * math.pi
    for q in qs:
        M_crba = ts.paper_M_from_robot(robot, q)
        np.testing.assert_allclose(ts.M_corrected(q), M_crba, rtol=0.0, atol=TOL)


def test_crba_reordering_goes_through_named_coordinates(robot, qs):
    # the paper's coordinates are the model's x, y, theta, joint_1..3, one to one
    assert robot.coordinate_names[:6] == list(ts.PAPER_COORDINATES)
    for q in qs[:5]:
        q_model = ts.model_q_from_paper(robot, q)
        assert q_model.shape == (robot.nq,)
        np.testing.assert_allclose(ts.paper_q_from_model(robot, q_model), q, rtol=0, atol=1e-15)
        np.testing.assert_allclose(robot.M(q_model), ts.M_corrected(q), rtol=0, atol=TOL)


def test_velocity_conversion_round_trip(robot):
    qdot = np.array([0.1, -0.2, 0.3, -0.4, 0.5, -0.6])
    v = ts.model_v_from_paper(robot, qdot)
    assert v.shape == (robot.nv,)
    np.testing.assert_array_equal(ts.paper_v_from_model(robot, v), qdot)
    # the kinetic energy is the same in both: paper q̇ = model v
    q = np.array([0.2, -0.1, 4.0, 0.3, -0.2, 0.1])
    T_model = 0.5 * v @ robot.M(ts.model_q_from_paper(robot, q)) @ v
    assert T_model == pytest.approx(0.5 * qdot @ ts.M_corrected(q) @ qdot, rel=1e-12)


def test_printed_form_disagrees_exactly_where_the_errata_table_says(robot, qs):
    dev = np.zeros((6, 6))
    for q in qs:
        dev = np.maximum(dev, np.abs(ts.M_printed(q) - ts.paper_M_from_robot(robot, q)))
    measured = {(i + 1, j + 1) for i in range(6) for j in range(i, 6) if dev[i, j] > TOL}
    claimed = {(e.i, e.j) for e in ts.INERTIA_ENTRIES if not e.printed_agrees}
    assert measured == claimed
    # the disagreements are not rounding: each is a physical amount
    assert min(dev[i - 1, j - 1] for i, j in measured) > 1e-4


def test_errata_table_covers_every_entry_once():
    entries = [(e.i, e.j) for e in ts.INERTIA_ENTRIES]
    assert sorted(entries) == [(i, j) for i in range(1, 7) for j in range(i, 7)]
    assert {e.name for e in ts.INERTIA_ENTRIES if not e.printed_agrees} == {
        "m11", "m22", "m23", "m33"}


@pytest.mark.parametrize("M", [ts.M_printed, ts.M_corrected])
def test_closed_forms_are_symmetric(M, qs):
    for q in qs[:5]:
        A = M(q)
        assert A.shape == (6, 6)
        np.testing.assert_array_equal(A, A.T)
    assert np.linalg.eigvalsh(ts.M_corrected(qs[2])).min() > 0


def test_parameters_are_the_papers():
    p = ts.PARAMS
    assert p.mc == pytest.approx(0.985)
    assert p.I0 == pytest.approx(0.52 * 0.12**2 / 4)
    assert p.I0w == pytest.approx(0.03 * (3 * 0.02**2 + 0.01**2) / 12)
    np.testing.assert_allclose(p.alpha, [-2 * math.pi / 3, 0.0, 2 * math.pi / 3])


def test_urdf_carries_the_papers_numbers():
    """Each paper quantity where the README says it is in the URDF."""
    p = ts.PARAMS
    links = {link.get("name"): link for link in ET.parse(ROOT / "urdf" / "trident_snake.urdf")
             .getroot().iter("link")}

    def inertial(name):
        el = links[name].find("inertial")
        inertia = {k: float(v) for k, v in el.find("inertia").attrib.items()}
        xyz = [float(x) for x in el.find("origin").get("xyz").split()]
        return float(el.find("mass").get("value")), inertia, xyz

    mass, inertia, _ = inertial("body")
    assert mass == pytest.approx(p.m0) and inertia["izz"] == pytest.approx(p.I0)
    for i in (1, 2, 3):
        mass, inertia, _ = inertial(f"motor_{i}")
        assert mass == pytest.approx(p.mm) and inertia["izz"] == 0.0
        mass, inertia, com = inertial(f"link_{i}")
        assert mass == pytest.approx(p.ml) and com == pytest.approx([p.l / 2, 0, 0])
        assert inertia["izz"] == pytest.approx(p.ml * p.l**2 / 12)
        mass, inertia, _ = inertial(f"wheel_{i}")
        assert mass == pytest.approx(p.mw) and inertia["izz"] == pytest.approx(p.I0w)
    joints = {j.get("name"): j for j in ET.parse(ROOT / "urdf" / "trident_snake.urdf")
              .getroot().iter("joint")}
    for i, alpha in enumerate(p.alpha, start=1):
        xyz = [float(x) for x in joints[f"joint_{i}"].find("origin").get("xyz").split()]
        yaw = float(joints[f"joint_{i}"].find("origin").get("rpy").split()[2])
        assert xyz[:2] == pytest.approx([p.r * math.cos(alpha), p.r * math.sin(alpha)])
        assert yaw == pytest.approx(alpha)
        wheel = [float(x) for x in joints[f"wheel_{i}_joint"].find("origin").get("xyz").split()]
        assert wheel == pytest.approx([p.l, 0, 0])


def test_paper_q_must_have_six_entries(robot):
    with pytest.raises(ValueError, match=r"\(6,\)"):
        ts.M_corrected(np.zeros(5))
    with pytest.raises(ValueError, match="nq"):
        ts.paper_q_from_model(robot, np.zeros(robot.nq + 1))


def test_errata_script_prints_the_table_and_finds_its_claims_true(capsys):
    spec = importlib.util.spec_from_file_location("errata_table", ROOT / "scripts" /
                                                  "errata_table.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main(["--samples", "20", "--seed", "3"]) == 0
    out = capsys.readouterr().out
    rows = [line for line in out.splitlines() if line.startswith("| m")]
    assert [row.split()[1] for row in rows] == [e.name for e in ts.INERTIA_ENTRIES]
    assert sum("**no**" in row for row in rows) == 4
