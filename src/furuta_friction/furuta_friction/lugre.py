"""LuGre friction model (eqs. 1.1-1.5, 3.12-3.17, 5.4) as pure functions.

Two state conventions appear in the thesis and both are used here:

* original form (eqs. 1.1-1.4): bristle deflection ``z`` in rad,
  ``dz/dt = v - σ0 |v|/g(v) z`` and ``F = σ0 z + σ1(v) dz/dt + F_v v``;
* Freidovich form (eqs. 3.12-3.15): ``z_F = σ0 z`` in Nm,
  ``(1/σ0) dz_F/dt = v - |v|/g(v) z_F`` and ``F = z_F + σ1(v) (1/σ0) dz_F/dt + F_v v``.

The Freidovich form is the one carried on the wire (FrictionEstimate.z) because its state has
the magnitude of a torque, which is numerically kinder (section 3.1.4).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from . import kernels
from .params import FrictionParams


def stribeck_level(v: float, p: FrictionParams) -> float:
    """Steady-state friction level g(v) of eq. 3.14 [Nm], asymmetric in the sign of v.

    ``g(v) = F_c± + (F_s± - F_c±) exp(-(v/v_s)²)``; at v = 0 the mean of the two one-sided limits,
    i.e. ``(F_s+ + F_s-)/2``.
    """
    return kernels.stribeck_level(float(v), p.vector)


def damping(v: float, p: FrictionParams) -> float:
    """Velocity-dependent damping σ1(v) = σ1 exp(-|v/v_d|^δ_d) [Nm s/rad] (eq. 5.4; δ_d = 2: 1.4)."""
    return kernels.damping(float(v), p.vector)


def viscous(v: float, p: FrictionParams) -> float:
    """Viscous term F_v± v [Nm] with the coefficient of the direction of motion (eq. 1.2)."""
    return kernels.viscous(float(v), p.vector)


def lugre_force_freidovich(z_nm: float, v: float, p: FrictionParams, extra_rate: float = 0.0) -> float:
    """Friction torque of eq. 3.13 from the Freidovich state [Nm].

    ``extra_rate`` is an observer injection K [rad/s] added to ``(1/σ0) dz_F/dt`` (eq. 5.1), so
    the direct term sees the same state derivative that drives the state.
    """
    return kernels.lugre_force(float(z_nm), float(v), p.vector, float(extra_rate))


def lugre_freidovich_step(z_nm: float, v: float, p: FrictionParams, dt: float,
                          extra_rate: float = 0.0) -> float:
    """Advance the Freidovich state one sample with v (and K) held: eqs. 3.16/3.17 [Nm].

    ``a_k = σ0 |v_k| / g(v_k)``, ``b_k = σ0 (v_k + K_k)``.
    """
    return kernels.lugre_exact_step(float(z_nm), float(v), p.vector, float(dt), float(extra_rate))


def lugre_euler_step(z_nm: float, v: float, p: FrictionParams, dt: float) -> float:
    """Forward-Euler step of eq. 3.12 (the scheme section 3.1.4 warns against) [Nm].

    ``z+ = z + dt σ0 (v - |v|/g(v) z)``; unstable once ``σ0 |v|/g(v) · dt > 2``.
    """
    return kernels.lugre_euler_step(float(z_nm), float(v), p.vector, float(dt))


def lugre_rhs_original(z_rad: float, v: float, p: FrictionParams) -> float:
    """Eq. 1.1 in the original form: ``dz/dt = v - σ0 |v|/g(v) z`` [rad/s]."""
    return v - p.sigma_0 * abs(v) / stribeck_level(v, p) * z_rad


def lugre_force_original(z_rad: float, v: float, p: FrictionParams) -> float:
    """Eq. 1.2 in the original form: ``F = σ0 z + σ1(v) dz/dt + F_v v`` [Nm]."""
    return p.sigma_0 * z_rad + damping(v, p) * lugre_rhs_original(z_rad, v, p) + viscous(v, p)


def steady_state_force(v: np.ndarray | float, p: FrictionParams) -> np.ndarray:
    """Steady-state friction at constant velocity, eq. 4.8: ``g(v) sgn(v) + F_v v`` [Nm]."""
    def at(x: float) -> float:
        coulomb = 0.0 if x == 0.0 else math.copysign(stribeck_level(x, p), x)
        return coulomb + viscous(x, p)

    return _per_velocity(at, v)


def _per_velocity(f: Callable[[float], float], v: np.ndarray | float) -> np.ndarray:
    """Evaluate a scalar kernel function at every velocity of ``v`` (one implementation)."""
    v_arr = np.asarray(v, dtype=float)
    return np.array([f(float(x)) for x in v_arr.ravel()]).reshape(v_arr.shape)


def passivity_bound(p: FrictionParams, side: str = 'pos') -> float:
    """Largest damping that keeps the LuGre map v -> F passive, eq. 1.5 [Nm s/rad].

    Barabanov and Ortega's condition ``1/F_c <= (1/F_s)(1 + F_v/σ1)`` is, solved for σ1,
    ``σ1 <= F_v F_c / (F_s - F_c)`` (infinite when F_s = F_c). The thesis text prints the
    right-hand side with 1/F_c, which would make the condition empty; 1/F_s is the published form.
    """
    f_c = getattr(p, f'F_c_{side}')
    f_s = getattr(p, f'F_s_{side}')
    f_v = getattr(p, f'F_v_{side}')
    if f_s == f_c:
        return math.inf
    return f_v * f_c / (f_s - f_c)


def passivity_report(p: FrictionParams, velocities: np.ndarray) -> dict[str, np.ndarray]:
    """Where eq. 1.5 holds with the velocity-dependent damping σ1(v) in place of σ1.

    Returns the velocity grid, σ1(v), the bound of the direction of each velocity and a boolean
    ``passive`` per velocity. With Table C.2 the condition fails at small |v| (section 4.2.5) and
    holds once σ1(v) has decayed.
    """
    v = np.asarray(velocities, dtype=float)
    sigma1 = _per_velocity(lambda x: damping(x, p), v)
    bound = np.where(v >= 0, passivity_bound(p, 'pos'), passivity_bound(p, 'neg'))
    return {'velocity': v, 'sigma_1_v': sigma1, 'bound': bound, 'passive': sigma1 <= bound}


def dissipativity_report(p: FrictionParams, velocities: np.ndarray) -> dict[str, np.ndarray]:
    """Where the state equation is dissipative: ``0 <= σ1(v) <= 4 σ0 g(v)/|v|`` (section 5.2)."""
    v = np.asarray(velocities, dtype=float)
    sigma1 = _per_velocity(lambda x: damping(x, p), v)
    g = _per_velocity(lambda x: stribeck_level(x, p), v)
    with np.errstate(divide='ignore'):
        bound = np.where(v == 0.0, np.inf, 4.0 * p.sigma_0 * g / np.abs(v))
    return {'velocity': v, 'sigma_1_v': sigma1, 'bound': bound,
            'dissipative': (sigma1 >= 0.0) & (sigma1 <= bound)}
