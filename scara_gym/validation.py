"""Argument checks shared by the public functions: a clear ``ValueError`` naming the argument."""

from __future__ import annotations

import math

import numpy as np


def vec(value: object, name: str, size: int = 4) -> np.ndarray:
    """``value`` as a finite float64 array of shape ``(size,)``, else ``ValueError`` naming ``name``."""
    try:
        if isinstance(value, str | bytes) or value is None:
            raise TypeError(type(value).__name__)
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be an array of {size} numbers, got {value!r}") from exc
    if arr.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def floats4(value: object, name: str) -> tuple[float, float, float, float]:
    """``value`` as four finite Python floats (the hot-path form: plain floats beat small numpy arrays)."""
    if type(value) is np.ndarray and value.shape == (4,) and value.dtype == np.float64:
        a, b, c, d = value.tolist()
        if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(c) and math.isfinite(d)):
            raise ValueError(f"{name} must be finite, got {[a, b, c, d]}")
        return a, b, c, d
    a, b, c, d = vec(value, name, 4).tolist()
    return a, b, c, d


def positive(value: object, name: str, allow_zero: bool = False) -> float:
    """``value`` as a finite positive (or non-negative) float."""
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a number, got {value!r}") from exc
    if not math.isfinite(x) or x < 0.0 or (x == 0.0 and not allow_zero):
        raise ValueError(f"{name} must be a finite {'non-negative' if allow_zero else 'positive'} number, got {x}")
    return x
