"""Scalar kernels of the controller side shared by the classes and the fast runner."""

from __future__ import annotations

import numpy as np

from furuta_friction._jit import njit
from furuta_plant_sim import kernels as pk


@njit
def high_gain_observer_advance(x_hat: np.ndarray, phi: float, theta: float, control: float,
                               H: np.ndarray, dv: np.ndarray, dt: float) -> None:
    """Forward-Euler step of the high-gain observer (section 3.1.3), in place.

    ``x̂+ = x̂ + dt (f0(x̂, u) + H (y - C x̂))`` with f0 the frictionless model 2.25/2.26 and
    ``y = (φ, θ)``.
    """
    e_phi = phi - x_hat[0]
    e_theta = theta - x_hat[2]
    phi_ddot, theta_ddot = pk.accelerations(x_hat[1], x_hat[2], x_hat[3], control, 0.0, dv)
    d0 = x_hat[1] + H[0, 0] * e_phi + H[0, 1] * e_theta
    d1 = phi_ddot + H[1, 0] * e_phi + H[1, 1] * e_theta
    d2 = x_hat[3] + H[2, 0] * e_phi + H[2, 1] * e_theta
    d3 = theta_ddot + H[3, 0] * e_phi + H[3, 1] * e_theta
    x_hat[0] += dt * d0
    x_hat[1] += dt * d1
    x_hat[2] += dt * d2
    x_hat[3] += dt * d3


#: high-frequency gain of the inverse lag, (1 + τ s)/(1 + τ s/N) at N = LEAD_RATIO: the lead
#: stays within N + 1 of the command's noise, and tracks the inverse below N/(2π τ)
LEAD_RATIO = 4.0


@njit
def drive_compensation_step(state: np.ndarray, u: float, alpha: float, ratio: float,
                            gain: float) -> float:
    """The command that makes a drive of gain ``gain`` and first-order lag τ give ``u`` [Nm].

    ``u_c = (u + N (u − w)) / g`` with ``w`` the input low-passed at time constant τ/N
    (``alpha = exp(−N T / τ)``): ``u_c = (1 + τ s / (1 + τ s / N)) u / g``, the drive's inverse
    ``(1 + τ s) / g`` up to N/(2π τ) Hz. ``state`` is (w, unused); ``ratio`` 0
    (no lag) passes ``u / g`` through. ``w`` starts at 0, where the drive starts: the first
    command is boosted as the drive's own lag needs.
    """
    state[0] = alpha * state[0] + (1.0 - alpha) * u
    return (u + ratio * (u - state[0])) / gain
