"""Series helpers of the residual search.

Derivatives, lags and delays of a signal, how long a residual stays correlated, where its
spectrum peaks, how new a candidate's columns are.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal

from furuta_friction.identify import savgol_window


def smoothed_derivatives(t: np.ndarray, x: np.ndarray,
                         smooth_s: float) -> tuple[np.ndarray, np.ndarray]:
    """First and second derivatives by a cubic Savitzky-Golay filter over about ``smooth_s``."""
    dt = float(np.median(np.diff(t)))
    win = savgol_window(dt, smooth_s, minimum=7)
    return (signal.savgol_filter(x, win, 3, deriv=1, delta=dt),
            signal.savgol_filter(x, win, 3, deriv=2, delta=dt))


def first_order_lag(u: np.ndarray, dt: float, tau: float) -> np.ndarray:
    """``u`` through a first-order lag of time constant τ [s], started at rest at u[0]."""
    a = math.exp(-dt / tau)
    return signal.lfilter([1 - a], [1, -a], u, zi=[a * u[0]])[0]


def delayed(u: np.ndarray, d: int) -> np.ndarray:
    """``u`` delayed by d >= 1 samples, held at u[0] before it starts."""
    return np.r_[np.full(d, u[0]), u[:-d]]


def new_direction(X_base: np.ndarray, cols: np.ndarray) -> float:
    """Fraction of the candidate's columns not already spanned by the model (0: collinear)."""
    if X_base.shape[1] == 0:
        return 1.0
    q, _ = np.linalg.qr(X_base / np.maximum(np.linalg.norm(X_base, axis=0), 1e-300))
    c = cols / np.maximum(np.linalg.norm(cols, axis=0), 1e-300)
    return float(np.min(np.linalg.norm(c - q @ (q.T @ c), axis=0)))


def correlation_length(r: np.ndarray) -> int:
    """Samples until the residual's autocorrelation first falls below 1/e (>= 1)."""
    r = r - r.mean()
    n = len(r)
    if n < 4 or not np.any(r):
        return 1
    f = np.fft.rfft(r, 2 * n)
    acf = np.fft.irfft(f * np.conj(f))[:n]
    acf /= acf[0]
    below = np.flatnonzero(acf < 1 / math.e)
    return int(below[0]) if len(below) else n


def spectrum_peaks(t: np.ndarray, r: np.ndarray, count: int = 3) -> np.ndarray:
    """The frequencies [Hz] of the ``count`` largest peaks of r's Welch spectrum (rows at times t)."""
    dt = float(np.median(np.diff(t)))
    f, p = signal.welch(r, fs=1 / dt, nperseg=min(len(r), 4096))
    idx, _ = signal.find_peaks(p)
    idx = idx[np.argsort(p[idx])[::-1][:count]]
    return f[idx][f[idx] > 0]


def amplitude_phase(c: np.ndarray) -> tuple[float, float]:
    """A, ψ of c0 cos x + c1 sin x = A cos(x − ψ)... returned as A, ψ with A cos(x + ψ)."""
    return float(math.hypot(c[0], c[1])), float(math.atan2(-c[1], c[0]))


def split_blocks(seg, blocks: int = 10) -> tuple:
    """Alternate time blocks: even blocks fit, odd blocks validate (for a single run)."""
    edges = np.linspace(seg.t[0], seg.t[-1] + 1e-12, blocks + 1)
    block = np.clip(np.searchsorted(edges, seg.t, side='right') - 1, 0, blocks - 1)
    return seg.take(block % 2 == 0), seg.take(block % 2 == 1)
