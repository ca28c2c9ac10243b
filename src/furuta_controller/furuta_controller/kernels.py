"""Scalar kernels of the controller side shared by the classes and the fast runner."""

from __future__ import annotations

import math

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
                            gain: float, dead_band: float) -> float:
    """The command that makes a drive of gain ``gain``, first-order lag τ and dead band b give ``u`` [Nm].

    ``v = u + b sgn(u)`` undoes the dead band (a drive that loses b of every torque, and all of
    one within ±b, gives u for v: the dead-zone inverse); then ``u_c = (v + N (v − w)) / g`` with
    ``w`` v low-passed at time constant τ/N (``alpha = exp(−N T / τ)``): ``u_c = (1 + τ s /
    (1 + τ s / N)) v / g``, the drive's inverse ``(1 + τ s) / g`` up to N/(2π τ) Hz. ``state``
    is (w, unused); ``ratio`` 0 (no lag) passes ``v / g`` through. ``w`` starts at 0, where the
    drive starts: the first command is boosted as the drive's own lag needs.
    """
    if u > 0.0:
        u += dead_band
    elif u < 0.0:
        u -= dead_band
    state[0] = alpha * state[0] + (1.0 - alpha) * u
    return (u + ratio * (u - state[0])) / gain


# swing-up parameter vector layout (swingup.SwingUpParams.vector) and phases
(SW_K_LYA, SW_ENERGY_TARGET, SW_K_PROP, SW_PHI_DEAD, SW_EXCITE_TORQUE, SW_EXCITE_ENERGY,
 SW_EXCITE_SPEED, SW_CATCH, SW_RELEASE, SW_ARM_LIMIT, SW_BRAKE_ACCEL) = range(11)
N_SWING = 11
PHASE_EXCITE, PHASE_PUMP, PHASE_BALANCE = 0, 1, 2
PHASE_NAMES = ('excite', 'pump', 'balance')
# swing-up state layout: phase, sign of the excitation, braking at the travel limit (1) or not
SW_PHASE, SW_SIGN, SW_BRAKING = 0, 1, 2


@njit
def new_swing_state(balancing: bool = False) -> np.ndarray:
    """The swing-up state vector (SW_* layout) at the start: excite (or balance), sign +1, no brake."""
    return np.array([float(PHASE_BALANCE if balancing else PHASE_EXCITE), 1.0, 0.0])


@njit
def wrapped(theta: float) -> float:
    """θ in (−π, π] [rad]; 0 upright."""
    return math.atan2(math.sin(theta), math.cos(theta))


@njit
def swing_energy(theta: float, theta_dot: float, dv: np.ndarray) -> float:
    """E of eq. 3.1, ``½ C1 θ̇² + C2 g (1 + cos θ)`` [J]: 0 hanging at rest, 2 C2 g upright."""
    return 0.5 * dv[pk.C1] * theta_dot * theta_dot + dv[pk.C2] * dv[pk.G] * (1.0 + math.cos(theta))


@njit
def reaction_compensation(x: np.ndarray, dv: np.ndarray) -> float:
    """M_M,comp of eq. 3.3 [Nm]: the motor torque that makes φ̈ = 0 in eq. 2.25."""
    C1, C2, R, g = dv[pk.C1], dv[pk.C2], dv[pk.R], dv[pk.G]
    phi_dot, theta, theta_dot = x[1], x[2], x[3]
    s, c = math.sin(theta), math.cos(theta)
    return (2.0 * C1 * phi_dot * theta_dot * s * c + C2 * R * theta_dot ** 2 * s
            - C2 * R * phi_dot ** 2 * s * c * c - g * C2 ** 2 / C1 * R * s * c)


@njit
def energy_law_torque(x: np.ndarray, phi_ref: float, dv: np.ndarray, sp: np.ndarray) -> float:
    """M_comp + M_add + M_prop of eqs. 3.3, 3.6, 3.9 and 3.11 (section 3.1.3) [Nm]."""
    theta, theta_dot = x[2], x[3]
    det = inertia_determinant(theta, dv)
    pump = -sp[SW_K_LYA] * (swing_energy(theta, theta_dot, dv) - sp[SW_ENERGY_TARGET]) \
        * theta_dot * math.cos(theta) / det
    return reaction_cancel_torque(x, dv, det) + pump + arm_dead_zone(x[0], phi_ref, sp)


@njit
def inertia_determinant(theta: float, dv: np.ndarray) -> float:
    """The inertia matrix determinant of eqs. 2.25/2.26, ``C1 (C1 sin²θ + C3 + J) − (C2 R cos θ)²``."""
    s, c = math.sin(theta), math.cos(theta)
    return dv[pk.C1] * (dv[pk.C1] * s * s + dv[pk.C3] + dv[pk.J]) - (dv[pk.C2] * dv[pk.R] * c) ** 2


