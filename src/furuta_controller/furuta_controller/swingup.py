"""Energy-based swing-up (section 3.1.3, eqs. 3.1-3.11) and its switch to the LQ stabiliser.

The swing-up torque is ``M = M_comp + M_add + M_prop``:

* ``M_comp`` (3.3) cancels the pendulum's reaction on the arm (sets φ̈ = 0 in 2.25);
* ``M_add`` (3.6) removes the centrifugal term of 3.4 and adds the energy pump ``M_pump`` (3.9),
  a Lyapunov design for ``V = ½ (E - E0)²`` (3.7, 3.8);
* ``M_prop`` (3.11) keeps the arm near φ_ref outside a dead zone.

Switching rule (ours; the thesis leaves it open): hand over to LQ when the pendulum is within
``catch_angle`` of upright, and back to swing-up when it leaves ``release_angle`` (hysteresis,
so a noisy angle near the boundary does not chatter between the two laws).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from furuta_plant_sim.model import FurutaParams, determinant, pendulum_energy

from .lq import LQDesign


def wrap_angle(theta: float) -> float:
    """Angle in (-π, π] [rad]; θ = 0 upright."""
    return math.atan2(math.sin(theta), math.cos(theta))


@dataclasses.dataclass(frozen=True)
class SwingUpParams:
    """Design constants of the swing-up.

    Attributes
    ----------
    k_lya : float
        Pump gain of eq. 3.9 [kg² m⁴ / (J s)... chosen so the pump saturates far from E0].
    energy_target : float or None
        E0 of eq. 3.7 [J]; None: the upright energy at rest, ``2 C2 g``.
    k_prop : float
        Arm P gain of eq. 3.11 [Nm/rad].
    phi_dead : float
        Half width φ_dead of the dead zone of eq. 3.11 [rad].
    kick_torque : float
        Torque that starts the swing when the pendulum hangs at rest, where the pump (∝ θ̇ cos θ)
        is zero [Nm].
    catch_angle, release_angle : float
        Switch to LQ inside ``|θ| < catch_angle``, back to swing-up outside ``release_angle`` [rad].
    """

    k_lya: float = 2e-6
    energy_target: float | None = None
    k_prop: float = 0.05
    phi_dead: float = 0.5
    kick_torque: float = 0.05
    catch_angle: float = 0.3
    release_angle: float = 0.7


def compensation_torque(x: np.ndarray, p: FurutaParams) -> float:
    """M_M,comp of eq. 3.3 [Nm]: the motor torque that makes φ̈ = 0 in eq. 2.25."""
    phi_dot, theta, theta_dot = x[1], x[2], x[3]
    s, c = math.sin(theta), math.cos(theta)
    return (2.0 * p.C1 * phi_dot * theta_dot * s * c + p.C2 * p.R * theta_dot ** 2 * s
            - p.C2 * p.R * phi_dot ** 2 * s * c * c - p.g * p.C2 ** 2 / p.C1 * p.R * s * c)


def pump_torque(x: np.ndarray, p: FurutaParams, k_lya: float, energy_target: float) -> float:
    """M_M,pump of eq. 3.9 [Nm]: ``-k_lya (E - E0) θ̇ cos θ / D(θ)``."""
    theta, theta_dot = x[2], x[3]
    energy = pendulum_energy(theta, theta_dot, p)
    return -k_lya * (energy - energy_target) * theta_dot * math.cos(theta) / determinant(theta, p)


def additional_torque(x: np.ndarray, p: FurutaParams, k_lya: float, energy_target: float) -> float:
    """M_M,add of eq. 3.6 [Nm]: centrifugal cancellation plus the pump."""
    phi_dot, theta = x[1], x[2]
    cancel = -determinant(theta, p) / (p.C2 * p.R) * phi_dot ** 2 * math.sin(theta)
    return cancel + pump_torque(x, p, k_lya, energy_target)


def arm_dead_zone_torque(phi: float, phi_ref: float, k_prop: float, phi_dead: float) -> float:
    """M_prop of eq. 3.11 [Nm]: P control of the arm outside the dead zone ±φ_dead."""
    error = phi_ref - phi
    if error > phi_dead:
        return k_prop * (error - phi_dead)
    if error < -phi_dead:
        return k_prop * (error + phi_dead)
    return 0.0


class SwingUpController:
    """Swing-up with the switch to an LQ design; ``torque`` is called once per sample.

    Parameters
    ----------
    params : FurutaParams
        Model used by the swing-up law (perfect knowledge assumed, as in the thesis).
    lq : LQDesign
        Stabiliser used near upright.
    swing : SwingUpParams
        Swing-up constants.
    """

    def __init__(self, params: FurutaParams, lq: LQDesign,
                 swing: SwingUpParams | None = None) -> None:
        self.params = params
        self.lq = lq
        self.swing = swing or SwingUpParams()
        self.energy_target = (self.swing.energy_target if self.swing.energy_target is not None
                              else 2.0 * params.C2 * params.g)
        self.balancing = False

    def reset(self, balancing: bool = False) -> None:
        """Start in swing-up (or in balancing) mode."""
        self.balancing = balancing

    def torque(self, x: np.ndarray, x_ref: np.ndarray) -> float:
        """Torque for state x and reference x_ref [Nm], before limiting and compensation."""
        theta_up = wrap_angle(float(x[2]))
        if self.balancing and abs(theta_up) > self.swing.release_angle:
            self.balancing = False
        elif not self.balancing and abs(theta_up) < self.swing.catch_angle:
            self.balancing = True
        if self.balancing:
            x_lq = np.array([x[0], x[1], theta_up, x[3]], dtype=float)
            return self.lq.torque(x_lq, x_ref)
        s = self.swing
        if abs(x[3]) < 1e-3 and abs(theta_up) > math.pi - 1e-3:
            return s.kick_torque  # hanging at rest: the pump cannot start by itself
        return (compensation_torque(x, self.params)
                + additional_torque(x, self.params, s.k_lya, self.energy_target)
                + arm_dead_zone_torque(float(x[0]), float(x_ref[0]), s.k_prop, s.phi_dead))
