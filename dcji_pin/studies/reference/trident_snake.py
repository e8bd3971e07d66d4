r"""The trident snake of Ratajczak & Tchoń (2017), section 5, in closed form: test references.

The paper's generalized coordinates are q = (x, y, θ, φ1, φ2, φ3) ∈ R⁶: the body's position
[m] and heading [rad], and the three link angles [rad] (φi = 0: link i points radially
outward from vertex i). Two angles recur:

* βi = θ + αi, the direction of vertex i seen from the body centre (αi = −2π/3, 0, 2π/3);
  since the αi are spread evenly, Σ sin βi = Σ cos βi = 0 for every θ;
* γi = θ + αi + φi, the heading of link i (and of its wheel) in the world.

Contents:

* :class:`TridentSnakeParameters` — the paper's numbers (:data:`PARAMS`);
* :func:`M_printed` — the inertia matrix exactly as printed in section 5 (with m16, m25,
  which the print leaves out, filled in by the pattern of m14, m15 and m24, m26);
* :func:`M_corrected` — the inertia matrix derived from the kinetic energy of the bodies of
  ``urdf/trident_snake.urdf`` (equal to CRBA on that URDF; the tests check it);
* :data:`INERTIA_ENTRIES` — the errata table, entry by entry (``scripts/errata_table.py``
  prints it and the tests check its claims against CRBA);
* :func:`G43`, :func:`G44` — the control matrices of eq. (43) and eq. (44);
* conversions between the paper's q, q̇ and a :class:`~dcji_pin.robot.model.RobotModel`'s
  configuration q (nq,) and velocity v (nv,), through the model's named coordinates.

Derivation of :func:`M_corrected` (all bodies move in the plane; e(a) = (cos a, sin a),
e⊥(a) = (−sin a, cos a)). With p = (x, y), the bodies' positions are

* body (mass m0, inertia I0 about z): p;
* motor i (point mass mm, no inertia): p + r e(βi);
* link i (uniform rod, mass ml, length l, inertia ml l²/12 about its centre):
  p + r e(βi) + (l/2) e(γi);
* wheel i (mass mw, inertia I0w about the vertical; its spin about the axle is not a
  coordinate): p + r e(βi) + l e(γi);

with angular velocities θ̇ (body, motors) and θ̇ + φ̇i (link i, wheel i). The kinetic energy
T = ½ Σ_b (m_b |ṗ_b|² + I_b ω_b²) = ½ q̇ᵀ M(q) q̇ gives, with k = l(mw + ml/2) and
μ = mw + ml + mm,

    m11 = m22 = mc,  m12 = 0,
    m13 = −k Σ sin γi − r μ Σ sin βi,        m23 = k Σ cos γi + r μ Σ cos βi,
    m1,3+i = −k sin γi,                      m2,3+i = k cos γi,
    m33 = I0 + 3 I0w + 3 mw (r² + l²) + 2 mw r l Σ cos φi
          + ml (l² + 3 r² + r l Σ cos φi) + 3 mm r²,
    m3,3+i = I0w + mw l (l + r cos φi) + ml l (2l + 3 r cos φi) / 6,
    m3+i,3+i = I0w + mw l² + ml l² / 3,      m3+i,3+j = 0 (i ≠ j).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover - typing only
    from ...robot.model import RobotModel
    from ...robot.system import System

__all__ = [
    "G43",
    "G44",
    "INERTIA_ENTRIES",
    "PAPER_COORDINATES",
    "PARAMS",
    "InertiaEntry",
    "M_corrected",
    "M_printed",
    "TridentSnakeParameters",
    "a_phi",
    "model_q_from_paper",
    "model_v_from_paper",
    "paper_G_from_system",
    "paper_M_from_robot",
    "paper_q_from_model",
    "paper_v_from_model",
    "paper_v_indices",
]


@dataclass(frozen=True)
class TridentSnakeParameters:
    """The trident snake's parameters as given in section 5 of the paper.

    Attributes:
        r: radius of the circle circumscribed on the body triangle [m].
        l: length of each link (vertex to wheel) [m].
        m0: body mass [kg].
        mw: wheel mass [kg].
        rw: wheel radius [m].
        d: wheel width [m].
        ml: link mass [kg].
        mm: motor mass [kg] (a point mass at each vertex).
        alpha: angles αi of the vertices in the body frame [rad], (3,).
    """

    r: float = 0.12
    l: float = 0.12  # noqa: E741 - the paper's symbol
    m0: float = 0.52
    mw: float = 0.03
    rw: float = 0.02
    d: float = 0.01
    ml: float = 0.07
    mm: float = 0.055
    alpha: tuple[float, float, float] = (-2.0 * math.pi / 3.0, 0.0, 2.0 * math.pi / 3.0)

    @property
    def I0(self) -> float:
        """Body inertia about the vertical, I0 = m0 r² / 4 [kg·m²] (a uniform triangle)."""
        return self.m0 * self.r**2 / 4.0

    @property
    def I0w(self) -> float:
        """Wheel inertia about the vertical, I0w = mw (3 rw² + d²) / 12 [kg·m²]."""
        return self.mw * (3.0 * self.rw**2 + self.d**2) / 12.0

    @property
    def mc(self) -> float:
        """Total mass, mc = m0 + 3 (mw + mm + ml) [kg]."""
        return self.m0 + 3.0 * (self.mw + self.mm + self.ml)


PARAMS = TridentSnakeParameters()
"""The paper's numbers."""

