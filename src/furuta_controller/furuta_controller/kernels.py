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
