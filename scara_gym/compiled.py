"""The one numeric form of the hot loops: Python source compiled by numba, called at N = 1 and at N = 256 alike.

Every formula that runs per step (k(q), J_A, the inverse dynamics, the task's reward and termination, a control
law) is written once as a scalar function over floats decorated with :func:`jit`, and looped over the rows of
(N, …) arrays by a kernel decorated the same way. There is no float twin and no numpy twin: the single env calls
the kernels with N = 1, the vector env with N. Compiled code has no per-call cost of numpy's (≈ 1 µs a call), so
one kernel call at N = 1 costs ≈ 0.3–0.8 µs whatever its length (docs/env.md#speed).

Same bits: the kernels are compiled without fast-math (no reassociation, no fused multiply-add), so each
expression rounds as the same expression on Python floats; ``math.sin``/``cos``/``exp`` are the C library's, as
CPython's ``math`` module uses. The one fused operation is the explicit :func:`fma` (a·b + c rounded once, as
``math.fma`` of Python ≥ 3.13), for a kernel that reproduces a BLAS product bit for bit (the J† CLIK).

Compilation: on the first call of each kernel after install, numba compiles it for this machine (≈ 20 s in all)
and caches the result beside the source (``__pycache__``, or numba's user cache if that is read-only); later
processes load it from there. :func:`announce` says so on stderr once per process while the cache is missing.
numba checks a cached kernel against its own source file only, not against the kernels it calls from other modules:
so at import :func:`refresh` keeps one digest of every source file of the kernels' packages beside their cache and
removes the packages' cached kernels when it changed (an edit, a ``git pull``), before any of them is loaded.
"""

from __future__ import annotations

import hashlib
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import numba
import numba.extending
import numpy as np

F = TypeVar("F", bound=Callable[..., Any])

_PACKAGE_ROOT = Path(__file__).resolve().parent.parent
_KERNEL_PACKAGES = ("scara_gym", "scara_baselines")  #: the packages whose modules hold kernels
_DIGEST = "scara-kernels.digest"
_announced = False


def sources_digest(root: Path = _PACKAGE_ROOT) -> str:
    """SHA-256 of every source file of the kernels' packages (name and content), in a fixed order."""
    h = hashlib.sha256()
    for name in _KERNEL_PACKAGES:
        for path in sorted((root / name).glob("*.py")):
            h.update(f"{name}/{path.name}".encode())
            h.update(path.read_bytes())
    return h.hexdigest()


def refresh(root: Path = _PACKAGE_ROOT) -> None:
    """Remove the packages' cached kernels (``*.nbi``/``*.nbc`` of their modules in ``__pycache__``) when their
    sources' digest differs from the one recorded beside them, then record it; nothing if it cannot write there
    (a read-only install: numba then caches elsewhere)."""
    digest = sources_digest(root)
    for name in _KERNEL_PACKAGES:
        cache = root / name / "__pycache__"
        stamp = cache / _DIGEST
        try:
            if stamp.is_file() and stamp.read_text() == digest:
                continue
            modules = {p.stem for p in (root / name).glob("*.py")}
            for path in [*cache.glob("*.nbi"), *cache.glob("*.nbc")]:
                if path.name.split(".", 1)[0] in modules:
                    path.unlink(missing_ok=True)
            cache.mkdir(exist_ok=True)
            tmp = cache / f"{_DIGEST}.{os.getpid()}.tmp"
            tmp.write_text(digest)
            tmp.replace(stamp)
        except OSError:
            continue


def jit(fn: F) -> F:
    """``fn`` compiled in nopython mode, cached on disk, without fast-math (IEEE rounding of every operation)."""
    return numba.njit(cache=True, nogil=True)(fn)  # type: ignore[return-value]


@numba.extending.intrinsic
def _fma(typingctx, a, b, c):
    sig = numba.types.float64(numba.types.float64, numba.types.float64, numba.types.float64)

    def codegen(context, builder, signature, args):
        return builder.fma(*args)  # llvm.fma.f64: the hardware instruction, or libm's fma without one

    return sig, codegen


@jit
def fma(a: float, b: float, c: float) -> float:
    """a·b + c rounded once (IEEE 754 fusedMultiplyAdd), on every machine: how numpy's OpenBLAS rounds a small product
    on x86-64 with FMA (its kernels sum a0·b0 + a1·b1 + a2·b2 as ``fma(a2, b2, fma(a1, b1, a0 * b0))``)."""
    return _fma(float(a), float(b), float(c))  # type: ignore[call-arg]  # an intrinsic: typed as its typer


def ufunc(fn: Callable[[float], float]) -> np.ufunc:
    """A scalar float64 → float64 ``fn`` as a numpy ufunc (floats and arrays from Python, scalars in kernels)."""
    return numba.vectorize(["float64(float64)"], cache=True)(fn)


def cached(folder: Path) -> bool:
    """Is there a numba cache index for the kernels of ``folder``'s modules (in-tree or in numba's cache dir)?"""
    if any((folder / "__pycache__").glob("*.nbi")):
        return True
    cache_dir = os.environ.get("NUMBA_CACHE_DIR", "")
    return bool(cache_dir) and any(Path(cache_dir).rglob(f"*{folder.name}*.nbi"))


refresh()  # before any kernel module decorates (and may load) a kernel


def announce() -> None:
    """Say once per process, on stderr, that the kernels are being compiled, when no cache of them exists yet."""
    global _announced
    if _announced:
        return
    _announced = True
    if not cached(_PACKAGE_ROOT / "scara_gym"):  # (an env-only user never runs the baselines' kernels)
        print("scara-gym: compiling the simulation kernels for this machine (numba, once after install: "
              "about 20-60 s; later runs load them from the cache)", file=sys.stderr, flush=True)
