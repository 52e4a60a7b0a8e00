"""Closed-form dynamics of the SCARA (report Sect. 2.2): B(q)q̈ + C(q, q̇)q̇ + F_v q̇ + g(q) = τ.

Bodies (see :class:`~scara_gym.params.ScaraParams`): link 1 (m_l1 at l1, I_l1) turns with θ1; link 2 (m_l2 at
a1 + l2 along link 2, I_l2 including the quill's spin) turns with θ1 + θ2; the tip mass m_l3 (quill, wrist, payload)
sits on the tip axis and translates with d3; the wrist inertia I_l4 turns with θ1 + θ2 − θ4.
B = B_l + K_r I_m K_r (no gear coupling), F_v = diag(k_ri² F_mi), gravity g0 along −z of the base.

With β = m_l2 a1 l2 + m_l3 a1 a2 the only configuration dependence is through θ2:

    B11 = α + 2β c2 + k_r1² I_m1    B12 = δ + β c2    B22 = δ + k_r2² I_m2    B14 = B24 = −I_l4
    B33 = m_l3 + k_r3² I_m3         B44 = I_l4 + k_r4² I_m4
    α = I_l1 + m_l1 l1² + I_l2 + m_l2 (a1² + l2²) + m_l3 (a1² + a2²) + I_l4,  δ = I_l2 + m_l2 l2² + m_l3 a2² + I_l4

and the Christoffel symbols c_ijk = ½(∂b_ij/∂q_k + ∂b_ik/∂q_j − ∂b_jk/∂q_i) give
C11 = −β s2 θ̇2, C12 = −β s2 (θ̇1 + θ̇2), C21 = β s2 θ̇1 (all others 0); g = (0, 0, −m_l3 g0, 0).

Each formula is written once over its scalar entries and evaluated on plain Python floats (the ``_list`` forms,
and the checked single-state functions) or on columns of N arms (the ``_rows`` forms the batched controllers call).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from scara_gym.params import DYNAMIC_PARAMETER_NAMES, ScaraParams, dynamic_parameters
from scara_gym.validation import floats4

N_DYNAMIC_PARAMETERS = len(DYNAMIC_PARAMETER_NAMES)


class _Constants(NamedTuple):
    alpha: float
    beta: float
    delta: float
    i4: float
    m3: float
    g0: float
    arm: tuple[float, float, float, float]
    visc: tuple[float, float, float, float]


def constants(params: ScaraParams) -> _Constants:
    """The lumped constants (α, β, δ, I_l4, m_l3, g0, k_r²I_m, k_r²F_m) of ``params`` as floats (for the laws that
    evaluate a formula on one arm's floats)."""
    return _constants(params)


def _constants(params: ScaraParams) -> _Constants:
    """The lumped constants of ``params``, computed once per instance (params are frozen)."""
    cached = params.__dict__.get("_dynamics_constants")
    if cached is not None:
        return cached
    p = params
    m1, m2, m3 = p.link1_mass, p.link2_mass, p.tip_mass
    i1, i2, i4 = p.link1_inertia[2], p.link2_izz, p.wrist_izz
    a1, a2, l1, l2 = p.a1, p.a2, p.l1, p.l2
    k = _Constants(
        alpha=i1 + m1 * l1 * l1 + i2 + m2 * (a1 * a1 + l2 * l2) + m3 * (a1 * a1 + a2 * a2) + i4,
        beta=m2 * a1 * l2 + m3 * a1 * a2,
        delta=i2 + m2 * l2 * l2 + m3 * a2 * a2 + i4,
        i4=i4, m3=m3, g0=p.gravity,
        arm=tuple(p.armature.tolist()), visc=tuple(p.viscous.tolist()),
    )
    object.__setattr__(params, "_dynamics_constants", k)  # a cache beside the frozen fields, not a field
    return k


def inertia(q: np.ndarray, params: ScaraParams) -> np.ndarray:
    """B(q) (4×4), symmetric positive definite, including the reflected rotor inertias K_r I_m K_r."""
    c2 = math.cos(floats4(q, "q")[1])
    k = _constants(params)
    b12 = k.delta + k.beta * c2
    return np.array([[k.alpha + 2.0 * k.beta * c2 + k.arm[0], b12, 0.0, -k.i4],
                     [b12, k.delta + k.arm[1], 0.0, -k.i4],
                     [0.0, 0.0, k.m3 + k.arm[2], 0.0],
                     [-k.i4, -k.i4, 0.0, k.i4 + k.arm[3]]])


def coriolis(q: np.ndarray, qd: np.ndarray, params: ScaraParams) -> np.ndarray:
    """C(q, q̇) (4×4) from the Christoffel symbols, so that Ḃ − 2C is skew-symmetric."""
    s2 = math.sin(floats4(q, "q")[1])
    w1, w2, _, _ = floats4(qd, "qd")
    h = _constants(params).beta * s2
    return np.array([[-h * w2, -h * (w1 + w2), 0.0, 0.0],
                     [h * w1, 0.0, 0.0, 0.0],
                     [0.0, 0.0, 0.0, 0.0],
                     [0.0, 0.0, 0.0, 0.0]])


def gravity(q: np.ndarray, params: ScaraParams) -> np.ndarray:
    """g(q) = ∂U/∂q: only the quill feels gravity, g3 = −m_l3 g0 (d3 grows downwards)."""
    floats4(q, "q")
    k = _constants(params)
    return np.array([0.0, 0.0, -k.m3 * k.g0, 0.0])


def friction(qd: np.ndarray, params: ScaraParams) -> np.ndarray:
    """F_v q̇, the viscous friction torques (F_v = diag(k_ri² F_mi))."""
    w = floats4(qd, "qd")
    v = _constants(params).visc
    return np.array([v[0] * w[0], v[1] * w[1], v[2] * w[2], v[3] * w[3]])


def nonlinear(q: np.ndarray, qd: np.ndarray, params: ScaraParams) -> np.ndarray:
    """n(q, q̇) = C(q, q̇)q̇ + F_v q̇ + g(q), the report's n of Sect. 6.1.1."""
    return inverse_dynamics(q, qd, (0.0, 0.0, 0.0, 0.0), params)


def inverse_dynamics(q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, params: ScaraParams) -> np.ndarray:
    """τ = B(q)q̈ + C(q, q̇)q̇ + F_v q̇ + g(q)."""
    return np.array(inverse_dynamics_list(floats4(q, "q"), floats4(qd, "qd"), floats4(qdd, "qdd"), params))


def inverse_dynamics_terms(t2, qd, qdd, k: _Constants, sin, cos) -> tuple:
    """τ from θ2, q̇ and q̈ (4 floats, or 4 columns of N arms with constants of N arms): the one formula of τ."""
    w1, w2, w3, w4 = qd
    u1, u2, u3, u4 = qdd
    c2, s2 = cos(t2), sin(t2)
    h = k.beta * s2
    b12 = k.delta + k.beta * c2
    acc4 = k.i4 * (u1 + u2 - u4)  # I_l4 times the wrist's angular acceleration
    return (
        (k.alpha + 2.0 * k.beta * c2 + k.arm[0]) * u1 + b12 * u2 - k.i4 * u4 - h * (2.0 * w1 + w2) * w2
        + k.visc[0] * w1,
        b12 * u1 + (k.delta + k.arm[1]) * u2 - k.i4 * u4 + h * w1 * w1 + k.visc[1] * w2,
        (k.m3 + k.arm[2]) * u3 + k.visc[2] * w3 - k.m3 * k.g0,
        -acc4 + k.arm[3] * u4 + k.visc[3] * w4,
    )


def inertia_diagonal_terms(c2, k: _Constants) -> tuple:
    """diag B(q) from c2 = cos θ2 (a float, or (N,) columns with constants of N arms)."""
    return k.alpha + 2.0 * k.beta * c2 + k.arm[0], k.delta + k.arm[1], k.m3 + k.arm[2], k.i4 + k.arm[3]


def inverse_dynamics_list(q, qd, qdd, params: ScaraParams) -> list[float]:
    """:func:`inverse_dynamics` on sequences of four plain floats, unchecked."""
    return list(inverse_dynamics_terms(q[1], qd, qdd, _constants(params), math.sin, math.cos))


def inertia_diagonal_list(q, params: ScaraParams) -> list[float]:
    """The diagonal of B(q) on plain floats, unchecked (the robust controller's B̂)."""
    return list(inertia_diagonal_terms(math.cos(q[1]), _constants(params)))


def arm_constants(params: Sequence[ScaraParams]) -> _Constants:
    """The lumped constants of N arms' models as (N,) arrays (``arm`` and ``visc``: four (N,) arrays each), for
    the ``_rows`` functions."""
    ks = [_constants(p) for p in params]
    fields = {f: np.array([getattr(k, f) for k in ks]) for f in ("alpha", "beta", "delta", "i4", "m3", "g0")}
    arm, visc = (tuple(np.array([getattr(k, f)[j] for k in ks]) for j in range(4)) for f in ("arm", "visc"))
    return _Constants(**fields, arm=arm, visc=visc)


def _rows(columns: tuple, n: int) -> np.ndarray:
    out = np.empty((n, 4))
    out[:, 0], out[:, 1], out[:, 2], out[:, 3] = columns
    return out


def inertia_diagonal_rows(q: np.ndarray, k: _Constants) -> np.ndarray:
    """The diagonal of B(q) for the rows of q (N, 4)."""
    return _rows(inertia_diagonal_terms(np.cos(q[:, 1]), k), len(q))


def forward_dynamics(q: np.ndarray, qd: np.ndarray, tau: np.ndarray, params: ScaraParams) -> np.ndarray:
    """q̈ = B(q)⁻¹ (τ − C(q, q̇)q̇ − F_v q̇ − g(q))."""
    rhs = np.asarray(floats4(tau, "tau")) - nonlinear(q, qd, params)
    return np.linalg.solve(inertia(q, params), rhs)


def regressor(q: np.ndarray, qd: np.ndarray, qd_r: np.ndarray, qdd_r: np.ndarray,
              params: ScaraParams) -> np.ndarray:
    """Y(q, q̇, q̇_r, q̈_r) (4×14) with Y·π = B(q)q̈_r + C(q, q̇)q̇_r + F_v q̇_r + g(q).

    π is :func:`scara_gym.params.dynamic_parameters` (the report's order); the geometry (a1, a2, l1, l2),
    the gear ratios and g0 are known constants that sit in Y.
    """
    rows = [np.array([floats4(v, name)]) for v, name in ((q, "q"), (qd, "qd"), (qd_r, "qd_r"), (qdd_r, "qdd_r"))]
    return regressor_rows(*rows, params)[0]


def regressor_terms(c2, s2, qd, qd_r, qdd_r, params: ScaraParams) -> dict[tuple[int, int], Any]:
    """The non-zero entries (row, column) → value of Y(q, q̇, q̇_r, q̈_r), written once for Python floats (one arm)
    and (N,) numpy columns (N arms): ``c2, s2`` = cos θ2, sin θ2; ``qd, qd_r, qdd_r`` 4 floats or 4 columns each."""
    w1, w2 = qd[0], qd[1]
    v1, v2, v3, v4 = qd_r
    u1, u2, u3, u4 = qdd_r
    p = params
    a1, a2, l1, l2, g0 = p.a1, p.a2, p.l1, p.l2, p.gravity
    k1, k2, k3, k4 = (k * k for k in p.gear_ratios)
    cor1 = -s2 * w2 * v1 - s2 * (w1 + w2) * v2  # row 1 of C q̇_r per unit β
    cor2 = s2 * w1 * v1  # row 2
    u12 = u1 + u2
    wrist = u12 - u4
    return {
        (0, 0): l1 * l1 * u1, (0, 1): u1, (0, 2): k1 * u1, (0, 3): k1 * v1,
        (0, 4): (a1 * a1 + l2 * l2 + 2.0 * a1 * l2 * c2) * u1 + (l2 * l2 + a1 * l2 * c2) * u2 + a1 * l2 * cor1,
        (1, 4): (l2 * l2 + a1 * l2 * c2) * u1 + l2 * l2 * u2 + a1 * l2 * cor2,
        (0, 5): u12, (1, 5): u12, (1, 6): k2 * u2, (1, 7): k2 * v2,
        (0, 8): (a1 * a1 + a2 * a2 + 2.0 * a1 * a2 * c2) * u1 + (a2 * a2 + a1 * a2 * c2) * u2 + a1 * a2 * cor1,
        (1, 8): (a2 * a2 + a1 * a2 * c2) * u1 + a2 * a2 * u2 + a1 * a2 * cor2,
        (2, 8): u3 - g0, (2, 9): k3 * u3, (2, 10): k3 * v3,
        (0, 11): wrist, (1, 11): wrist, (3, 11): -wrist, (3, 12): k4 * u4, (3, 13): k4 * v4,
    }


def regressor_rows(q: np.ndarray, qd: np.ndarray, qd_r: np.ndarray, qdd_r: np.ndarray,
                   params: ScaraParams) -> np.ndarray:
    """Y for the rows of (N, 4) arrays: (N, 4, 14), unchecked (arms share the geometry and gears of ``params``)."""
    t2 = q[:, 1]
    terms = regressor_terms(np.cos(t2), np.sin(t2), qd.T, qd_r.T, qdd_r.T, params)
    y = np.zeros((len(q), 4, N_DYNAMIC_PARAMETERS))
    for (i, j), value in terms.items():
        y[:, i, j] = value
    return y


__all__ = [
    "N_DYNAMIC_PARAMETERS", "coriolis", "dynamic_parameters", "forward_dynamics", "friction", "gravity",
    "arm_constants", "inertia", "inertia_diagonal_list", "inertia_diagonal_rows", "inverse_dynamics",
    "inverse_dynamics_list", "inverse_dynamics_terms", "nonlinear", "regressor", "regressor_rows", "regressor_terms",
]
