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

Each formula is written once over its scalar entries as a compiled function (``*_of``, :mod:`scara_gym.compiled`),
looped over the rows of (N, 4) arrays by the ``*_rows`` kernels; the checked single-state functions call those
with N = 1.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from scara_gym.compiled import jit
from scara_gym.params import DYNAMIC_PARAMETER_NAMES, ScaraParams, dynamic_parameters
from scara_gym.validation import floats4

N_DYNAMIC_PARAMETERS = len(DYNAMIC_PARAMETER_NAMES)


#: Columns of a model's lumped constants (:func:`constants`): α, β, δ, I_l4, m_l3, g0, k_r²I_m (4), k_r²F_m (4).
ALPHA, BETA, DELTA, I4, M3, G0 = range(6)
ARMATURE, VISCOUS = 6, 10  #: first columns of k_r²I_m and k_r²F_m
N_CONSTANTS = 14


def constants(params: ScaraParams) -> np.ndarray:
    """The lumped constants of ``params`` (:data:`N_CONSTANTS`,), computed once per instance (params are frozen;
    read-only)."""
    cached = params.__dict__.get("_dynamics_constants")
    if cached is not None:
        return cached
    p = params
    m1, m2, m3 = p.link1_mass, p.link2_mass, p.tip_mass
    i1, i2, i4 = p.link1_inertia[2], p.link2_izz, p.wrist_izz
    a1, a2, l1, l2 = p.a1, p.a2, p.l1, p.l2
    k = np.array([i1 + m1 * l1 * l1 + i2 + m2 * (a1 * a1 + l2 * l2) + m3 * (a1 * a1 + a2 * a2) + i4,
                  m2 * a1 * l2 + m3 * a1 * a2, i2 + m2 * l2 * l2 + m3 * a2 * a2 + i4, i4, m3, p.gravity,
                  *p.armature.tolist(), *p.viscous.tolist()])
    k.flags.writeable = False
    object.__setattr__(params, "_dynamics_constants", k)  # a cache beside the frozen fields, not a field
    return k


def constants_rows(params: Sequence[ScaraParams]) -> np.ndarray:
    """The lumped constants of N arms' models, (N, :data:`N_CONSTANTS`)."""
    return np.array([constants(p) for p in params])


def geometry(params: ScaraParams) -> np.ndarray:
    """What the regressor Y knows of the robot: (a1, a2, l1, l2, g0, k_r1², k_r2², k_r3², k_r4²)."""
    return np.array([params.a1, params.a2, params.l1, params.l2, params.gravity,
                     *(k * k for k in params.gear_ratios)])


def inertia(q: np.ndarray, params: ScaraParams) -> np.ndarray:
    """B(q) (4×4), symmetric positive definite, including the reflected rotor inertias K_r I_m K_r."""
    c2 = math.cos(floats4(q, "q")[1])
    k = constants(params)
    b11, b22, b33, b44 = inertia_diagonal_of(c2, k)
    b12 = k[DELTA] + k[BETA] * c2
    return np.array([[b11, b12, 0.0, -k[I4]], [b12, b22, 0.0, -k[I4]], [0.0, 0.0, b33, 0.0],
                     [-k[I4], -k[I4], 0.0, b44]])


def coriolis(q: np.ndarray, qd: np.ndarray, params: ScaraParams) -> np.ndarray:
    """C(q, q̇) (4×4) from the Christoffel symbols, so that Ḃ − 2C is skew-symmetric."""
    s2 = math.sin(floats4(q, "q")[1])
    w1, w2, _, _ = floats4(qd, "qd")
    h = constants(params)[BETA] * s2
    return np.array([[-h * w2, -h * (w1 + w2), 0.0, 0.0],
                     [h * w1, 0.0, 0.0, 0.0],
                     [0.0, 0.0, 0.0, 0.0],
                     [0.0, 0.0, 0.0, 0.0]])


def gravity(q: np.ndarray, params: ScaraParams) -> np.ndarray:
    """g(q) = ∂U/∂q: only the quill feels gravity, g3 = −m_l3 g0 (d3 grows downwards)."""
    floats4(q, "q")
    k = constants(params)
    return np.array([0.0, 0.0, -k[M3] * k[G0], 0.0])


