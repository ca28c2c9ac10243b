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
so a noisy angle near the boundary does not chatter between the two laws. The arm's travel is
held only by M_prop (3.11): with Table C.2 it stays within ±1.4 rad from rest, and the LQ law's
catch moves it up to ±1.4 rad more; a rig with a cable needs more than that (not built).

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

    def __post_init__(self) -> None:
        """Refuse values the law cannot use, naming the field."""
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name == 'energy_target' and value is None:
                continue
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f'{f.name} = {value!r}: must be a finite number >= 0')
        if self.release_angle < self.catch_angle:
            raise ValueError(f'release_angle = {self.release_angle!r}: must be >= catch_angle = '
                             f'{self.catch_angle!r}')

    def vector(self, params: FurutaParams) -> np.ndarray:
        """The kernel's parameter vector (kernels.SW_* layout) for the plant ``params``."""
        target = self.energy_target if self.energy_target is not None else 2.0 * params.C2 * params.g
        return np.array([self.k_lya, target, self.k_prop, self.phi_dead, self.excite_torque,
                         self.excite_energy, self.excite_speed, self.catch_angle,
                         self.release_angle])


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
        self._state = np.array([float(ck.PHASE_EXCITE), 1.0])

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
        self._state[:] = (ck.PHASE_BALANCE if balancing else ck.PHASE_EXCITE, 1.0)

    def torque(self, x: np.ndarray, x_ref: np.ndarray) -> float:
        """Torque for state x and reference x_ref [Nm], before limiting and compensation."""
        x = np.asarray(x, dtype=float)
        torque = ck.swing_up_step(x, float(x_ref[0]), self._dv, self._sp, self._state)
        if math.isnan(torque):
            return self.lq.torque(np.array([x[0], x[1], wrap_angle(x[2]), x[3]]), x_ref)
        return torque
