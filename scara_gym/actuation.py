"""From the agent's action to the joint torques, for N arms: τ = a·τ_max, or τ = u + a·ρ·τ_max under an inner
controller u, clipped to the effort limits ±τ_max.

The action a ∈ [−1, 1]⁴ per arm; components outside are clipped and counted. A torque that is not finite (an inner
controller returning NaN) is never handed to MuJoCo, which would zero it silently: the arm's episode ends.
"""

from __future__ import annotations

import math

import numpy as np

from scara_gym.compiled import jit


@jit
def _clip_rows(action: np.ndarray, a: np.ndarray, outside: np.ndarray, at_limit: np.ndarray) -> bool:
    """``action`` (N, 4) clipped to [−1, 1] into ``a``, the components outside counted per arm, a component at ±1
    flagged; False (and nothing meaningful written) if an entry is not finite."""
    for i in range(action.shape[0]):
        count, limit = 0, False
        for j in range(4):
            v = float(action[i, j])
            if not math.isfinite(v):
                return False
            if v > 1.0 or v < -1.0:
                count += 1
                v = 1.0 if v > 1.0 else -1.0
            a[i, j] = v
            limit = limit or v == 1.0 or v == -1.0
        outside[i], at_limit[i] = count, limit
    return True


@jit
def _saturate_rows(u: np.ndarray, residual: np.ndarray, effort: np.ndarray, tau: np.ndarray, hit: np.ndarray,
                   bad: np.ndarray) -> None:
    for i in range(u.shape[0]):
        finite = True
        for j in range(4):
            tau[i, j] = u[i, j] + residual[i, j]
            finite = finite and math.isfinite(tau[i, j])
        bad[i], hit[i] = not finite, False
        for j in range(4):
            v = tau[i, j] if finite else 0.0
            if v > effort[j] or v < -effort[j]:
                hit[i] = True
                v = effort[j] if v > effort[j] else -effort[j]
            tau[i, j] = v


def clip(action: object, n: int, single: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``action`` of n arms ((n, 4); (4,) for the ``single`` env's one arm) checked — ``ValueError`` naming the
    shape or the entry — and clipped: (a (n, 4) float64 in [−1, 1], components outside per arm (n,), a component at
    ±1 per arm (n,), i.e. a torque τ = a·τ_max at its effort limit)."""
    shape = (4,) if single else (n, 4)
    if type(action) is np.ndarray and action.shape == shape and action.dtype.kind == "f":
        rows = action.reshape(n, 4)
    else:
        if isinstance(action, str | bytes) or action is None:
            raise ValueError(f"action must be real numbers of shape {shape}, got {action!r}")
        try:
            rows = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"action must be real numbers of shape {shape}, got {action!r}") from None
        if rows.shape != shape:
            raise ValueError(f"action must have shape {shape}, got {rows.shape}")
        rows = rows.reshape(n, 4)
    a, outside, at_limit = np.empty((n, 4)), np.empty(n, dtype=np.int64), np.empty(n, dtype=bool)
    if not _clip_rows(rows, a, outside, at_limit):
        raise ValueError(f"action must be finite, got {np.asarray(action).tolist()}")
    return a, outside, at_limit


def inner_torque(u: object, residual: np.ndarray, effort: np.ndarray, n: int) -> tuple:
    """(τ = clip(u + residual, ±τ_max) (n, 4), a limit hit (n,), not finite (n,): τ = 0) for the inner
    controller's torques ``u`` of n arms ((n, 4); (4,) also for one arm). ``ValueError`` if ``u`` is not n × 4 real
    numbers."""
    if not (type(u) is np.ndarray and u.shape == (n, 4) and u.dtype == np.float64):
        try:
            arr = np.asarray(u, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"inner controller must return real torques of shape {(n, 4)}, got {u!r}") from None
        if arr.shape != (n, 4) and not (n == 1 and arr.shape == (4,)):
            raise ValueError(f"inner controller must return torques of shape {(n, 4)}, got {arr.shape}")
        u = arr.reshape(n, 4)
    tau, hit, bad = np.empty((n, 4)), np.empty(n, dtype=bool), np.empty(n, dtype=bool)
    _saturate_rows(u, residual, effort, tau, hit, bad)
    return tau, hit, bad
