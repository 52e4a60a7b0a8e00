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
from collections.abc import Sequence

import numpy as np

from scara_gym.params import JOINT_NAMES, ScaraParams
from scara_gym.validation import floats4, vec


def _planar(t1, t2, a1: float, a2: float, sin, cos):
    """(x, y, J11, J12, J21, J22) of the planar arm; works on floats (math) and on arrays (numpy)."""
    s1, c1, s12, c12 = sin(t1), cos(t1), sin(t1 + t2), cos(t1 + t2)
    return a1 * c1 + a2 * c12, a1 * s1 + a2 * s12, -a1 * s1 - a2 * s12, -a2 * s12, a1 * c1 + a2 * c12, a2 * c12


def _planar_dot(t1, t2, w1, w2, a1: float, a2: float, sin, cos):
    """(J̇11, J̇12, J̇21, J̇22), the time derivative of the planar block along (θ̇1, θ̇2)."""
    s1, c1, s12, c12 = sin(t1), cos(t1), sin(t1 + t2), cos(t1 + t2)
    w12 = w1 + w2
    return (-a1 * c1 * w1 - a2 * c12 * w12, -a2 * c12 * w12, -a1 * s1 * w1 - a2 * s12 * w12, -a2 * s12 * w12)


def _pose(t1, t2, d3, t4, params: ScaraParams, sin, cos) -> tuple:
    """k(q) = (x, y, z, φ) from the joint values — floats (math) or arrays (numpy): the one formula of k(q)."""
    t12 = t1 + t2
    a1, a2 = params.a1, params.a2
    return a1 * cos(t1) + a2 * cos(t12), a1 * sin(t1) + a2 * sin(t12), params.d0 - d3, t12 - t4


def forward_list(q: Sequence[float], params: ScaraParams) -> list[float]:
    """k(q) on four plain floats, unchecked (the form of the CLIK loops)."""
    return list(_pose(q[0], q[1], q[2], q[3], params, math.sin, math.cos))


def forward_rows(q: np.ndarray, params: ScaraParams) -> np.ndarray:
    """k(q) for the rows of a float64 (N, 4) array, unchecked (the form of the envs and batched controllers)."""
    return _rows(_pose(q[:, 0], q[:, 1], q[:, 2], q[:, 3], params, np.sin, np.cos), len(q))


def forward(q: np.ndarray, params: ScaraParams) -> np.ndarray:
    """x_e = k(q) = (x, y, z, φ) [m, m, m, rad]; ``q`` of shape (4,) or (N, 4)."""
    if np.ndim(q) == 2:
        return forward_rows(_batch(q, "q"), params)
    return np.array(forward_list(floats4(q, "q"), params))


def pose(q: np.ndarray, params: ScaraParams) -> np.ndarray:
    """T_e^b(q): the 4×4 homogeneous transform of the tool frame (= DH frame 4) in the base frame."""
    x, y, z, phi = forward(q, params).tolist()
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, s, 0.0, x], [s, -c, 0.0, y], [0.0, 0.0, -1.0, z], [0.0, 0.0, 0.0, 1.0]])