def friction(qd: np.ndarray, params: ScaraParams) -> np.ndarray:
    """F_v q̇, the viscous friction torques (F_v = diag(k_ri² F_mi))."""
    w = floats4(qd, "qd")
    v = constants(params)[VISCOUS:]
    return np.array([v[0] * w[0], v[1] * w[1], v[2] * w[2], v[3] * w[3]])


def nonlinear(q: np.ndarray, qd: np.ndarray, params: ScaraParams) -> np.ndarray:
    """n(q, q̇) = C(q, q̇)q̇ + F_v q̇ + g(q), the report's n of Sect. 6.1.1."""
    return inverse_dynamics(q, qd, (0.0, 0.0, 0.0, 0.0), params)


def inverse_dynamics(q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, params: ScaraParams) -> np.ndarray:
    """τ = B(q)q̈ + C(q, q̇)q̇ + F_v q̇ + g(q)."""
    q, qd, qdd = (np.array([floats4(v, name)]) for v, name in ((q, "q"), (qd, "qd"), (qdd, "qdd")))
    return inverse_dynamics_rows(q, qd, qdd, constants(params)[None])[0]


@jit
def inverse_dynamics_of(t2: float, qd: tuple, qdd: tuple, k: np.ndarray) -> tuple:
    """τ from θ2, q̇ and q̈ (4 floats each) and a model's lumped constants ``k``: the one formula of τ."""
    w1, w2, w3, w4 = qd
    u1, u2, u3, u4 = qdd
    c2, s2 = math.cos(t2), math.sin(t2)
    h = k[BETA] * s2
    b12 = k[DELTA] + k[BETA] * c2
    acc4 = k[I4] * (u1 + u2 - u4)  # I_l4 times the wrist's angular acceleration
    return (
        (k[ALPHA] + 2.0 * k[BETA] * c2 + k[ARMATURE]) * u1 + b12 * u2 - k[I4] * u4 - h * (2.0 * w1 + w2) * w2
        + k[VISCOUS] * w1,
        b12 * u1 + (k[DELTA] + k[ARMATURE + 1]) * u2 - k[I4] * u4 + h * w1 * w1 + k[VISCOUS + 1] * w2,
        (k[M3] + k[ARMATURE + 2]) * u3 + k[VISCOUS + 2] * w3 - k[M3] * k[G0],
        -acc4 + k[ARMATURE + 3] * u4 + k[VISCOUS + 3] * w4,
    )


@jit
def inertia_diagonal_of(c2: float, k: np.ndarray) -> tuple:
    """diag B(q) from c2 = cos θ2 and a model's lumped constants ``k``."""
    return (k[ALPHA] + 2.0 * k[BETA] * c2 + k[ARMATURE], k[DELTA] + k[ARMATURE + 1], k[M3] + k[ARMATURE + 2],
            k[I4] + k[ARMATURE + 3])


@jit
def inverse_dynamics_rows(q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, k: np.ndarray) -> np.ndarray:
    """τ for the rows of (N, 4) arrays, arm i with the constants ``k[i]`` (N, :data:`N_CONSTANTS`)."""
    out = np.empty((q.shape[0], 4))
    for i in range(q.shape[0]):
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = inverse_dynamics_of(
            q[i, 1], (qd[i, 0], qd[i, 1], qd[i, 2], qd[i, 3]), (qdd[i, 0], qdd[i, 1], qdd[i, 2], qdd[i, 3]), k[i])
    return out


@jit
def inertia_diagonal_rows(q: np.ndarray, k: np.ndarray) -> np.ndarray:
    """The diagonal of B(q) for the rows of q (N, 4), arm i with the constants ``k[i]``."""
    out = np.empty((q.shape[0], 4))
    for i in range(q.shape[0]):
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = inertia_diagonal_of(math.cos(q[i, 1]), k[i])
    return out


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
    q1, qd1, qd_r1, qdd_r1 = (np.array([floats4(v, name)])
                              for v, name in ((q, "q"), (qd, "qd"), (qd_r, "qd_r"), (qdd_r, "qdd_r")))
    return regressor_rows(q1, qd1, qd_r1, qdd_r1, params)[0]