PAPER_COORDINATES = ("x", "y", "theta", "joint_1", "joint_2", "joint_3")
"""Names, in the model, of the paper's coordinates (x, y, θ, φ1, φ2, φ3)."""


def _paper_q(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.shape != (6,):
        raise ValueError(f"q must be the paper's (x, y, θ, φ1, φ2, φ3), shape (6,); "
                         f"got shape {q.shape}")
    return q


def _angles(q: np.ndarray, p: TridentSnakeParameters):
    """(φ (3,), β (3,), γ (3,)) at the paper's q (6,)."""
    q = _paper_q(q)
    theta, phi = q[2], q[3:6]
    beta = theta + np.asarray(p.alpha)
    return phi, beta, beta + phi


def _symmetric(upper: np.ndarray) -> np.ndarray:
    return np.triu(upper) + np.triu(upper, 1).T


def M_printed(q: np.ndarray, p: TridentSnakeParameters = PARAMS) -> np.ndarray:
    """The inertia matrix M(q) exactly as printed in section 5 of the paper.

    m16 and m25, which the print leaves out, follow the pattern of m14, m15 and m24, m26.
    The OCR of m13 and m23 is garbled; the reading taken is the one in
    :data:`INERTIA_ENTRIES` (notes of m13, m23). Entries not printed are zero.

    Args:
        q: the paper's (x, y, θ, φ1, φ2, φ3), (6,) [m, m, rad, rad, rad, rad].
        p: the parameters.

    Returns:
        M: (6, 6), symmetric [kg, kg·m, kg·m²].
    """
    phi, beta, gamma = _angles(q, p)
    r, l, mw, ml, mm = p.r, p.l, p.mw, p.ml, p.mm  # noqa: E741
    k = l * (mw + ml / 2.0)
    M = np.zeros((6, 6))
    M[0, 0] = M[1, 1] = p.mc + 3.0 * ml + 3.0 * mm
    M[0, 2] = (-mw * l * np.sin(gamma).sum() - mw * r * np.sin(beta).sum()
               - 0.5 * ml * (2.0 * r * np.sin(beta).sum() + l * np.sin(gamma).sum()))
    M[1, 2] = (mw * l * np.cos(gamma).sum() + mw * r * np.cos(beta).sum()
               + 0.5 * ml * (2.0 * r * np.cos(beta).sum() + l * np.cos(gamma).sum())
               + mm * r * np.cos(gamma).sum())
    M[0, 3:6] = -k * np.sin(gamma)  # m14, m15 printed; m16 by their pattern
    M[1, 3:6] = k * np.cos(gamma)  # m24, m26 printed; m25 by their pattern
    M[2, 2] = (p.I0 + 3.0 * p.I0w + 3.0 * mw * (r**2 + l**2)
               + 2.0 * mw * r * l * np.cos(phi).sum()
               + ml * (l**2 + 3.0 * r**2 + l * r * np.cos(phi).sum()) + 6.0 * mm * r**2)
    M[2, 3:6] = (p.I0w + mw * l * (l + r * np.cos(phi))
                 + ml * l * (2.0 * l + 3.0 * r * np.cos(phi)) / 6.0)
    M[3, 3] = M[4, 4] = M[5, 5] = p.I0w + mw * l**2 + ml * l**2 / 3.0
    return _symmetric(M)


def M_corrected(q: np.ndarray, p: TridentSnakeParameters = PARAMS) -> np.ndarray:
    """The inertia matrix M(q) derived from the kinetic energy of the bodies (module doc).

    Args:
        q: the paper's (x, y, θ, φ1, φ2, φ3), (6,) [m, m, rad, rad, rad, rad].
        p: the parameters.

    Returns:
        M: (6, 6), symmetric positive definite [kg, kg·m, kg·m²].
    """
    phi, beta, gamma = _angles(q, p)
    r, l, mw, ml, mm = p.r, p.l, p.mw, p.ml, p.mm  # noqa: E741
    k = l * (mw + ml / 2.0)  # first moment of link + wheel about the vertex [kg·m]
    mu = mw + ml + mm  # mass carried at each vertex [kg]
    M = np.zeros((6, 6))
    M[0, 0] = M[1, 1] = p.mc
    M[0, 2] = -k * np.sin(gamma).sum() - r * mu * np.sin(beta).sum()
    M[1, 2] = k * np.cos(gamma).sum() + r * mu * np.cos(beta).sum()
    M[0, 3:6] = -k * np.sin(gamma)
    M[1, 3:6] = k * np.cos(gamma)
    M[2, 2] = (p.I0 + 3.0 * p.I0w + 3.0 * mw * (r**2 + l**2)
               + 2.0 * mw * r * l * np.cos(phi).sum()
               + ml * (l**2 + 3.0 * r**2 + r * l * np.cos(phi).sum()) + 3.0 * mm * r**2)
    M[2, 3:6] = (p.I0w + mw * l * (l + r * np.cos(phi))
                 + ml * l * (2.0 * l + 3.0 * r * np.cos(phi)) / 6.0)
    M[3, 3] = M[4, 4] = M[5, 5] = p.I0w + mw * l**2 + ml * l**2 / 3.0
    return _symmetric(M)


@dataclass(frozen=True)
class InertiaEntry:
    """One entry m_ij (i ≤ j, 1-based as in the paper) of the errata table.

    Attributes:
        i: row, 1..6.
        j: column, i..6.
        printed: the printed form, short (γi = θ + αi + φi, βi = θ + αi, Σ over i = 1..3).
        corrected: the physically right form.
        printed_agrees: the claim that the printed form equals CRBA on the URDF (checked by
            ``tests/studies/test_reference_inertia.py``).
        note: what is wrong with the print, or how it was read.
    """

    i: int
    j: int
    printed: str
    corrected: str
    printed_agrees: bool
    note: str = ""

    @property
    def name(self) -> str:
        """The entry's name, e.g. "m13"."""
        return f"m{self.i}{self.j}"


_K = "l(mw + ml/2)"
_M33 = "I0 + 3I0w + 3mw(r² + l²) + 2mw r l Σcos φi + ml(l² + 3r² + l r Σcos φi)"
_M3I = "I0w + mw l(l + r cos φ{i}) + ml l(2l + 3r cos φ{i})/6"
_MII = "I0w + mw l² + ml l²/3"

INERTIA_ENTRIES: tuple[InertiaEntry, ...] = (
    InertiaEntry(1, 1, "mc + 3ml + 3mm", "mc = m0 + 3(mw + ml + mm)", False,
                 "mc already contains the links and the motors: they are counted twice"),
    InertiaEntry(1, 2, "(not printed: 0)", "0", True),
    InertiaEntry(1, 3, "−mw l Σsin γi − mw r Σsin βi − ½ml(2r Σsin βi + l Σsin γi)",
                 f"−{_K} Σsin γi − r(mw + ml + mm) Σsin βi  (Σsin βi = 0)", True,
                 "OCR garbled (unbalanced brackets, sin(α3 + φ1) inside the r-sum, a stray line "
                 "'+ sin(α3 + φ3 + θ)))'); read like m23: sin(α3 + θ), stray line dropped. "
                 "The motor term −mm r Σsin βi is missing but vanishes identically"),
    InertiaEntry(1, 4, f"−{_K} sin γ1", f"−{_K} sin γ1", True),
    InertiaEntry(1, 5, f"−{_K} sin γ2", f"−{_K} sin γ2", True),
    InertiaEntry(1, 6, f"(not printed; pattern of m14, m15) −{_K} sin γ3", f"−{_K} sin γ3",
                 True),
    InertiaEntry(2, 2, "mc + 3ml + 3mm", "mc", False, "as m11"),
    InertiaEntry(2, 3, "mw l Σcos γi + mw r Σcos βi + ½ml(2r Σcos βi + l Σcos γi) "
                       "+ mm r Σcos γi",
                 f"{_K} Σcos γi + r(mw + ml + mm) Σcos βi  (Σcos βi = 0)", False,
                 "the motor term has the link angles γi: the motors sit at the vertices, "
                 "mm r Σcos βi = 0. OCR stray line '+ cos(α3 + φ3 + θ)))' dropped"),
    InertiaEntry(2, 4, f"{_K} cos γ1", f"{_K} cos γ1", True),
    InertiaEntry(2, 5, f"(not printed; pattern of m24, m26) {_K} cos γ2", f"{_K} cos γ2", True),
    InertiaEntry(2, 6, f"{_K} cos γ3", f"{_K} cos γ3", True),
    InertiaEntry(3, 3, f"{_M33} + 6mm r²", f"{_M33} + 3mm r²", False,
                 "three point-mass motors at distance r from the centre: 3mm r², not 6mm r²"),
    InertiaEntry(3, 4, _M3I.format(i=1), _M3I.format(i=1), True),
    InertiaEntry(3, 5, _M3I.format(i=2), _M3I.format(i=2), True),
    InertiaEntry(3, 6, _M3I.format(i=3), _M3I.format(i=3), True),
    InertiaEntry(4, 4, _MII, _MII, True),
    InertiaEntry(4, 5, "(not printed: 0)", "0", True),
    InertiaEntry(4, 6, "(not printed: 0)", "0", True),
    InertiaEntry(5, 5, _MII, _MII, True),
    InertiaEntry(5, 6, "(not printed: 0)", "0", True),
    InertiaEntry(6, 6, _MII, _MII, True),
)
"""The errata table of M(q): every entry of the upper triangle, printed vs corrected."""


def G43(q: np.ndarray, p: TridentSnakeParameters = PARAMS) -> np.ndarray:
    """Control matrix of eq. (43): inputs u = (vx, vy, ω), the body's velocity in its frame.

    Args:
        q: the paper's (x, y, θ, φ1, φ2, φ3), (6,).
        p: the parameters (l, r, α).

    Returns:
        G: (6, 3); q̇ = G(q) u with u in [m/s, m/s, rad/s].
    """
    q = _paper_q(q)
    theta, phi = q[2], q[3:6]
    alpha = np.asarray(p.alpha)
    c, s = math.cos(theta), math.sin(theta)
    G = np.zeros((6, 3))
    G[:3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    G[3:, 0] = np.sin(phi + alpha) / p.l
    G[3:, 1] = -np.cos(phi + alpha) / p.l
    G[3:, 2] = -(p.l + p.r * np.cos(phi)) / p.l
    return G


def a_phi(q: np.ndarray, p: TridentSnakeParameters = PARAMS) -> float:
    """The determinant-like a(φ) of eq. (44) [1/m²]; eq. (44) is singular where a = 0.

    Args:
        q: the paper's (x, y, θ, φ1, φ2, φ3), (6,).
        p: the parameters (l, r).
    """
    q = _paper_q(q)
    phi = q[3:6]
    L = p.l + p.r * np.cos(phi)  # (3,) [m]
    third = 2.0 * math.pi / 3.0
    return float((L[0] * math.sin(phi[2] - phi[1] + third)
                  + L[1] * math.sin(phi[0] - phi[2] + third)
                  + L[2] * math.sin(phi[1] - phi[0] + third)) / p.l**3)


def G44(q: np.ndarray, p: TridentSnakeParameters = PARAMS) -> np.ndarray:
    """Control matrix of eq. (44): inputs u = (φ̇1, φ̇2, φ̇3), the joint velocities.

    G = [−(1/a) [f; g; h]; I3] with a, f_i, g_i, h_i as printed, indices mod 3.

    Args:
        q: the paper's (x, y, θ, φ1, φ2, φ3), (6,).
        p: the parameters (l, r, α).

    Returns:
        G: (6, 3); q̇ = G(q) u with u in [rad/s].

    Raises:
        ValueError: a(φ) = 0 (the joint angle control is singular there).
    """
    q = _paper_q(q)
    theta, phi = q[2], q[3:6]
    alpha = np.asarray(p.alpha)
    a = a_phi(q, p)
    if a == 0.0:
        raise ValueError(f"eq. (44) is singular at φ = {phi.tolist()}: a(φ) = 0")
    L = p.l + p.r * np.cos(phi)  # (3,) [m]
    f, g, h = np.zeros(3), np.zeros(3), np.zeros(3)
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        f[i] = (L[k] * math.cos(phi[j] + alpha[j] + theta)
                - L[j] * math.cos(phi[k] + alpha[k] + theta)) / p.l**2
        g[i] = (L[k] * math.sin(phi[j] + alpha[j] + theta)
                - L[j] * math.sin(phi[k] + alpha[k] + theta)) / p.l**2
        h[i] = -math.sin(phi[j] - phi[k] + alpha[j] - alpha[k]) / p.l**2
    return np.vstack([-np.vstack([f, g, h]) / a, np.eye(3)])


# ---------------------------------------------------------------------- conversions
def paper_v_indices(robot: RobotModel) -> np.ndarray:
    """Velocity indices, in the model, of the paper's (x, y, θ, φ1, φ2, φ3), (6,).

    Raises:
        JointNotFound: the model lacks one of :data:`PAPER_COORDINATES`.
    """
    return np.array([robot.coordinate_index(name) for name in PAPER_COORDINATES])


def model_q_from_paper(robot: RobotModel, q_paper: np.ndarray) -> np.ndarray:
    """The model's configuration (nq,) from the paper's q (6,); other coordinates at zero.

    Goes through the named coordinates: c[index of x, y, theta, joint_i] = q_paper, then
    q = ``robot.q_from_coordinates(c)``. θ keeps its value beyond ±π (the base's RZ is not
    wrapped).
    """
    c = np.zeros(robot.nv)
    c[paper_v_indices(robot)] = _paper_q(q_paper)
    return robot.q_from_coordinates(c)


def paper_q_from_model(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """The paper's q (6,) from the model's configuration q (nq,)."""
    q = np.asarray(q, dtype=float)
    if q.shape != (robot.nq,):
        raise ValueError(f"q must have shape ({robot.nq},) (nq), got {q.shape}")
    return robot.coordinates_from_q(q)[paper_v_indices(robot)]


def model_v_from_paper(robot: RobotModel, qdot_paper: np.ndarray) -> np.ndarray:
    """The model's velocity v (nv,) from the paper's q̇ (6,); other components zero."""
    v = np.zeros(robot.nv)
    v[paper_v_indices(robot)] = _paper_q(qdot_paper)
    return v


def paper_v_from_model(robot: RobotModel, v: np.ndarray) -> np.ndarray:
    """The paper's q̇ (6,) from the model's velocity v (nv,)."""
    v = np.asarray(v, dtype=float)
    if v.shape != (robot.nv,):
        raise ValueError(f"v must have shape ({robot.nv},) (nv), got {v.shape}")
    return v[paper_v_indices(robot)]


def paper_M_from_robot(robot: RobotModel, q_paper: np.ndarray) -> np.ndarray:
    """M(q) by CRBA, in the paper's coordinates: (6, 6), rows/columns (x, y, θ, φ1, φ2, φ3)."""
    idx = paper_v_indices(robot)
    return robot.M(model_q_from_paper(robot, q_paper))[np.ix_(idx, idx)]


def paper_G_from_system(system: System, q_paper: np.ndarray) -> np.ndarray:
    """G(q) of a :class:`~dcji_pin.robot.system.System`, rows in the paper's order: (6, m)."""
    idx = paper_v_indices(system.robot)
    return system.G(model_q_from_paper(system.robot, q_paper))[idx]
