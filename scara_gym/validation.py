"""Argument checks shared by the public functions: a clear ``ValueError`` naming the argument."""

from __future__ import annotations

import math
import numbers

import numpy as np


def vec(value: object, name: str, size: int = 4) -> np.ndarray:
    """``value`` as a finite float64 array of shape ``(size,)``, else ``ValueError`` naming ``name``."""
    try:
        if isinstance(value, str | bytes) or value is None:
            raise TypeError(type(value).__name__)
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as exc:  # (an int beyond float64: OverflowError)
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
    """``value`` as a finite positive (or non-negative) float (a real number: not a string or a bool)."""
    if isinstance(value, str | bytes | bool | np.bool_):
        raise ValueError(f"{name} must be a number, got {value!r}")
    try:
        x = float(value)  # type: ignore[arg-type]
    except OverflowError as exc:  # an int beyond float64's range
        raise ValueError(f"{name} must be a finite number, got an integer of {len(str(value))} digits") from exc
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a number, got {value!r}") from exc
    if not math.isfinite(x) or x < 0.0 or (x == 0.0 and not allow_zero):
        raise ValueError(f"{name} must be a finite {'non-negative' if allow_zero else 'positive'} number, got {x}")
    return x


#: The largest seed: numpy's SeedSequence takes any non-negative int, a seed beyond 2**128 says nothing more.
MAX_SEED = 2**128


def is_seed(value: object) -> bool:
    """Is ``value`` a seed: a non-negative int (not a bool) at most :data:`MAX_SEED`?"""
    return isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_) \
        and bool(0 <= value <= MAX_SEED)


def seed(value: object, name: str = "seed") -> int | None:
    """``value`` as a seed (None stays None); ValueError naming ``name`` otherwise."""
    if value is None:
        return None
    if not is_seed(value):
        raise ValueError(f"{name} must be None or a whole number in [0, 2**128], got {value!r}")
    return int(value)  # type: ignore[call-overload]  # (an int, checked above)


def _only_reals(value: object) -> bool:
    """True if ``value`` is a real number or nested lists/tuples/arrays of them (no bool, str, None, complex)."""
    stack = [value]
    while stack:
        v = stack.pop()
        if isinstance(v, np.ndarray):
            if v.dtype.kind == "O":
                stack.extend(v.ravel().tolist())
            elif v.dtype.kind not in "iuf":
                return False
        elif isinstance(v, list | tuple):
            stack.extend(v)
        elif isinstance(v, bool | np.bool_) or not isinstance(v, numbers.Real):
            return False
    return True


def reals(value: object, name: str) -> np.ndarray:
    """``value`` (a number, or a regular nest of sequences/arrays of numbers) as a float64 array.

    Booleans, strings, ``None`` and complex numbers are refused (``True`` is not 1 s, ``"2"`` is not 2 m), as are
    ragged nests and ints too large for a float; NaN and inf pass (check finiteness apart). ``ValueError`` names
    ``name``.
    """
    if not _only_reals(value):
        raise ValueError(f"{name} must hold numbers only (no booleans, strings or None), got {value!r}")
    try:
        return np.array(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ValueError(f"{name} must be a number or a regular array of numbers, got {value!r}") from exc


def real(value: object, name: str) -> float:
    """``value`` as one Python float, refusing what :func:`reals` refuses and anything that is not a scalar."""
    arr = reals(value, name)
    if arr.ndim != 0:
        raise ValueError(f"{name} must be one number, got shape {arr.shape}")
    return float(arr)