@njit
def reaction_cancel_torque(x: np.ndarray, dv: np.ndarray, det: float) -> float:
    """M_comp of eq. 3.3 plus the centrifugal part of M_add (3.6) [Nm]: the pendulum stops moving the arm.

    ``det`` is :func:`inertia_determinant` at θ = x[2].
    """
    return reaction_compensation(x, dv) - det / (dv[pk.C2] * dv[pk.R]) * x[1] ** 2 * math.sin(x[2])


@njit
def arm_dead_zone(phi: float, phi_ref: float, sp: np.ndarray) -> float:
    """M_prop of eq. 3.11 [Nm]: P control of the arm outside the dead zone ±φ_dead."""
    error = phi_ref - phi
    if error > sp[SW_PHI_DEAD]:
        return sp[SW_K_PROP] * (error - sp[SW_PHI_DEAD])
    if error < -sp[SW_PHI_DEAD]:
        return sp[SW_K_PROP] * (error + sp[SW_PHI_DEAD])
    return 0.0


@njit
def swing_up_step(x: np.ndarray, phi_ref: float, dv: np.ndarray, sp: np.ndarray,
                  state: np.ndarray) -> float:
    """The swing-up torque at state ``x`` [Nm], or NaN once caught (the caller's LQ takes over).

    Phases (``state[SW_PHASE]``): *excite* while E < ``excite_energy`` E0: a bang-bang torque
    ±``excite_torque``, above the arm's breakaway level, in the direction that pumps (the sign of
    θ̇ cos θ, as the pump 3.9 for E < E0; held until |θ̇| exceeds ``excite_speed``, so that noise
    cannot flip it and rest starts it), plus M_prop; *pump*: the energy law; *balance* inside
    ``catch_angle``, back to swing-up outside ``release_angle``.
    """
    theta_up = wrapped(x[2])
    if state[SW_PHASE] == PHASE_BALANCE:
        if abs(theta_up) <= sp[SW_RELEASE]:
            return math.nan
    elif abs(theta_up) < sp[SW_CATCH]:
        state[SW_PHASE] = PHASE_BALANCE
        return math.nan
    excite = swing_energy(x[2], x[3], dv) < sp[SW_EXCITE_ENERGY] * sp[SW_ENERGY_TARGET]
    state[SW_PHASE] = PHASE_EXCITE if excite else PHASE_PUMP
    if sp[SW_ARM_LIMIT] > 0.0:
        # once started, the brake holds until the arm turns back: a brake that let go whenever
        # the stopping distance fit again would chatter with the excitation and let the arm through
        outward = (x[0] - phi_ref) * x[1] > 0.0
        if outward and (state[SW_BRAKING] or must_brake(x[0] - phi_ref, x[1], sp[SW_ARM_LIMIT],
                                                         sp[SW_BRAKE_ACCEL])):
            state[SW_BRAKING] = 1.0
            return arm_brake_torque(x, -math.copysign(sp[SW_BRAKE_ACCEL], x[1]), dv)
        state[SW_BRAKING] = 0.0
    if not excite:
        return energy_law_torque(x, phi_ref, dv, sp)
    if abs(x[3]) > sp[SW_EXCITE_SPEED]:
        state[SW_SIGN] = 1.0 if x[3] * math.cos(x[2]) >= 0.0 else -1.0
    torque = state[SW_SIGN] * sp[SW_EXCITE_TORQUE] + arm_dead_zone(x[0], phi_ref, sp)
    if sp[SW_ARM_LIMIT] > 0.0:  # the pendulum's reaction alone would swing the arm ±1.3 rad
        torque += reaction_cancel_torque(x, dv, inertia_determinant(x[2], dv))
    return torque


@njit
def must_brake(arm_error: float, phi_dot: float, limit: float, accel: float) -> bool:
    """True when the arm, moving away from φ_ref, stops at or beyond ±``limit`` decelerating at ``accel``.

    Stopping distance at constant deceleration a: ``φ̇² / (2 a)`` [rad].
    """
    if arm_error * phi_dot <= 0.0:
        return False
    return abs(arm_error) + phi_dot * phi_dot / (2.0 * accel) >= limit


@njit
def arm_brake_torque(x: np.ndarray, phi_ddot: float, dv: np.ndarray) -> float:
    """The frictionless model's torque for arm acceleration ``phi_ddot`` at state ``x`` [Nm].

    φ̈ of eq. 2.25 is affine in the torque, ``φ̈ = φ̈(0) + b M`` with ``b = C1 / det > 0``: the
    torque is ``(φ̈ − φ̈(0)) / b``, the pendulum's reaction included (as M_comp of eq. 3.3).
    """
    free, _ = pk.accelerations(x[1], x[2], x[3], 0.0, 0.0, dv)
    unit, _ = pk.accelerations(x[1], x[2], x[3], 1.0, 0.0, dv)
    return (phi_ddot - free) / (unit - free)
