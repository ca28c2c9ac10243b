"""Filters of the command: first-order low-pass (section 3.1.3, "Signal Filtering"), drive correction."""

from __future__ import annotations

import math

import numpy as np

from furuta_friction.params import FrictionParameterError

from .kernels import LEAD_RATIO, drive_compensation_step


class FirstOrderLowPass:
    """``G(s) = 1 / (s/ω_c + 1)``, ω_c = 2π f_c, discretised with the exact pole at T.

    ``y_k = α y_{k-1} + (1 - α) u_k`` with ``α = exp(-ω_c T)``: the pole of G sampled exactly,
    unit static gain, and the current input passed through (no extra sample of delay). The thesis
    filters the control signal at about 250 Hz to keep the structural resonance quiet.

    Parameters
    ----------
    cutoff_hz : float
        Cut-off frequency f_c [Hz], > 0.
    sample_time : float
        T [s], > 0.
    initial : float
        Output before the first sample.
    """

    def __init__(self, cutoff_hz: float, sample_time: float, initial: float = 0.0) -> None:
        for name, value in (('cutoff_hz', cutoff_hz), ('sample_time', sample_time)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise FrictionParameterError(name, value, 'must be a finite number > 0')
        self.cutoff_hz = float(cutoff_hz)
        self.sample_time = float(sample_time)
        self.alpha = self.pole(self.cutoff_hz, self.sample_time)
        self.y = float(initial)

    @staticmethod
    def pole(cutoff_hz: float, sample_time: float) -> float:
        """α = exp(-2π f_c T): the sampled pole; 0 for f_c = 0 (no filtering, y = u)."""
        if cutoff_hz <= 0.0:
            return 0.0
        return math.exp(-2.0 * math.pi * cutoff_hz * sample_time)

    def reset(self, value: float = 0.0) -> None:
        """Set the filter output (and state) to ``value``."""
        self.y = float(value)

    def step(self, u: float) -> float:
        """Filter one sample and return the output."""
        self.y = self.alpha * self.y + (1.0 - self.alpha) * u
        return self.y


class DriveCompensation:
    """The command's correction for the drive the residual search measured: a gain, a lag, a dead band.

    A drive that gives ``g`` times its command through a first-order lag τ and loses a dead band
    b of it (``furuta residual``'s ``motor_gain_error`` ``e = g − 1``, ``input_lag`` τ,
    ``drive_dead_band`` b) gets ``(1 + τ s/(1 + τ s/N)) (u + b sgn u) / g``
    (kernels.drive_compensation_step, N = kernels.LEAD_RATIO). ``gain = 1, lag_s = 0,
    dead_band_nm = 0`` (default) passes the command through.

    Parameters
    ----------
    gain : float
        g [-], > 0.
    lag_s : float
        τ [s], >= 0.
    sample_time : float
        T [s], > 0.
    dead_band_nm : float
        b [Nm], >= 0.
    """

    def __init__(self, gain: float, lag_s: float, sample_time: float, dead_band_nm: float = 0.0) -> None:
        for name, value, lo in (('drive_gain', gain, 0.0), ('drive_lag_s', lag_s, None),
                                ('sample_time', sample_time, 0.0),
                                ('drive_dead_band_nm', dead_band_nm, None)):
            if not (isinstance(value, (int, float)) and math.isfinite(value)
                    and (value > lo if lo is not None else value >= 0)):
                raise FrictionParameterError(name, value, 'must be a finite number '
                                             + ('> 0' if lo is not None else '>= 0'))
        self.gain = float(gain)
        self.dead_band = float(dead_band_nm)
        self.ratio, self.alpha = drive_lead(lag_s, sample_time)
        self._state = np.zeros(2)

    def step(self, u: float) -> float:
        """The command for the torque ``u`` [Nm]."""
        return drive_compensation_step(self._state, float(u), self.alpha, self.ratio, self.gain,
                                       self.dead_band)


def drive_lead(lag_s: float, sample_time: float) -> tuple[float, float]:
    """(N, α) of kernels.drive_compensation_step for a lag τ = ``lag_s``; (0, 0) without a lag."""
    if lag_s <= 0.0:
        return 0.0, 0.0
    return LEAD_RATIO, math.exp(-LEAD_RATIO * sample_time / lag_s)
