"""Kinematics of the SCARA (report Sect. 2.1): k(q), T_e^b(q), J_A(q), J̇_A(q, q̇) and the closed-form inverse.

DH table (Table 2.1): link 1 (a1, 0, 0, θ1), link 2 (a2, π, 0, θ2), link 3 (0, 0, d3, 0), link 4 (0, 0, 0, θ4);
T_0^b = translation d0 along z, T_e^n = I. Joint vector q = (θ1, θ2, d3, θ4) [rad, rad, m, rad]; operational
vector x = (x, y, z, φ) = (a1c1 + a2c12, a1s1 + a2s12, d0 − d3, θ1 + θ2 − θ4) [m, m, m, rad].

Angle conventions: θ1 is measured about the base z axis (up) from the base x axis; θ2 about the same axis from
link 1; d3 grows downwards (frame 2's z axis points down, α2 = π); θ4 turns about that downward axis, so the
tool's yaw about the base z axis is φ = θ1 + θ2 − θ4. φ is not wrapped: it is continuous along a motion.
``elbow`` is the sign of θ2 (+1: θ2 ≥ 0, −1: θ2 < 0).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from scara_gym.compiled import jit
from scara_gym.params import JOINT_NAMES, ScaraParams
from scara_gym.validation import floats4, vec


@jit
def planar(t1: float, t2: float, a1: float, a2: float) -> tuple:
    """(x, y, J11, J12, J21, J22) of the planar arm from θ1, θ2 [rad]."""
    s1, c1, s12, c12 = math.sin(t1), math.cos(t1), math.sin(t1 + t2), math.cos(t1 + t2)
    return a1 * c1 + a2 * c12, a1 * s1 + a2 * s12, -a1 * s1 - a2 * s12, -a2 * s12, a1 * c1 + a2 * c12, a2 * c12


@jit
def planar_dot(t1: float, t2: float, w1: float, w2: float, a1: float, a2: float) -> tuple:
    """(J̇11, J̇12, J̇21, J̇22), the time derivative of the planar block along (θ̇1, θ̇2)."""
    s1, c1, s12, c12 = math.sin(t1), math.cos(t1), math.sin(t1 + t2), math.cos(t1 + t2)
    w12 = w1 + w2
    return (-a1 * c1 * w1 - a2 * c12 * w12, -a2 * c12 * w12, -a1 * s1 * w1 - a2 * s12 * w12, -a2 * s12 * w12)


@jit
def pose_of(t1: float, t2: float, d3: float, t4: float, a1: float, a2: float, d0: float) -> tuple:
    """k(q) = (x, y, z, φ) [m, m, m, rad] from the joint values: the one formula of k(q)."""
    t12 = t1 + t2
    return a1 * math.cos(t1) + a2 * math.cos(t12), a1 * math.sin(t1) + a2 * math.sin(t12), d0 - d3, t12 - t4


@jit
def solve_jacobian(t1: float, t2: float, r: tuple, a1: float, a2: float) -> tuple:
    """v with J_A(q) v = r (4 floats), in closed form (singular at sin θ2 = 0).

    J_A's structure makes this cheap: the planar 2×2 block is inverted by hand (det = a1 a2 sin θ2), then
    ḋ3 = −r3 and θ̇4 = θ̇1 + θ̇2 − r4.
    """
    _, _, j11, j12, j21, j22 = planar(t1, t2, a1, a2)
    det = j11 * j22 - j12 * j21
    v1 = (j22 * r[0] - j12 * r[1]) / det
    v2 = (j11 * r[1] - j21 * r[0]) / det
    return v1, v2, -r[2], v1 + v2 - r[3]


@jit
def jacobian_qd(t1: float, t2: float, qd: tuple, a1: float, a2: float) -> tuple:
    """ẋ = J_A(q) q̇ (q̇: 4 floats)."""
    _, _, j11, j12, j21, j22 = planar(t1, t2, a1, a2)
    return j11 * qd[0] + j12 * qd[1], j21 * qd[0] + j22 * qd[1], -qd[2], qd[0] + qd[1] - qd[3]


@jit
def jacobian_transpose(t1: float, t2: float, r: tuple, a1: float, a2: float) -> tuple:
    """J_A(q)ᵀ r (r: 4 floats)."""
    _, _, j11, j12, j21, j22 = planar(t1, t2, a1, a2)
    return j11 * r[0] + j21 * r[1] + r[3], j12 * r[0] + j22 * r[1] + r[3], -r[2], -r[3]


@jit
def jacobian_dot_qd(t1: float, t2: float, w1: float, w2: float, a1: float, a2: float) -> tuple:
    """J̇_A(q, q̇) q̇: the centripetal part of ẍ = J_A q̈ + J̇_A q̇."""
    t12, w12 = t1 + t2, w1 + w2
    return (-a1 * math.cos(t1) * w1 * w1 - a2 * math.cos(t12) * w12 * w12,
            -a1 * math.sin(t1) * w1 * w1 - a2 * math.sin(t12) * w12 * w12, 0.0, 0.0)


@jit
def _forward_rows(q: np.ndarray, a1: float, a2: float, d0: float, out: np.ndarray) -> None:
    for i in range(q.shape[0]):
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = pose_of(q[i, 0], q[i, 1], q[i, 2], q[i, 3], a1, a2, d0)


@jit
def _jacobian_rows(q: np.ndarray, qd: np.ndarray, a1: float, a2: float, jac: np.ndarray, jac_dot: np.ndarray) -> None:
    for i in range(q.shape[0]):
        _, _, jac[i, 0, 0], jac[i, 0, 1], jac[i, 1, 0], jac[i, 1, 1] = planar(q[i, 0], q[i, 1], a1, a2)
        jac_dot[i, 0, 0], jac_dot[i, 0, 1], jac_dot[i, 1, 0], jac_dot[i, 1, 1] = planar_dot(
            q[i, 0], q[i, 1], qd[i, 0], qd[i, 1], a1, a2)


@jit
def _jacobian_qd_rows(q: np.ndarray, qd: np.ndarray, a1: float, a2: float, out: np.ndarray) -> None:
    for i in range(q.shape[0]):
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = jacobian_qd(q[i, 0], q[i, 1], (qd[i, 0], qd[i, 1], qd[i, 2],
                                                                                   qd[i, 3]), a1, a2)


def jacobian_qd_rows(q: np.ndarray, qd: np.ndarray, params: ScaraParams) -> np.ndarray:
    """ẋ = J_A(q) q̇ for the rows of float64 (N, 4) arrays, unchecked."""
    out = np.empty((len(q), 4))
    _jacobian_qd_rows(q, qd, params.a1, params.a2, out)
    return out


def forward_rows(q: np.ndarray, params: ScaraParams) -> np.ndarray:
    """k(q) for the rows of a float64 (N, 4) array, unchecked."""
    out = np.empty((len(q), 4))
    _forward_rows(q, params.a1, params.a2, params.d0, out)
    return out


def forward(q: ArrayLike, params: ScaraParams) -> np.ndarray:
    """x_e = k(q) = (x, y, z, φ) [m, m, m, rad]; ``q`` of shape (4,) or (N, 4)."""
    if np.ndim(q) == 2:
        return forward_rows(_batch(q, "q"), params)
    return forward_rows(np.array([floats4(q, "q")]), params)[0]


def pose(q: np.ndarray, params: ScaraParams) -> np.ndarray:
    """T_e^b(q): the 4×4 homogeneous transform of the tool frame (= DH frame 4) in the base frame."""
    x, y, z, phi = forward(q, params).tolist()
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, s, 0.0, x], [s, -c, 0.0, y], [0.0, 0.0, -1.0, z], [0.0, 0.0, 0.0, 1.0]])


def jacobian(q: ArrayLike, params: ScaraParams) -> np.ndarray:
    """J_A(q) = ∂k/∂q (4×4, or N×4×4 for ``q`` of shape (N, 4)): rows (ẋ, ẏ, ż, φ̇), columns (θ̇1, θ̇2, ḋ3, θ̇4)."""
    return _jacobians(q, None, params, rate=False)[0]


def jacobian_dot(q: np.ndarray, qd: np.ndarray, params: ScaraParams) -> np.ndarray:
    """J̇_A(q, q̇) (4×4, or N×4×4), the time derivative of :func:`jacobian` along q̇."""
    return _jacobians(q, qd, params, rate=True)[1]


def _jacobians(q, qd, params: ScaraParams, rate: bool) -> tuple[np.ndarray, np.ndarray]:
    """(J_A, J̇_A) of one state ((4,) arrays) or of the rows of (N, 4) arrays (q̇ checked if ``rate``, else 0)."""
    one = np.ndim(q) != 2
    Q = np.array([floats4(q, "q")]) if one else _batch(q, "q")
    W = np.zeros_like(Q) if not rate else np.array([floats4(qd, "qd")]) if one else _batch(qd, "qd", len(Q))
    jac, jac_dot = np.zeros((len(Q), 4, 4)), np.zeros((len(Q), 4, 4))
    jac[:, 2, 2] = -1.0
    jac[:, 3] = (1.0, 1.0, 0.0, -1.0)
    _jacobian_rows(Q, W, params.a1, params.a2, jac, jac_dot)
    return (jac[0], jac_dot[0]) if one else (jac, jac_dot)


def inverse(x: np.ndarray, params: ScaraParams, elbow: int = -1, check_limits: bool = True) -> np.ndarray:
    """Closed-form inverse kinematics: q with k(q) = x, on the ``elbow`` branch (sign of θ2).

    ``x`` of shape (4,) or (N, 4). θ1 is returned in (−π, π]; θ4 = θ1 + θ2 − φ keeps φ's winding (φ is not
    wrapped). A planar position outside the annulus |a1 − a2| ≤ r ≤ a1 + a2 raises ``ValueError`` with the radius;
    with ``check_limits`` a q outside the joint ranges raises ``ValueError`` naming the joint.
    """
    if elbow not in (1, -1):
        raise ValueError(f"elbow must be +1 or -1, got {elbow!r}")
    X = _batch(x, "x") if np.ndim(x) == 2 else vec(x, "x")[None, :]
    a1, a2 = params.a1, params.a2
    r2 = X[:, 0] ** 2 + X[:, 1] ** 2
    c2 = (r2 - a1 * a1 - a2 * a2) / (2.0 * a1 * a2)
    bad = np.flatnonzero(np.abs(c2) > 1.0 + 1e-12)
    if bad.size:
        i = bad[0]
        raise ValueError(
            f"x = {X[i].tolist()} is unreachable: planar radius {math.sqrt(r2[i]):.6g} m lies outside "
            f"[{abs(a1 - a2):.6g}, {a1 + a2:.6g}] m")
    c2 = np.clip(c2, -1.0, 1.0)
    s2 = elbow * np.sqrt(np.maximum(0.0, 1.0 - c2 * c2))
    t2 = np.arctan2(s2, c2)
    t1 = np.arctan2(X[:, 1], X[:, 0]) - np.arctan2(a2 * s2, a1 + a2 * c2)
    t1 = np.arctan2(np.sin(t1), np.cos(t1))
    Q = np.column_stack([t1, t2, params.d0 - X[:, 2], t1 + t2 - X[:, 3]])
    if check_limits:
        outside = (Q < params.lower) | (Q > params.upper)
        if outside.any():
            i = int(np.argwhere(outside)[0][0])
            check_joint_limits(Q[i], params, what=f"x = {X[i].tolist()}")
    return Q if np.ndim(x) == 2 else Q[0]


def inverse_differential(q: np.ndarray, xd: np.ndarray, xdd: np.ndarray, params: ScaraParams):
    """(q̇, q̈) with ẋ = J_A q̇ and ẍ = J_A q̈ + J̇_A q̇, for batches (N, 4) of q, ẋ, ẍ (J_A must be regular)."""
    J = jacobian(q, params)
    qd = np.linalg.solve(J, _batch(xd, "xd", len(q))[..., None])[..., 0]
    rhs = _batch(xdd, "xdd", len(q)) - np.einsum("nij,nj->ni", jacobian_dot(q, qd, params), qd)
    return qd, np.linalg.solve(J, rhs[..., None])[..., 0]


def _batch(value: object, name: str, n: int | None = None) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 4 or (n is not None and arr.shape[0] != n):
        raise ValueError(f"{name} must have shape ({n if n is not None else 'N'}, 4), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite")
    return arr


def check_joint_limits(q: np.ndarray, params: ScaraParams, what: str = "q", tol: float = 0.0) -> None:
    """Raise ``ValueError`` naming the first joint of ``q`` outside its range (widened by ``tol``)."""
    for i, (v, lo, hi) in enumerate(zip(q, params.joint_lower, params.joint_upper, strict=True)):
        if not lo - tol <= v <= hi + tol:
            raise ValueError(f"{what} needs {JOINT_NAMES[i]} = {v:.6g} outside its range [{lo:.6g}, {hi:.6g}]")