@jit
def regressor_into(c2: float, s2: float, qd: tuple, qd_r: tuple, qdd_r: tuple, geom: np.ndarray,
                   y: np.ndarray) -> None:
    """The non-zero entries of Y(q, q̇, q̇_r, q̈_r) written into ``y`` (4, 14), whose other entries stay as they
    are (zero): ``c2, s2`` = cos θ2, sin θ2; q̇, q̇_r, q̈_r 4 floats each; ``geom`` as :func:`geometry` gives."""
    w1, w2 = qd[0], qd[1]
    v1, v2, v3, v4 = qd_r
    u1, u2, u3, u4 = qdd_r
    a1, a2, l1, l2, g0, k1, k2, k3, k4 = geom[0], geom[1], geom[2], geom[3], geom[4], geom[5], geom[6], geom[7], \
        geom[8]
    cor1 = -s2 * w2 * v1 - s2 * (w1 + w2) * v2  # row 1 of C q̇_r per unit β
    cor2 = s2 * w1 * v1  # row 2
    u12 = u1 + u2
    wrist = u12 - u4
    y[0, 0], y[0, 1], y[0, 2], y[0, 3] = l1 * l1 * u1, u1, k1 * u1, k1 * v1
    y[0, 4] = (a1 * a1 + l2 * l2 + 2.0 * a1 * l2 * c2) * u1 + (l2 * l2 + a1 * l2 * c2) * u2 + a1 * l2 * cor1
    y[1, 4] = (l2 * l2 + a1 * l2 * c2) * u1 + l2 * l2 * u2 + a1 * l2 * cor2
    y[0, 5], y[1, 5], y[1, 6], y[1, 7] = u12, u12, k2 * u2, k2 * v2
    y[0, 8] = (a1 * a1 + a2 * a2 + 2.0 * a1 * a2 * c2) * u1 + (a2 * a2 + a1 * a2 * c2) * u2 + a1 * a2 * cor1
    y[1, 8] = (a2 * a2 + a1 * a2 * c2) * u1 + a2 * a2 * u2 + a1 * a2 * cor2
    y[2, 8], y[2, 9], y[2, 10] = u3 - g0, k3 * u3, k3 * v3
    y[0, 11], y[1, 11], y[3, 11], y[3, 12], y[3, 13] = wrist, wrist, -wrist, k4 * u4, k4 * v4


@jit
def _regressor_rows(q, qd, qd_r, qdd_r, geom, y) -> None:
    for i in range(q.shape[0]):
        regressor_into(math.cos(q[i, 1]), math.sin(q[i, 1]), (qd[i, 0], qd[i, 1], qd[i, 2], qd[i, 3]),
                       (qd_r[i, 0], qd_r[i, 1], qd_r[i, 2], qd_r[i, 3]),
                       (qdd_r[i, 0], qdd_r[i, 1], qdd_r[i, 2], qdd_r[i, 3]), geom, y[i])


def regressor_rows(q: np.ndarray, qd: np.ndarray, qd_r: np.ndarray, qdd_r: np.ndarray,
                   params: ScaraParams) -> np.ndarray:
    """Y for the rows of (N, 4) arrays: (N, 4, 14), unchecked (arms share the geometry and gears of ``params``)."""
    y = np.zeros((len(q), 4, N_DYNAMIC_PARAMETERS))
    _regressor_rows(q, qd, qd_r, qdd_r, geometry(params), y)
    return y


__all__ = [
    "N_DYNAMIC_PARAMETERS", "constants", "constants_rows", "coriolis", "dynamic_parameters", "forward_dynamics",
    "friction", "geometry", "gravity", "inertia", "inertia_diagonal_of", "inertia_diagonal_rows", "inverse_dynamics",
    "inverse_dynamics_of", "inverse_dynamics_rows", "nonlinear", "regressor", "regressor_into", "regressor_rows",
]
