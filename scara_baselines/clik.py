"""Closed-loop inverse kinematics (report Chapter 5): joint references from an operational-space path.

Every algorithm integrates with forward Euler at ``dt`` (the report: 1 ms) from an external initial condition
(default: the closed-form IK of x_d(0)), and returns the joint reference (q_d, q̇_d, q̈_d) over [0, t_end] and its
own error history e = x_d − k(q). Purely kinematic: no physics.

- ``inverse``:   q̇ = J_A⁻¹(q)(ẋ_d + K e)                                     K = diag(100, 100, 100, 50)
- ``transpose``: q̇ = J_Aᵀ(q) K e                                             K = diag(2000, 2000, 1000, 100)
- ``pinv``:      q̇ = J_r†(ẋ_r + K e_r) + (I − J_r†J_r) q̇0,  q̇0 = k0 (∂w/∂q)ᵀ, w = sin²θ2,
                 on the relaxed task r = (x, z, φ) (y is left free)              K = diag(100, 100, 50), k0 = 10
- ``second_order``: q̈ = J_A⁻¹(ẍ_d + K_D ė + K_P e − J̇_A q̇)                   K_P = diag(200, 200, 200, 100),
                                                                               K_D = diag(40, 40, 40, 40)
- ``closed_form``: the analytic IK with q̇ = J_A⁻¹ẋ_d, q̈ = J_A⁻¹(ẍ_d − J̇_A q̇) (a reference generator, e ≡ 0).

For the first-order algorithms q̈_d is the backward difference of q̇_d.

**Feed-forward.** With ``feedforward="discrete"`` (default) ẋ_d and ẍ_d in the laws are the forward differences of
the path sampled at dt — what a sampled-data implementation has, and the feed-forward for which forward Euler adds
no lag: the error then obeys the discrete error dynamics exactly. ``feedforward="analytic"`` uses the path's exact
derivatives, the report's literal law; forward Euler then lags by ≈ ẍ_d·dt/(2K) (2.7e-5 rad in φ on the report's
path for the J⁻¹ algorithm).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from scara_gym import kinematics
from scara_gym.compiled import fma, jit
from scara_gym.kinematics import jacobian_dot_qd, jacobian_qd, jacobian_transpose, planar, pose_of, solve_jacobian
from scara_gym.mjcf import PHYSICS_DT
from scara_gym.params import ScaraParams
from scara_gym.trajectory import Trajectory

DT = PHYSICS_DT  #: the CLIK's step and its reference grid [s]: the report's sampling period, the physics step
AFTER_PATH = 10.0  #: the report runs its CLIK simulations 10 s past the 40 s path [s]


@dataclass(frozen=True)
class IKResult:
    """Joint reference and error history of an IK algorithm, on the grid t = k·dt (all arrays (N,) or (N, 4))."""

    name: str
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    x_d: np.ndarray
    error: np.ndarray  #: e = x_d − k(q); the φ component is not wrapped (φ is continuous)
    path_duration: float
    task: tuple[int, ...] = (0, 1, 2, 3)  #: the components of x the algorithm tracks (J†: x, z, φ)

    def index(self, t: float) -> int:
        """Row of the grid point at (or just before) time t [s], clamped to the table."""
        dt = self.t[1] - self.t[0]
        return min(len(self.t) - 1, max(0, int(round(t / dt))))

    @property
    def position_error(self) -> np.ndarray:
        return np.linalg.norm(self.error[:, :3], axis=1)


FEEDFORWARDS = ("discrete", "analytic")


def _setup(traj: Trajectory, params: ScaraParams, dt: float, t_end: float | None, q0, feedforward: str = "discrete"):
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive number of seconds, got {dt}")
    t_end = traj.duration + AFTER_PATH if t_end is None else float(t_end)
    if not t_end > 0:
        raise ValueError(f"t_end must be positive, got {t_end}")
    if feedforward not in FEEDFORWARDS:
        raise ValueError(f"feedforward must be one of {FEEDFORWARDS}, got {feedforward!r}")
    t = dt * np.arange(int(round(t_end / dt)) + 1)
    x, xd, xdd = traj.sample(t)
    if feedforward == "discrete":
        # forward differences of the sampled path: what a 1 kHz implementation sees, and the feed-forward for
        # which forward Euler has no lag of its own (the error obeys the discrete ė + Ke = 0 exactly)
        x_next, _, _ = traj.sample(t + dt)
        xd = (x_next - x) / dt
        x_next2, _, _ = traj.sample(t + 2 * dt)
        xdd = ((x_next2 - x_next) / dt - xd) / dt
    q_init = kinematics.inverse(x[0], params, elbow=traj.elbow) if q0 is None else np.asarray(q0, dtype=float)
    if q_init.shape != (4,) or not np.isfinite(q_init).all():
        raise ValueError(f"q0 must be 4 finite numbers, got {q0!r}")
    return t, x, xd, xdd, q_init


def _result(name, t, x, q, qd, qdd, params, traj, task=(0, 1, 2, 3)) -> IKResult:
    q = np.asarray(q)
    err = x - kinematics.forward(q, params)
    return IKResult(name, t, q, np.asarray(qd), np.asarray(qdd), x, err, traj.duration, tuple(task))


def _backward_difference(qd: np.ndarray, dt: float) -> np.ndarray:
    qdd = np.zeros_like(qd)
    qdd[1:] = np.diff(qd, axis=0) / dt
    return qdd


@jit
def _step(q: tuple, v: tuple, dt: float) -> tuple:
    """q + dt·v (forward Euler), 4 floats."""
    return q[0] + dt * v[0], q[1] + dt * v[1], q[2] + dt * v[2], q[3] + dt * v[3]


@jit
def _clik_first_order(x, xd, k, q0, dt, geom, transpose, qs, qds):
    """The first-order CLIK loops: v = J_A⁻¹(ẋ_d + K e), or v = J_Aᵀ K e (``transpose``), rows into qs, qds."""
    a1, a2, d0 = geom[0], geom[1], geom[2]
    q = (q0[0], q0[1], q0[2], q0[3])
    for i in range(x.shape[0]):
        xe = pose_of(q[0], q[1], q[2], q[3], a1, a2, d0)
        if transpose:
            v = jacobian_transpose(q[0], q[1], (k[0] * (x[i, 0] - xe[0]), k[1] * (x[i, 1] - xe[1]),
                                                k[2] * (x[i, 2] - xe[2]), k[3] * (x[i, 3] - xe[3])), a1, a2)
        else:
            v = solve_jacobian(q[0], q[1], (xd[i, 0] + k[0] * (x[i, 0] - xe[0]), xd[i, 1] + k[1] * (x[i, 1] - xe[1]),
                                            xd[i, 2] + k[2] * (x[i, 2] - xe[2]), xd[i, 3] + k[3] * (x[i, 3] - xe[3])),
                               a1, a2)
        for j in range(4):
            qs[i, j], qds[i, j] = q[j], v[j]
        q = _step(q, v, dt)


@jit
def _clik_second_order(x, xd, xdd, kp, kd, q0, v0, dt, geom, qs, qds, qdds):
    a1, a2, d0 = geom[0], geom[1], geom[2]
    q, v = (q0[0], q0[1], q0[2], q0[3]), (v0[0], v0[1], v0[2], v0[3])
    for i in range(x.shape[0]):
        xe = pose_of(q[0], q[1], q[2], q[3], a1, a2, d0)
        xe_dot = jacobian_qd(q[0], q[1], v, a1, a2)
        jdqd = jacobian_dot_qd(q[0], q[1], v[0], v[1], a1, a2)
        r = (xdd[i, 0] + kd[0] * (xd[i, 0] - xe_dot[0]) + kp[0] * (x[i, 0] - xe[0]) - jdqd[0],
             xdd[i, 1] + kd[1] * (xd[i, 1] - xe_dot[1]) + kp[1] * (x[i, 1] - xe[1]) - jdqd[1],
             xdd[i, 2] + kd[2] * (xd[i, 2] - xe_dot[2]) + kp[2] * (x[i, 2] - xe[2]) - jdqd[2],
             xdd[i, 3] + kd[3] * (xd[i, 3] - xe_dot[3]) + kp[3] * (x[i, 3] - xe[3]) - jdqd[3])
        a = solve_jacobian(q[0], q[1], r, a1, a2)
        for j in range(4):
            qs[i, j], qds[i, j], qdds[i, j] = q[j], v[j], a[j]
        q, v = _step(q, v, dt), _step(v, a, dt)


@jit
def _clik_pinv(x, xd, k, k0, q0, dt, geom, qs, qds):
    """The J† loop on the relaxed task r = (x, z, φ): v = J_r†(ẋ_r + K e_r) + (I − J_r†J_r) k0 (∂w/∂q)ᵀ.

    J_r = [[J11, J12, 0, 0], [0, 0, −1, 0], [1, 1, 0, −1]], so J_r J_rᵀ = [[m, 0, c], [0, 1, 0], [c, 0, 3]] with
    m = J11² + J12², c = J11 + J12, and ∂w/∂q = (0, sin 2θ2, 0, 0). Only the entries that are not structural zeros
    are computed, each with the operations (and the rounding order) numpy's float64 loop had: the products of
    ``J @ J.T`` and ``J_r† @ r`` as BLAS's fused chains (:func:`fma`); (J_r J_rᵀ)⁻¹ as LAPACK's gesv with the identity
    (LU with partial pivoting on column 0, multiplier and back substitution by the pivots' reciprocals); J_r†, J_r†J_r
    and (I − J_r†J_r) q̇0 in plain arithmetic (their other terms are exact zeros and ones).
    """
    a1, a2, d0 = geom[0], geom[1], geom[2]
    q = (q0[0], q0[1], q0[2], q0[3])
    for i in range(x.shape[0]):
        _, _, j11, j12, _, _ = planar(q[0], q[1], a1, a2)
        m, c = fma(j12, j12, j11 * j11), j11 + j12
        # (J_r J_rᵀ)⁻¹ = [[i00, 0, i02], [0, 1, 0], [i20, 0, i22]]
        if abs(m) >= abs(c):
            lm = c * (1.0 / m)  # L's multiplier
            iu = 1.0 / (3.0 - lm * c)  # 1/U22
            i20, i22 = -lm * iu, iu
            i00, i02 = (1.0 - c * i20) * (1.0 / m), -(c * iu) * (1.0 / m)
        else:  # rows 0 and 2 swapped
            lm = m * (1.0 / c)
            iu = 1.0 / (c - lm * 3.0)
            i20, i22 = iu, -lm * iu
            i00, i02 = -(3.0 * iu) * (1.0 / c), (1.0 - 3.0 * i22) * (1.0 / c)
        # J_r† = J_rᵀ (J_r J_rᵀ)⁻¹ = [[p00, 0, p02], [p10, 0, p12], [0, −1, 0], [−i20, 0, −i22]]
        p00, p02 = j11 * i00 + i20, j11 * i02 + i22
        p10, p12 = j12 * i00 + i20, j12 * i02 + i22
        xe = pose_of(q[0], q[1], q[2], q[3], a1, a2, d0)
        r0 = xd[i, 0] + k[0] * (x[i, 0] - xe[0])
        r1 = xd[i, 2] + k[1] * (x[i, 2] - xe[2])
        r2 = xd[i, 3] + k[2] * (x[i, 3] - xe[3])
        # q̇0 = (0, g, 0, 0); (I − J_r†J_r) q̇0 is g times its column 1: −(p_j0 J12 + p_j2) for j = 0, 3, 1 − … for j = 1
        g = k0 * math.sin(2.0 * q[1])
        v = (fma(p02, r2, p00 * r0) + (0.0 - (p00 * j12 + p02)) * g,
             fma(p12, r2, p10 * r0) + (1.0 - (p10 * j12 + p12)) * g,
             -r1,
             fma(-i22, r2, -i20 * r0) + (0.0 - (-i20 * j12 + -i22)) * g)
        for j in range(4):
            qs[i, j], qds[i, j] = q[j], v[j]
        q = _step(q, v, dt)


def _geometry(params: ScaraParams) -> np.ndarray:
    return np.array([params.a1, params.a2, params.d0])


def _gains(gains: Sequence[float]) -> np.ndarray:
    return np.array([float(g) for g in gains], dtype=np.float64)


def inverse(traj: Trajectory, params: ScaraParams, gains: Sequence[float] = (100.0, 100.0, 100.0, 50.0),
            dt: float = DT, t_end: float | None = None, q0=None, feedforward: str = "discrete") -> IKResult:
    """CLIK with the Jacobian inverse (Sect. 5.1): ė + K e = 0."""
    t, x, xd, _, q = _setup(traj, params, dt, t_end, q0, feedforward)
    qs, qd = np.empty((len(t), 4)), np.empty((len(t), 4))
    _clik_first_order(x, xd, _gains(gains), q, dt, _geometry(params), False, qs, qd)
    return _result("clik_inverse", t, x, qs, qd, _backward_difference(qd, dt), params, traj)


def transpose(traj: Trajectory, params: ScaraParams, gains: Sequence[float] = (2000.0, 2000.0, 1000.0, 100.0),
              dt: float = DT, t_end: float | None = None, q0=None) -> IKResult:
    """CLIK with the Jacobian transpose (Sect. 5.2): q̇ = J_Aᵀ K e (no feed-forward, no inversion)."""
    t, x, xd, _, q = _setup(traj, params, dt, t_end, q0)
    qs, qd = np.empty((len(t), 4)), np.empty((len(t), 4))
    _clik_first_order(x, xd, _gains(gains), q, dt, _geometry(params), True, qs, qd)
    return _result("clik_transpose", t, x, qs, qd, _backward_difference(qd, dt), params, traj)


#: Rows of J_A kept by the relaxed task of Sect. 5.3: x, z and φ (y is free).
RELAXED_TASK = (0, 2, 3)


def pseudo_inverse(traj: Trajectory, params: ScaraParams, gains: Sequence[float] = (100.0, 100.0, 50.0),
                   k0: float = 10.0, dt: float = DT, t_end: float | None = None, q0=None,
                   feedforward: str = "discrete") -> IKResult:
    """CLIK with the pseudo-inverse on the relaxed task (x, z, φ) and the dexterity w = sin²θ2 in the null space.

    Default initial condition: the most dexterous configuration (θ2 = ±π/2 on the path's elbow branch) that meets
    the relaxed task at t = 0 — y is free, so the arm starts where the null-space term would take it. (From the
    closed-form IK instead, the fast initial null-space motion costs a 1.6e-5 task-error transient in the first
    0.5 s on the report's path.)
    """
    t, x, xd, _, q = _setup(traj, params, dt, t_end, q0, feedforward)
    if q0 is None:
        q = dexterous_start(x[0], params, traj.elbow, q)
    K = np.asarray(gains, dtype=float)
    if K.shape != (3,):
        raise ValueError(f"gains must hold 3 numbers (x, z, φ), got {gains!r}")
    qs, qds = np.empty((len(t), 4)), np.empty((len(t), 4))
    _clik_pinv(x, xd, K, float(k0), np.asarray(q, dtype=np.float64), dt, _geometry(params), qs, qds)
    return _result(f"clik_pinv(k0={k0:g})", t, x, qs, qds, _backward_difference(qds, dt), params, traj,
                   RELAXED_TASK)


def dexterous_start(x0: np.ndarray, params: ScaraParams, elbow: int, near: np.ndarray) -> np.ndarray:
    """q with θ2 = elbow·π/2 and the given (x, z, φ) of ``x0``; of the two θ1, the one nearest ``near``."""
    t2 = elbow * math.pi / 2
    # a1 cos θ1 + a2 cos(θ1 + θ2) = x  →  R cos(θ1 − α) = x
    ca, sa = params.a1 + params.a2 * math.cos(t2), -params.a2 * math.sin(t2)
    R, alpha = math.hypot(ca, sa), math.atan2(sa, ca)
    if abs(x0[0]) > R:
        return near
    cands = [alpha + s * math.acos(x0[0] / R) for s in (1, -1)]
    t1 = min(cands, key=lambda c: abs(math.remainder(c - near[0], 2 * math.pi)))
    t1 = math.remainder(t1, 2 * math.pi)
    return np.array([t1, t2, params.d0 - x0[2], t1 + t2 - x0[3]])


def second_order(traj: Trajectory, params: ScaraParams, kp: Sequence[float] = (200.0, 200.0, 200.0, 100.0),
                 kd: Sequence[float] = (40.0, 40.0, 40.0, 40.0), dt: float = DT, t_end: float | None = None,
                 q0=None, qd0=None, feedforward: str = "discrete") -> IKResult:
    """Second-order CLIK (Sect. 5.4): ë + K_D ė + K_P e = 0; gives q_d, q̇_d and q̈_d."""
    t, x, xd, xdd, q = _setup(traj, params, dt, t_end, q0, feedforward)
    v = solve_jacobian(q[0], q[1], tuple(xd[0].tolist()), params.a1, params.a2) if qd0 is None else qd0
    qs, qds, qdds = np.empty((len(t), 4)), np.empty((len(t), 4)), np.empty((len(t), 4))
    _clik_second_order(x, xd, xdd, _gains(kp), _gains(kd), q, np.array(v, dtype=np.float64), dt, _geometry(params),
                       qs, qds, qdds)
    return _result("clik_second_order", t, x, qs, qds, qdds, params, traj)


def closed_form(traj: Trajectory, params: ScaraParams, dt: float = DT, t_end: float | None = None) -> IKResult:
    """The analytic IK on the whole grid: a reference generator with no error of its own."""
    t, x, _, _, _ = _setup(traj, params, dt, t_end, None)
    q, qd, qdd = traj.sample_joint(t, params)
    return _result("closed_form", t, x, q, qd, qdd, params, traj)


#: The IK algorithms of the report by name (the evals run them all); each maps (traj, params) to an IKResult.
ALGORITHMS: dict[str, Callable[..., IKResult]] = {
    "clik_inverse": inverse,
    "clik_transpose": transpose,
    "clik_pinv": pseudo_inverse,
    "clik_pinv_k0": lambda traj, params, **kw: pseudo_inverse(traj, params, k0=0.0, **kw),
    "clik_second_order": second_order,
}


_CACHE: dict[tuple, tuple[Trajectory, IKResult]] = {}


def cached_reference(kind: str, traj: Trajectory, params: ScaraParams, t_end: float) -> IKResult:
    """A joint reference (``"clik2"`` or ``"closed_form"``) over [0, t_end], computed once per path and kept.

    The controllers of an evaluation share the 2nd-order CLIK reference of a path instead of integrating it again.
    """
    key = (kind, traj.key, round(t_end, 9), params.a1, params.a2, params.d0)
    hit = _CACHE.get(key)
    if hit is not None:
        return hit[1]
    if kind == "clik2":
        result = second_order(traj, params, t_end=t_end)
    elif kind == "closed_form":
        result = closed_form(traj, params, t_end=t_end)
    else:
        raise ValueError(f"reference must be 'clik2' or 'closed_form', got {kind!r}")
    if len(_CACHE) > 16:
        _CACHE.clear()
    _CACHE[key] = (traj, result)
    return result
