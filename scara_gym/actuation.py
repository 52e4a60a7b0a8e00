"""From the agent's action to the joint torques, for N arms: τ = a·τ_max, or τ = u + a·ρ·τ_max under an inner
controller u, clipped to the effort limits ±τ_max.

The action a ∈ [−1, 1]⁴ per arm; components outside are clipped and counted. A torque that is not finite (an inner
controller returning NaN) is never handed to MuJoCo, which would zero it silently: the arm's episode ends.
"""

from __future__ import annotations

import math

import numpy as np

from scara_gym.tracking import Floats


def actions(action: object, n: int | None = None):
    """``action`` checked: four finite Python floats for one arm (``n=None``), a finite float64 (n, 4) array for n
    arms; else ``ValueError`` naming the shape or the entry."""
    if n is None and type(action) is np.ndarray and action.shape == (4,) and action.dtype.kind == "f":
        a = action.tolist()
        if math.isfinite(a[0] + a[1] + a[2] + a[3]):  # a NaN or an inf anywhere makes the sum non-finite
            return a
    shape = (4,) if n is None else (n, 4)
    if isinstance(action, str | bytes) or action is None:
        raise ValueError(f"action must be real numbers of shape {shape}, got {action!r}")
    try:
        arr = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"action must be real numbers of shape {shape}, got {action!r}") from None
    if arr.shape != shape:
        raise ValueError(f"action must have shape {shape}, got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"action must be finite, got {arr.tolist()}")
    return arr.tolist() if n is None else arr


def clip(a, xp=Floats) -> tuple[object, object]:
    """(the action clipped to [−1, 1], how many components were outside per arm): 4 floats for one arm, or an
    (N, 4) array for N arms (``xp=Arrays``)."""
    return xp.clip_unit(a)


def at_limit(a, xp=Floats) -> object:
    """Per arm: a clipped action component at ±1, i.e. a torque τ = a·τ_max at its effort limit."""
    return xp.at_unit(a)


def inner_torque(u: object, residual, effort, n: int | None = None, xp=Floats) -> tuple:
    """(τ = clip(u + residual, ±τ_max), hit a limit, not finite) for the inner controller's torques ``u``: one
    arm (``n=None``: 4 floats, a bool, a bool) or N arms (``xp=Arrays``: (N, 4), (N,) bool, (N,) bool).
    ``ValueError`` if ``u`` is not 4 (N × 4) real numbers; a non-finite arm gets τ = 0."""
    if n is None and type(u) is list and len(u) == 4 and all(isinstance(v, float) for v in u):
        return xp.saturate(u, residual, effort)  # four floats already (a controller's torque_floats)
    shape = (4,) if n is None else (n, 4)
    try:
        arr = np.asarray(u, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"inner controller must return real torques of shape {shape}, got {u!r}") from None
    if arr.shape != shape and not (n is None and arr.shape == (1, 4)):
        raise ValueError(f"inner controller must return torques of shape {shape}, got {arr.shape}")
    return xp.saturate(arr.reshape(shape).tolist() if n is None else arr, residual, effort)
