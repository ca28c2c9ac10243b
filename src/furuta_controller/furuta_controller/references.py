"""Reference signals of the test cycles (section 3.2.2, appendix B.2.3).

Each reference gives the arm references (φ_ref, φ̇_ref) as functions of the cycle time t_c [s];
the pendulum references θ_ref, θ̇_ref are zero throughout. All functions take scalars or arrays.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

CYCLES = ('zero', 'step', 'chirp')


@dataclasses.dataclass(frozen=True)
class Reference:
    """A reference for the arm.

    Attributes
    ----------
    kind : str
        ``'zero'``, ``'step'``, ``'chirp'`` or ``'sinusoid'``.
    amplitude : float
        Step height, chirp amplitude A or sinusoid amplitude [rad]; π/4 (45°) for step and chirp.
    period : float
        Step period [s] (10 s: φ_ref = A for the first half of each period, 0 for the second).
    c1, c2 : float
        Chirp coefficients of eq. 3.18, f(t_c) = c1 t_c + c2 (0.0075 1/s², 0 1/s).
    frequency : float
        Sinusoid frequency [Hz].
    ramp_rate : float
        Slope of a ramp added to φ_ref [rad/s] (appendix B.2.3); 0 by default.
    offset : float
        Constant added to φ_ref [rad].
    chirp_restart : float
        The chirp starts again every this many seconds [s] (0: never), as the bench's chirp
        windows of 20 s do one after another.
    """

    kind: str = 'zero'
    amplitude: float = math.pi / 4
    period: float = 10.0
    c1: float = 0.0075
    c2: float = 0.0
    frequency: float = 0.2
    ramp_rate: float = 0.0
    offset: float = 0.0
    chirp_restart: float = 0.0

    def __post_init__(self) -> None:
        """Refuse unknown kinds and non-finite values, naming the field."""
        if self.kind not in CYCLES + ('sinusoid',):
            raise ValueError(f"kind = {self.kind!r}: must be one of zero, step, chirp, sinusoid")
        for field in dataclasses.fields(self):
            if field.name != 'kind' and not math.isfinite(getattr(self, field.name)):
                raise ValueError(f'{field.name} = {getattr(self, field.name)!r}: must be finite')
        if self.period <= 0:
            raise ValueError(f'period = {self.period!r}: must be > 0')
        if self.chirp_restart < 0:
            raise ValueError(f'chirp_restart = {self.chirp_restart!r}: must be >= 0')

    def evaluate(self, t_c: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Return (φ_ref, φ̇_ref) at cycle time t_c [rad, rad/s]."""
        t = np.asarray(t_c, dtype=float)
        if self.kind == 'zero':
            phi, phi_dot = np.zeros_like(t), np.zeros_like(t)
        elif self.kind == 'step':
            high = np.mod(t, self.period) < 0.5 * self.period
            phi, phi_dot = np.where(high, self.amplitude, 0.0), np.zeros_like(t)
        elif self.kind == 'chirp':
            # eq. 3.18 and its derivative 3.19
            if self.chirp_restart > 0:
                t = np.mod(t, self.chirp_restart)
            arg = 2.0 * math.pi * (self.c1 * t + self.c2) * t
            phi = self.amplitude * np.sin(arg)
            phi_dot = (4.0 * math.pi * self.c1 * t + 2.0 * math.pi * self.c2) \
                * self.amplitude * np.cos(arg)
        else:
            w = 2.0 * math.pi * self.frequency
            phi, phi_dot = self.amplitude * np.sin(w * t), self.amplitude * w * np.cos(w * t)
        return phi + self.offset + self.ramp_rate * t, phi_dot + self.ramp_rate

    def state(self, t_c: float) -> np.ndarray:
        """Full reference state (φ_ref, φ̇_ref, 0, 0) at one instant."""
        phi, phi_dot = self.evaluate(t_c)
        return np.array([float(phi), float(phi_dot), 0.0, 0.0])
