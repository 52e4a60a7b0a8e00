"""The zero-phase low-pass of the project (identification's derivatives, ILC's Q filter): a Butterworth run
forward and backward (SciPy's ``filtfilt``): no phase, its squared magnitude."""

from __future__ import annotations

import numpy as np


def butterworth(cutoff: float, dt: float, order: int):
    """(b, a) of a low-pass Butterworth of ``order`` and cut-off ``cutoff`` [Hz] sampled every ``dt`` [s]."""
    from scipy.signal import butter

    return butter(order, cutoff, fs=1.0 / dt)


def zero_phase(x: np.ndarray, cutoff, dt: float, order: int = 2) -> np.ndarray:
    """Q x: each column of ``x`` (n,) or (n, k) filtered forward and backward by a Butterworth of ``order`` and
    cut-off ``cutoff`` [Hz] (one, or one per column) sampled every ``dt`` [s] (``filtfilt``, odd padding)."""
    from scipy.signal import filtfilt

    x = np.asarray(x, dtype=float)
    cols = x.reshape(len(x), -1)
    f = np.broadcast_to(np.asarray(cutoff, dtype=float), (cols.shape[1],))
    out = np.empty_like(cols)
    for i in range(cols.shape[1]):
        b, a = butterworth(float(f[i]), dt, order)
        out[:, i] = filtfilt(b, a, cols[:, i])
    return out.reshape(x.shape)