def jacobian(q: np.ndarray, params: ScaraParams) -> np.ndarray:
    """J_A(q) = ∂k/∂q (4×4, or N×4×4 for ``q`` of shape (N, 4)): rows (ẋ, ẏ, ż, φ̇), columns (θ̇1, θ̇2, ḋ3, θ̇4)."""
    if np.ndim(q) == 2:
        Q = _batch(q, "q")
        J = np.zeros((len(Q), 4, 4))
        _, _, J[:, 0, 0], J[:, 0, 1], J[:, 1, 0], J[:, 1, 1] = _planar(
            Q[:, 0], Q[:, 1], params.a1, params.a2, np.sin, np.cos)
        J[:, 2, 2] = -1.0
        J[:, 3] = (1.0, 1.0, 0.0, -1.0)
        return J
    t1, t2, _, _ = floats4(q, "q")
    _, _, j11, j12, j21, j22 = _planar(t1, t2, params.a1, params.a2, math.sin, math.cos)
    return np.array([[j11, j12, 0.0, 0.0], [j21, j22, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [1.0, 1.0, 0.0, -1.0]])


def jacobian_dot(q: np.ndarray, qd: np.ndarray, params: ScaraParams) -> np.ndarray:
    """J̇_A(q, q̇) (4×4, or N×4×4), the time derivative of :func:`jacobian` along q̇."""
    if np.ndim(q) == 2:
        Q, W = _batch(q, "q"), _batch(qd, "qd", len(q))
        Jd = np.zeros((len(Q), 4, 4))
        Jd[:, 0, 0], Jd[:, 0, 1], Jd[:, 1, 0], Jd[:, 1, 1] = _planar_dot(
            Q[:, 0], Q[:, 1], W[:, 0], W[:, 1], params.a1, params.a2, np.sin, np.cos)
        return Jd
    t1, t2, _, _ = floats4(q, "q")
    w1, w2, _, _ = floats4(qd, "qd")
    d11, d12, d21, d22 = _planar_dot(t1, t2, w1, w2, params.a1, params.a2, math.sin, math.cos)
    return np.array([[d11, d12, 0.0, 0.0], [d21, d22, 0.0, 0.0], [0.0] * 4, [0.0] * 4])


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


def _solve_jacobian(q, r, params: ScaraParams, sin, cos) -> tuple:
    _, _, j11, j12, j21, j22 = _planar(q[0], q[1], params.a1, params.a2, sin, cos)
    det = j11 * j22 - j12 * j21
    v1 = (j22 * r[0] - j12 * r[1]) / det
    v2 = (j11 * r[1] - j21 * r[0]) / det
    return v1, v2, -r[2], v1 + v2 - r[3]


def _jacobian_qd(q, qd, params: ScaraParams, sin, cos) -> tuple:
    _, _, j11, j12, j21, j22 = _planar(q[0], q[1], params.a1, params.a2, sin, cos)
    return j11 * qd[0] + j12 * qd[1], j21 * qd[0] + j22 * qd[1], -qd[2], qd[0] + qd[1] - qd[3]


def _jacobian_dot_qd(q, qd, params: ScaraParams, sin, cos) -> tuple:
    t1, t12 = q[0], q[0] + q[1]
    w1, w12 = qd[0], qd[0] + qd[1]
    a1, a2 = params.a1, params.a2
    return (-a1 * cos(t1) * w1 * w1 - a2 * cos(t12) * w12 * w12,
            -a1 * sin(t1) * w1 * w1 - a2 * sin(t12) * w12 * w12, 0.0, 0.0)


def _rows(columns: tuple, n: int) -> np.ndarray:
    out = np.empty((n, 4))
    out[:, 0], out[:, 1], out[:, 2], out[:, 3] = columns
    return out


def solve_jacobian_list(q: Sequence[float], r: Sequence[float], params: ScaraParams) -> list[float]:
    """v with J_A(q) v = r, in closed form on plain floats (unchecked; singular at sin θ2 = 0).

    J_A's structure makes this cheap: the planar 2×2 block is inverted by hand (det = a1 a2 sin θ2), then
    ḋ3 = −r3 and θ̇4 = θ̇1 + θ̇2 − r4.
    """
    return list(_solve_jacobian(q, r, params, math.sin, math.cos))


def jacobian_qd_list(q: Sequence[float], qd: Sequence[float], params: ScaraParams) -> list[float]:
    """ẋ = J_A(q) q̇ on plain floats (unchecked)."""
    return list(_jacobian_qd(q, qd, params, math.sin, math.cos))


def jacobian_qd_rows(q: np.ndarray, qd: np.ndarray, params: ScaraParams) -> np.ndarray:
    """:func:`jacobian_qd_list` for the rows of (N, 4) arrays."""
    return _rows(_jacobian_qd(q.T, qd.T, params, np.sin, np.cos), len(q))


def jacobian_transpose_list(q: Sequence[float], r: Sequence[float], params: ScaraParams) -> list[float]:
    """J_A(q)ᵀ r on plain floats (unchecked)."""
    _, _, j11, j12, j21, j22 = _planar(q[0], q[1], params.a1, params.a2, math.sin, math.cos)
    return [j11 * r[0] + j21 * r[1] + r[3], j12 * r[0] + j22 * r[1] + r[3], -r[2], -r[3]]


def jacobian_dot_qd_list(q: Sequence[float], qd: Sequence[float], params: ScaraParams) -> list[float]:
    """J̇_A(q, q̇) q̇ on plain floats (unchecked): the centripetal part of ẍ = J_A q̈ + J̇_A q̇."""
    return list(_jacobian_dot_qd(q, qd, params, math.sin, math.cos))


def pose_terms(q, params: ScaraParams, sin, cos) -> tuple:
    """k(q) as 4 columns from q's 4 columns (floats with math, or (N,) arrays with numpy)."""
    return _pose(q[0], q[1], q[2], q[3], params, sin, cos)


#: The generic forms (4 columns of floats or of (N,) arrays, with the matching sin/cos) for laws written once.
solve_jacobian_terms = _solve_jacobian
jacobian_qd_terms = _jacobian_qd
jacobian_dot_qd_terms = _jacobian_dot_qd
