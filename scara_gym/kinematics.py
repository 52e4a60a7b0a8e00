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

from scara_gym.params import JOINT_NAMES, ScaraParams
from scara_gym.validation import floats4


def forward(q: np.ndarray, params: ScaraParams) -> np.ndarray:
    """x_e = k(q) = (x, y, z, φ) [m, m, m, rad]."""
    t1, t2, d3, t4 = floats4(q, "q")
    a1, a2 = params.a1, params.a2
    t12 = t1 + t2
    return np.array([a1 * math.cos(t1) + a2 * math.cos(t12), a1 * math.sin(t1) + a2 * math.sin(t12),
                     params.d0 - d3, t12 - t4])


def pose(q: np.ndarray, params: ScaraParams) -> np.ndarray:
    """T_e^b(q): the 4×4 homogeneous transform of the tool frame (= DH frame 4) in the base frame."""
    x, y, z, phi = forward(q, params).tolist()
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, s, 0.0, x], [s, -c, 0.0, y], [0.0, 0.0, -1.0, z], [0.0, 0.0, 0.0, 1.0]])


def jacobian(q: np.ndarray, params: ScaraParams) -> np.ndarray:
    """J_A(q) = ∂k/∂q (4×4): rows (ẋ, ẏ, ż, φ̇), columns (θ̇1, θ̇2, ḋ3, θ̇4)."""
    t1, t2, _, _ = floats4(q, "q")
    a1, a2 = params.a1, params.a2
    s1, c1 = math.sin(t1), math.cos(t1)
    s12, c12 = math.sin(t1 + t2), math.cos(t1 + t2)
    return np.array([[-a1 * s1 - a2 * s12, -a2 * s12, 0.0, 0.0],
                     [a1 * c1 + a2 * c12, a2 * c12, 0.0, 0.0],
                     [0.0, 0.0, -1.0, 0.0],
                     [1.0, 1.0, 0.0, -1.0]])


def jacobian_dot(q: np.ndarray, qd: np.ndarray, params: ScaraParams) -> np.ndarray:
    """J̇_A(q, q̇) (4×4), the time derivative of :func:`jacobian` along q̇."""
    t1, t2, _, _ = floats4(q, "q")
    w1, w2, _, _ = floats4(qd, "qd")
    a1, a2 = params.a1, params.a2
    s1, c1 = math.sin(t1), math.cos(t1)
    s12, c12 = math.sin(t1 + t2), math.cos(t1 + t2)
    w12 = w1 + w2
    return np.array([[-a1 * c1 * w1 - a2 * c12 * w12, -a2 * c12 * w12, 0.0, 0.0],
                     [-a1 * s1 * w1 - a2 * s12 * w12, -a2 * s12 * w12, 0.0, 0.0],
                     [0.0, 0.0, 0.0, 0.0],
                     [0.0, 0.0, 0.0, 0.0]])


def inverse(x: np.ndarray, params: ScaraParams, elbow: int = -1, check_limits: bool = True) -> np.ndarray:
    """Closed-form inverse kinematics: q with k(q) = x, on the ``elbow`` branch (sign of θ2).

    θ1 is returned in (−π, π]; θ4 = θ1 + θ2 − φ keeps φ's winding (φ is not wrapped). With ``check_limits``
    a q outside the joint ranges raises ``ValueError`` naming the joint. A planar position outside the annulus
    |a1 − a2| ≤ r ≤ a1 + a2 raises ``ValueError`` with the radius.
    """
    px, py, pz, phi = floats4(x, "x")
    if elbow not in (1, -1):
        raise ValueError(f"elbow must be +1 or -1, got {elbow!r}")
    a1, a2 = params.a1, params.a2
    r2 = px * px + py * py
    c2 = (r2 - a1 * a1 - a2 * a2) / (2.0 * a1 * a2)
    if c2 > 1.0 + 1e-12 or c2 < -1.0 - 1e-12:
        raise ValueError(
            f"x = {[px, py, pz, phi]} is unreachable: planar radius {math.sqrt(r2):.6g} m lies outside "
            f"[{abs(a1 - a2):.6g}, {a1 + a2:.6g}] m")
    c2 = min(1.0, max(-1.0, c2))
    s2 = elbow * math.sqrt(max(0.0, 1.0 - c2 * c2))
    t2 = math.atan2(s2, c2)
    t1 = math.atan2(py, px) - math.atan2(a2 * s2, a1 + a2 * c2)
    t1 = math.atan2(math.sin(t1), math.cos(t1))
    q = np.array([t1, t2, params.d0 - pz, t1 + t2 - phi])
    if check_limits:
        check_joint_limits(q, params, what=f"x = {[px, py, pz, phi]}")
    return q


def check_joint_limits(q: np.ndarray, params: ScaraParams, what: str = "q", tol: float = 0.0) -> None:
    """Raise ``ValueError`` naming the first joint of ``q`` outside its range (widened by ``tol``)."""
    for i, (v, lo, hi) in enumerate(zip(q, params.joint_lower, params.joint_upper, strict=True)):
        if not lo - tol <= v <= hi + tol:
            raise ValueError(f"{what} needs {JOINT_NAMES[i]} = {v:.6g} outside its range [{lo:.6g}, {hi:.6g}]")
