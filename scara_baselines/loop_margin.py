"""How much feedback a 1 kHz sampled joint loop takes before it oscillates: the procedure behind the adaptive
controller's K_D (docs/baselines.md).

The Slotine–Li law's feedback part, linearised about the reference, is u = K_D σ + B̂ Λ q̃̇ (Y π̂ holds B̂ q̈_r and
q̈_r = q̈_d + Λ q̃̇), σ = q̃̇ + Λ q̃. Held over one physics step dt and applied d steps late (transport delay), it acts
on the arm's errors as the semi-implicit Euler step MuJoCo takes:

    q̃̇_{k+1} = q̃̇_k − dt B⁻¹ [(K_D + B̂Λ) q̃̇_{k−d} + K_D Λ q̃_{k−d}],    q̃_{k+1} = q̃_k + dt q̃̇_{k+1}.

The loop is stable iff the spectral radius of that recursion's matrix is below 1. Without position feedback and
for one joint it is v_{k+1} = v_k − g v_{k−d}, stable iff g < 2 sin(π / (2(2d + 1))): 2 without delay (the 2-step
chatter of a gain beyond it), 0.445 at 3 steps. B depends on θ2 only; the worst case is the stretched arm without
payload, where B⁻¹ is largest.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from scara_gym import dynamics
from scara_gym.mjcf import PHYSICS_DT
from scara_gym.params import ScaraParams

#: the θ2 grid of the worst case [rad] (B depends on θ2 only), and the payloads [kg] of the benchmark's range
THETA2 = np.linspace(-math.pi, math.pi, 145)
MARGIN_PAYLOADS = (0.0, 1.0, 3.0, 5.0)


def loop_matrix(b: np.ndarray, b_hat: np.ndarray, kd: Sequence[float], lam: Sequence[float], dt: float,
                delay_steps: int) -> np.ndarray:
    """The matrix A of the delayed sampled loop (module docstring) on the state (q̃_k, q̃̇_k, …, q̃_{k−d}, q̃̇_{k−d}):
    B, B̂ the true and the modelled mass matrix [kg m², kg], K_D, Λ the law's gains, dt [s], d steps of delay."""
    if delay_steps < 0:
        raise ValueError(f"delay_steps must be >= 0, got {delay_steps}")
    n, d = len(kd), delay_steps
    k_d, lam_ = np.diag(np.asarray(kd, dtype=float)), np.diag(np.asarray(lam, dtype=float))
    velocity_gain = dt * np.linalg.solve(b, k_d + b_hat @ lam_)
    position_gain = dt * np.linalg.solve(b, k_d @ lam_)
    a = np.zeros((2 * n * (d + 1), 2 * n * (d + 1)))
    late = slice(2 * n * d, 2 * n * d + n), slice(2 * n * d + n, 2 * n * (d + 1))
    a[n:2 * n, n:2 * n] = np.eye(n)
    a[n:2 * n, late[0]] -= position_gain
    a[n:2 * n, late[1]] -= velocity_gain
    a[:n, :n] = np.eye(n)
    a[:n] += dt * a[n:2 * n]
    for i in range(1, d + 1):  # the shift register of the delay
        a[2 * n * i:2 * n * (i + 1), 2 * n * (i - 1):2 * n * i] = np.eye(2 * n)
    return a


def loop_radius(kd: Sequence[float], lam: Sequence[float], delay_steps: int, dt: float = PHYSICS_DT,
                params: ScaraParams | None = None, payloads: Sequence[float] = MARGIN_PAYLOADS) -> float:
    """The largest spectral radius of :func:`loop_matrix` over θ2 and ``payloads`` [kg] (B̂ = B: the adapted
    model, the worst case of the B̂Λ term): below 1, the loop is stable everywhere."""
    params = params or ScaraParams()
    worst = 0.0
    for m in payloads:
        p = params.with_payload(m)
        for t2 in THETA2:
            b = dynamics.inertia(np.array([0.0, t2, 0.0, 0.0]), p)
            a = loop_matrix(b, b, kd, lam, dt, delay_steps)
            worst = max(worst, float(np.abs(np.linalg.eigvals(a)).max()))
    return worst

