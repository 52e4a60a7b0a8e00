"""How much velocity gain a 1 kHz sampled joint loop takes before it oscillates: the procedure behind the adaptive
controller's K_D (docs/baselines.md).

A law τ = … + K_D q̃̇ held over one physics step dt acts on the arm as q̇_{k+1} = q̇_k − dt B(q)⁻¹ K_D q̇_{k−d} (its
fast, velocity part; d the transport delay in steps). Along each eigenvector of dt B⁻¹K_D, with eigenvalue g, that
is v_{k+1} = v_k − g v_{k−d}, stable iff g < 2 sin(π / (2(2d + 1))) (2 without delay: the 2-step chatter of a gain
beyond it). The arm's worst case is the stretched arm (θ2 = 0) without payload, where B⁻¹ is largest.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from scara_gym import dynamics
from scara_gym.params import ScaraParams

#: the θ2 grid of the worst case [rad] (B depends on θ2 only), and the payloads [kg] of the benchmark's range
THETA2 = np.linspace(-math.pi, math.pi, 73)
PAYLOADS = (0.0, 1.0, 3.0, 5.0)


def delayed_loop_bound(delay_steps: int) -> float:
    """The largest g for which v_{k+1} = v_k − g v_{k−d} is stable: 2 sin(π / (2(2d + 1)))."""
    if delay_steps < 0:
        raise ValueError(f"delay_steps must be >= 0, got {delay_steps}")
    return 2.0 * math.sin(math.pi / (2 * (2 * delay_steps + 1)))


def loop_gain(kd: Sequence[float], dt: float, params: ScaraParams | None = None,
              payloads: Sequence[float] = PAYLOADS) -> float:
    """The largest eigenvalue magnitude of dt B(q)⁻¹ K_D over θ2 and ``payloads``, for the gains ``kd``
    [N m s/rad, N s/m] and the period ``dt`` [s]."""
    params = params or ScaraParams()
    k = np.diag(np.asarray(kd, dtype=float))
    worst = 0.0
    for m in payloads:
        p = params.with_payload(m)
        for t2 in THETA2:
            b = dynamics.inertia(np.array([0.0, t2, 0.0, 0.0]), p)
            worst = max(worst, float(np.abs(np.linalg.eigvals(dt * np.linalg.solve(b, k))).max()))
    return worst
