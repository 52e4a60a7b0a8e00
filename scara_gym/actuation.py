"""From the agent's action to the joint torques, for N arms: τ = a·τ_max, or τ = u + r with r = a·ρ·τ_max under an
inner controller u, clipped to the effort limits ±τ_max.

Under a residual headroom h (``residual_headroom``), before the clip, the command u + r is put on ±h·τ_max (exactly)
where it would pass it; where |u| alone is already past h·τ_max, r may only pull the command back. The base's own u
is never cut: its feedback keeps the torque it asks for, the residual gets the headroom the base leaves. Without one
(a bound of +inf) r is added whole, the same bits.

The action a ∈ [−1, 1]⁴ per arm; components outside are clipped and counted. A torque that is not finite (an inner
controller returning NaN) is never handed to MuJoCo, which would zero it silently: the arm's episode ends.
"""

from __future__ import annotations

import math

import numpy as np

from scara_gym.compiled import jit


@jit
def clip_rows(action: np.ndarray, effort: np.ndarray, out: np.ndarray, counts: np.ndarray) -> bool:
    """``action`` (N, 4) clipped to [−1, 1] into ``out[0]`` and τ = a·τ_max into ``out[1]``; per arm in ``counts``
    the components outside and whether one is at ±1; False (and nothing meaningful written) if an entry is not
    finite."""
    for i in range(action.shape[0]):
        count, limit = 0, 0
        for j in range(4):
            v = float(action[i, j])
            if not math.isfinite(v):
                return False
            if v > 1.0 or v < -1.0:
                count += 1
                v = 1.0 if v > 1.0 else -1.0
            out[0, i, j], out[1, i, j] = v, v * effort[j]
            if v == 1.0 or v == -1.0:
                limit = 1
        counts[i, 0], counts[i, 1] = count, limit
    return True


@jit
def within_headroom(u: float, r: float, bound: float) -> float:
    """The command u + r with the residual r cut so that it stays within ±``bound`` (h·τ_max; on it exactly where
    cut); where |u| is already past it, r only toward zero command (dropped if it would push further).
    ``bound`` = +inf: u + r itself."""
    command = u + r
    if command > bound:
        command = bound if u <= bound else (command if r < 0.0 else u)
    elif command < -bound:
        command = -bound if u >= -bound else (command if r > 0.0 else u)
    return command


@jit
def saturate_rows(u: np.ndarray, residual: np.ndarray, bound: np.ndarray, effort: np.ndarray, running: np.ndarray,
                  tau: np.ndarray, applied: np.ndarray, saturated: np.ndarray, failed: np.ndarray,
                  nonfinite: int) -> bool:
    """τ = clip(u + r, ±effort), u + r within its headroom ``bound`` (4,) (:func:`within_headroom`), into ``tau``
    and ``applied`` for the ``running`` arms; an arm whose τ is not finite gets τ = 0, stops running and
    fails with code ``nonfinite``; an arm whose command passes a limit counts one more ``saturated`` step. Is every
    arm still running?"""
    every = True
    for i in range(u.shape[0]):
        if not running[i]:
            every = False
            continue
        finite = True
        for j in range(4):
            tau[i, j] = within_headroom(u[i, j], residual[i, j], bound[j])
            finite = finite and math.isfinite(tau[i, j])
        hit = False
        for j in range(4):
            v = tau[i, j] if finite else 0.0
            if v > effort[j] or v < -effort[j]:
                hit = True
                v = effort[j] if v > effort[j] else -effort[j]
            tau[i, j], applied[i, j] = v, v
        if not finite:
            running[i], failed[i], every = False, nonfinite, False
        elif hit:
            saturated[i] += 1
    return every


_NATIVE_FLOATS = (np.dtype(np.float64), np.dtype(np.float32))  # what the clip kernel is compiled for


def clip(action: object, n: int, effort: np.ndarray, single: bool = False) -> tuple[np.ndarray, ...]:
    """``action`` of n arms ((n, 4); (4,) for the ``single`` env's one arm) checked — ``ValueError`` naming the
    shape or the entry — and clipped: (a (n, 4) float64 in [−1, 1], τ = a·τ_max (n, 4) for the effort limits
    ``effort`` (4,), components outside per arm (n,), a component at ±1 per arm (n,), i.e. τ at its limit)."""
    shape = (4,) if single else (n, 4)
    if type(action) is np.ndarray and action.shape == shape and action.dtype in _NATIVE_FLOATS:
        rows = action.reshape(n, 4)
    else:
        if isinstance(action, str | bytes) or action is None:
            raise ValueError(f"action must be real numbers of shape {shape}, got {action!r}")
        try:
            raw = np.asarray(action)
            if raw.dtype.kind == "c":  # (numpy would drop the imaginary part with a warning)
                raise TypeError("complex")
            rows = np.asarray(raw, dtype=np.float64)
        except (TypeError, ValueError, OverflowError):
            raise ValueError(f"action must be real numbers of shape {shape}, got {action!r}") from None
        if rows.shape != shape:
            raise ValueError(f"action must have shape {shape}, got {rows.shape}")
        rows = rows.reshape(n, 4)
    out, counts = np.empty((2, n, 4)), np.empty((n, 2), dtype=np.int64)
    if not clip_rows(rows, effort, out, counts):
        raise ValueError(f"action must be finite, got {np.asarray(action).tolist()}")
    return out[0], out[1], counts[:, 0], counts[:, 1] != 0


def torques(u: object, n: int) -> np.ndarray:
    """An inner controller's torques ``u`` for n arms as an (n, 4) float64 array ((4,) also for one arm);
    ``ValueError`` if they are not n × 4 real numbers."""
    if type(u) is np.ndarray and u.shape == (n, 4) and u.dtype == np.float64:
        return u
    try:
        arr = np.asarray(u, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"inner controller must return real torques of shape {(n, 4)}, got {u!r}") from None
    if arr.shape != (n, 4) and not (n == 1 and arr.shape == (4,)):
        want = "(4,)" if n == 1 else f"({n}, 4)"
        raise ValueError(f"inner controller must return torques of shape {want}, got {arr.shape}")
    return arr.reshape(n, 4)


def inner_torque(u: object, residual: np.ndarray, bound: np.ndarray, effort: np.ndarray, running: np.ndarray,
                 applied: np.ndarray, saturated: np.ndarray, failed: np.ndarray,
                 nonfinite: int) -> tuple[np.ndarray, bool]:
    """(τ = clip(u + r, ±τ_max) (n, 4), is every arm still running?) for the inner controller's torques ``u`` of the
    ``running`` arms of n (:func:`torques`), r the ``residual`` within its headroom ``bound`` (4,), τ also into their
    rows of ``applied``. An arm whose τ is not finite gets τ = 0, stops running and fails with code ``nonfinite``;
    an arm whose command passes a limit counts one more step in ``saturated``."""
    n = len(running)
    tau = np.empty((n, 4))
    return tau, saturate_rows(torques(u, n), residual, bound, effort, running, tau, applied, saturated, failed,
                              nonfinite)
