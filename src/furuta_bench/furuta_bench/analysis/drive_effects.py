"""The drive's nonlinear family on the Furuta rows: a dead band of the command.

A drive with a dead band b (an H-bridge that needs a minimum duty before the motor turns, the
reference firmware's PWM stage below its offset) applies ``u − clip(u, −b, b)`` of the command u:
torques within ±b are lost, larger ones come out b short, whatever their size. It is not a gain
(which scales every command) and it is not friction (it follows the command's sign, not the
velocity's). In the arm row's convention (``y = M_F + (u − applied) − ...``,
:mod:`furuta_bench.analysis.weakform`) it enters as the column ``clip(u, −b, b)`` with
coefficient 1, integrated against the input's quadrature; b is searched on a grid of quantiles
of |u| and refined continuously, its standard error from the profile's curvature
(residual.parameter_std). Importing :mod:`weakform` registers it.
"""

from __future__ import annotations

import numpy as np

from furuta_bench.analysis import residual as rs

#: quantiles of |u| over the fitting runs tried as the band (refined between neighbours)
BAND_QUANTILES = (0.02, 0.05, 0.1, 0.2, 0.3, 0.45, 0.6)


def dead_band_loss(u: np.ndarray, band: float) -> np.ndarray:
    """What a dead band of ``band`` [Nm] takes off the command ``u``: clip(u, −band, band)."""
    return np.clip(u, -band, band)


def _band_grid(segs: list) -> list[float]:
    u = np.abs(np.concatenate([s.signals['u'] for s in segs]))
    values = sorted({float(q) for q in np.quantile(u, BAND_QUANTILES) if q > 0})
    return values or [1e-6]


rs.register(rs.Effect(
    'drive_dead_band', 'a dead band of the drive: u − clip(u, −b, b) applied of the command u',
    lambda s, p: ((), np.zeros((len(s), 0))), applies=lambda k: False, grid=_band_grid,
    weak=lambda s, p: (('dead_band',), dead_band_loss(s.signals['u'], p)[:, None]),
    input_based=True, refine=True, unit_coefficient=True, through_command=True,
    rivals=('motor_gain_error',),
    physical=lambda c, p, m: {'dead_band_nm': float(p)}))
