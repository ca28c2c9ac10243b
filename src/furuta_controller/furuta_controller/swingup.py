"""Swing-up from the pendulum hanging at rest (section 3.1.3, eqs. 3.1-3.11) and the switch to LQ.

The energy law of the thesis is ``M = M_comp + M_add + M_prop``:

* ``M_comp`` (3.3) cancels the pendulum's reaction on the arm (sets φ̈ = 0 in 2.25);
* ``M_add`` (3.6) removes the centrifugal term of 3.4 and adds the energy pump ``M_pump`` (3.9),
  a Lyapunov design for ``V = ½ (E − E0)²`` (3.7, 3.8) with E of 3.1 (0 hanging at rest);
* ``M_prop`` (3.11) keeps the arm near φ_ref outside a dead zone.

From rest the pump is zero (it is ∝ θ̇ cos θ), and near rest its torques are small: below the
arm's stiction the arm does not move at all, so the energy never grows (Table C.2: F_s = 0.019
Nm). Hence a first phase, *excite*, while E < ``excite_energy`` E0: the pump's own direction,
``sgn(θ̇ cos θ)`` (for E < E0, −(E − E0) θ̇ cos θ has that sign), at a fixed level
``excite_torque`` set above the breakaway torque, so the arm slips whatever the friction model
does. At rest the sign is +1; it changes only when |θ̇| exceeds ``excite_speed``, so sensor noise
and an encoder's steps cannot flip it. Each half swing then accelerates the arm in the direction
that feeds the pendulum (dE/dt = θ̇ (C2 R cos θ φ̈ + …), eq. 2.26), and the energy grows by about
the same amount each swing. Above ``excite_energy`` E0 the energy law takes over (*pump*), whose
torques are then large enough to keep the arm slipping.

Switching rule (ours; the thesis leaves it open): hand over to LQ when the pendulum is within
``catch_angle`` of upright (*balance*), back to swing-up outside ``release_angle``: hysteresis,
so a noisy angle near the boundary does not chatter between the two laws.

Travel limit (``arm_limit`` > 0, for a rig with a cable; ours). Without it the arm's travel is
held only by M_prop (3.11): from rest it swings up to ±1.4 rad, most of it the pendulum's
reaction. Angular momentum about the vertical axis, ``(J + C3 + C1 sin²θ) φ̇ − C2 R cos θ θ̇``,
changes only by the torque, so a pendulum swinging through ±π/2 around hanging throws an
unresisted arm by about ``C2 R / (J + C3) · θ`` ≈ 0.4 θ. With a limit:

1. the excitation adds M_comp and the centrifugal part of M_add (as the energy law does), so the
   arm carries only the excitation's own motion, not the reaction;
2. a brake: when the arm moves away from φ_ref and its stopping distance at ``brake_accel``,
   ``φ̇² / (2 a)``, reaches the limit, the torque that gives ``φ̈ = −a sgn φ̇`` by the model (2.25,
   the reaction included) until the arm turns back. It holds once started: a brake that let go
   whenever the stopping distance fitted again chattered with the excitation and let the arm
   through. Friction the model leaves out brakes too, so the arm stops short of the limit.

The brake takes energy from the pendulum when it acts in the pump's direction, so a tight limit
slows the swing-up; docs/swing_up.md gives the limits that still catch (measured).

The law is :func:`furuta_controller.kernels.swing_up_step`, which the compiled runner calls too.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from furuta_plant_sim.model import FurutaParams

from . import kernels as ck
from .lq import LQDesign


def wrap_angle(theta: float) -> float:
    """Angle in (-π, π] [rad]; θ = 0 upright (the kernels' :func:`~furuta_controller.kernels.wrapped`)."""
    return ck.wrapped(float(theta))


@dataclasses.dataclass(frozen=True)
class SwingUpParams:
    """Design constants of the swing-up.

    Attributes
    ----------
    k_lya : float
        Pump gain of eq. 3.9 [kg² m⁴/(J s)], chosen so that the pump saturates far from E0.
    energy_target : float or None
        E0 of eq. 3.7 [J]; None: the upright energy at rest, ``2 C2 g``.
    k_prop : float
        Arm P gain of eq. 3.11 [Nm/rad].
    phi_dead : float
        Half width φ_dead of the dead zone of eq. 3.11 [rad].
    excite_torque : float
        Level of the excitation [Nm], above the arm's breakaway torque (Table C.2 F_s: 0.019).
    excite_energy : float
        The excitation runs while E < excite_energy E0 [-].
    excite_speed : float
        |θ̇| above which the excitation's sign follows the pendulum [rad/s].
    catch_angle, release_angle : float
        Switch to LQ inside ``|θ| < catch_angle``, back to swing-up outside ``release_angle`` [rad].
    arm_limit : float
        Travel limit ±arm_limit around φ_ref during the swing-up [rad]; 0: none (slip rings).
    brake_accel : float
        Deceleration of the brake at the travel limit [rad/s²].
    """

    k_lya: float = 2e-6
    energy_target: float | None = None
    k_prop: float = 0.05
    phi_dead: float = 0.5
    excite_torque: float = 0.025
    excite_energy: float = 0.7
    excite_speed: float = 0.05
    catch_angle: float = 0.3
    release_angle: float = 0.7
    arm_limit: float = 0.0
    brake_accel: float = 60.0

    def __post_init__(self) -> None:
        """Refuse values the law cannot use, naming the field."""
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name == 'energy_target' and value is None:
                continue
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f'{f.name} = {value!r}: must be a finite number >= 0')
        if self.brake_accel <= 0:
            raise ValueError(f'brake_accel = {self.brake_accel!r}: must be > 0')
        if self.release_angle < self.catch_angle:
            raise ValueError(f'release_angle = {self.release_angle!r}: must be >= catch_angle = '
                             f'{self.catch_angle!r}')

    def vector(self, params: FurutaParams) -> np.ndarray:
        """The kernel's parameter vector (kernels.SW_* layout) for the plant ``params``."""
        target = self.energy_target if self.energy_target is not None else 2.0 * params.C2 * params.g
        return np.array([self.k_lya, target, self.k_prop, self.phi_dead, self.excite_torque,
                         self.excite_energy, self.excite_speed, self.catch_angle,
                         self.release_angle, self.arm_limit, self.brake_accel])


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
        self._dv = np.array(params.dynamics_vector)
        self._sp = self.swing.vector(params)
        self.energy_target = float(self._sp[ck.SW_ENERGY_TARGET])
        self._state = ck.new_swing_state()

    @property
    def phase(self) -> str:
        """'excite', 'pump' or 'balance'."""
        return ck.PHASE_NAMES[int(self._state[ck.SW_PHASE])]

    @property
    def balancing(self) -> bool:
        """True while the LQ law holds the pendulum."""
        return self._state[ck.SW_PHASE] == ck.PHASE_BALANCE

    def reset(self, balancing: bool = False) -> None:
        """Start in swing-up (or in balancing) mode."""
        self._state[:] = ck.new_swing_state(balancing)

    def torque(self, x: np.ndarray, x_ref: np.ndarray) -> float:
        """Torque for state x and reference x_ref [Nm], before limiting and compensation."""
        x = np.asarray(x, dtype=float)
        torque = ck.swing_up_step(x, float(x_ref[0]), self._dv, self._sp, self._state)
        if math.isnan(torque):
            return self.lq.torque(np.array([x[0], x[1], wrap_angle(x[2]), x[3]]), x_ref)
        return torque
