"""Error measure of the test cycles (section 3.2.3) as pure functions."""

from __future__ import annotations

import numpy as np


def error_matrix(x: np.ndarray, x_ref: np.ndarray) -> np.ndarray:
    """Error matrix Q of eq. 3.20 over a window of n samples.

    ``Q = (1/n) Σ Δx_i Δx_iᵀ`` with ``Δx_i = x_i - x_ref,i`` in the state order of eq. 2.28. The
    thesis prints ``Δxᵀ Δx`` (a scalar) but describes Q as an estimate of the error covariance
    with the squared errors on its diagonal, which is the outer product used here; Q11 is the
    mean squared arm error [rad²].

    Parameters
    ----------
    x, x_ref : array (n, 4)
        States and references over the window.
    """
    dx = np.asarray(x, dtype=float) - np.asarray(x_ref, dtype=float)
    if dx.ndim != 2 or dx.shape[1] != 4:
        raise ValueError(f'x - x_ref: shape {dx.shape} is not (n, 4)')
    if dx.shape[0] == 0:
        raise ValueError('window: no samples')
    return dx.T @ dx / dx.shape[0]


def repeat_statistics(matrices: list[np.ndarray] | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and sample standard deviation (eq. 3.21, 1/(m-1)) of Q over m repeats.

    Returns ``(mean, std)``, each (4, 4); std is NaN for a single repeat.
    """
    stack = np.asarray(matrices, dtype=float)
    if stack.ndim != 3 or stack.shape[1:] != (4, 4) or stack.shape[0] == 0:
        raise ValueError(f'matrices: shape {stack.shape} is not (m, 4, 4) with m >= 1')
    mean = stack.mean(axis=0)
    std = stack.std(axis=0, ddof=1) if stack.shape[0] > 1 else np.full((4, 4), np.nan)
    return mean, std
