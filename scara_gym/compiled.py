"""The one numeric form of the hot loops: Python source compiled by numba, called at N = 1 and at N = 256 alike.

Every formula that runs per step (k(q), J_A, the inverse dynamics, the task's reward and termination, a control
law) is written once as a scalar function over floats decorated with :func:`jit`, and looped over the rows of
(N, …) arrays by a kernel decorated the same way. There is no float twin and no numpy twin: the single env calls
the kernels with N = 1, the vector env with N. Compiled code has no per-call cost of numpy's (≈ 1 µs a call), so
one kernel call at N = 1 costs ≈ 0.3–0.8 µs whatever its length (docs/env.md#speed).

Same bits: the kernels are compiled without fast-math (no reassociation, no fused multiply-add), so each
expression rounds as the same expression on Python floats; ``math.sin``/``cos``/``exp`` are the C library's, as
CPython's ``math`` module uses.

Compilation: on the first call of each kernel after install, numba compiles it for this machine (a few seconds in
all) and caches the result beside the source (``__pycache__``, or numba's user cache if that is read-only); later
processes load it from there. :func:`announce` says so on stderr once per process while the cache is missing.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import numba
import numpy as np

F = TypeVar("F", bound=Callable[..., Any])

_PACKAGE_ROOT = Path(__file__).resolve().parent.parent
_announced = False


def jit(fn: F) -> F:
    """``fn`` compiled in nopython mode, cached on disk, without fast-math (IEEE rounding of every operation)."""
    return numba.njit(cache=True, nogil=True)(fn)  # type: ignore[return-value]


def ufunc(fn: Callable[[float], float]) -> np.ufunc:
    """A scalar float64 → float64 ``fn`` as a numpy ufunc (floats and arrays from Python, scalars in kernels)."""
    return numba.vectorize(["float64(float64)"], cache=True)(fn)


def cached(folder: Path) -> bool:
    """Is there a numba cache index for the kernels of ``folder``'s modules (in-tree or in numba's cache dir)?"""
    if any((folder / "__pycache__").glob("*.nbi")):
        return True
    cache_dir = os.environ.get("NUMBA_CACHE_DIR", "")
    return bool(cache_dir) and any(Path(cache_dir).rglob(f"*{folder.name}*.nbi"))


def announce() -> None:
    """Say once per process, on stderr, that the kernels are being compiled, when no cache of them exists yet."""
    global _announced
    if _announced:
        return
    _announced = True
    folders = [_PACKAGE_ROOT / name for name in ("scara_gym", "scara_baselines")]
    if not all(cached(f) for f in folders):
        print("scara-gym: compiling the simulation kernels for this machine (numba, once after install: "
              "about 20-60 s; later runs load them from the cache)", file=sys.stderr, flush=True)
