"""The simulated plant: mechanics, the arm joint's LuGre friction and the unmodelled effects.

Used unchanged by the fast runner (furuta_bench.sim.lockstep) and the plant_sim node; the equations
are the kernels of :mod:`furuta_plant_sim.kernels`.
"""

from __future__ import annotations

import collections
import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from furuta_friction.fields import build_from_mapping, require_finite_numbers
from furuta_friction.params import FrictionParams

from . import kernels
from .model import FurutaParams, PlantParameterError

#: the arm's friction models, as the kernels' ev[FRICTION_ON] codes them
ARM_FRICTION_MODELS = {'lugre': kernels.FRICTION_LUGRE, 'coulomb_tanh': kernels.FRICTION_COULOMB_TANH}


@dataclasses.dataclass(frozen=True)
class PlantEffects:
    """Effects of the plant that no estimator is told about; each off by default.

    Attributes
    ----------
    position_friction_amplitude : float
        A in ``(1 + A cos(n φ + ψ))`` scaling the arm friction [-] (section 4.2.1, 4.3).
    position_friction_harmonic : float
        n [1/rad]; 1 is once per revolution.
    position_friction_phase : float
        ψ [rad].
    friction_drift_rate : float
        r in ``(1 + r t)`` scaling the arm friction [1/s] (section 3.2.1: operation time).
    motor_gain_error : float
        e: the motor delivers ``(1 + e)`` times the torque asked for (an error in k_u, section 4.1).
    actuator_delay : int
        Extra delay of the applied torque [samples].
    actuator_lag : float
        Time constant of a first-order lag of the applied torque [s]; 0 is none.
    pendulum_viscous : float
        Viscous friction of the pendulum joint [Nm s/rad] (M_FP of eq. 2.23).
    pendulum_coulomb : float
        Coulomb friction of the pendulum joint [Nm], regularised over ±pendulum_coulomb_width.
    pendulum_coulomb_width : float
        [rad/s].
    resonance_frequency : float
        Structural mode seen by the θ sensor [Hz] (section 3.1.3: about 250 Hz).
    resonance_damping : float
        Damping ratio ζ of the mode.
    resonance_gain : float
        Excitation of the mode by the motor torque [rad/(s² Nm)]; 0 is off.
    arm_friction : bool
        False removes the arm friction altogether (frictionless plant).
    arm_friction_model : str
        ``'lugre'`` (default): eqs. 3.12/3.13 with the friction parameters' bristles;
        ``'coulomb_tanh'``: ``F_c± tanh(φ̇/ε) + F_v± φ̇`` (ε the parameters' ``coulomb_reg_vel``),
        the friction a rig's closed-loop identification fits (``furuta identify --rig``).
    ripple_amplitude : float
        A_r of a torque ripple / cogging ``A_r sin(n_r φ + ψ_r)`` added to the arm torque [Nm].
    ripple_harmonic : float
        n_r, periods per revolution [1/rad].
    ripple_phase : float
        ψ_r [rad].
    friction_bump_amplitude : float
        a_b in ``(1 + a_b b(φ))`` scaling the arm friction over a span of φ: a local friction spot
        [-]; b is a raised cosine (furuta_friction.kernels.raised_cosine_bump).
    friction_bump_center : float
        Centre c of the spot [rad].
    friction_bump_width : float
        Full span w of the spot [rad]; b is zero outside c ± w/2.
    quadratic_drag : float
        c_d of an aerodynamic drag ``−c_d φ̇ |φ̇|`` on the arm [Nm s²/rad²].
    motor_resistance_ohm, motor_torque_constant, motor_emf_constant : float
        A voltage-driven motor (the QUBE-Servo's): R_m [Ω], k_t [Nm/A], k_m [V s/rad]; 0 (default)
        is a torque-driven one. The drive turns the commanded torque u into the voltage
        ``V = R_m u / k_t`` and the motor gives ``k_t (V − k_m φ̇) / R_m = u − (k_t k_m / R_m) φ̇``:
        the back-EMF brakes the arm as a viscous friction of k_t k_m / R_m [Nm s/rad], which no
        model of the arm's friction is told about (QUBE-Servo 2: 8.4 Ω, 0.042, 0.042: 2.1e-4).
    friction_step_time, friction_step_factor : float
        From ``friction_step_time`` [s] on, the arm friction is ``friction_step_factor`` times
        what it was [-] (1: no step): a sudden change of the forces in a run (section 3.2.1).
        Like the drift it scales the whole friction torque, so in sliding the forces F_c and
        F_s, and with them σ0 z, σ1 and F_v: the adaptive estimator adapts the forces only.
    motor_voltage_offset_v : float
        V_off of a voltage-driven motor's drive [V]: the motor sees ``V + V_off``, a constant
        torque ``k_t V_off / R_m`` on the arm (a rig's amplifier offset; needs the motor's three
        constants).
    drive_dead_time_s : float
        d: the torque applied from ``t`` acts from ``t + d`` on [s], the previous one until then
        (a rig's drive and sampling latency, any fraction of a period; the kernel holds each
        torque over its span).
    arm_spring_nm_per_rad : float
        k_s of a spring on the arm about φ = 0, torque ``−k_s φ`` [Nm/rad] (a rig's encoder cable).
    theta_friction_slope : float
        k_θ: the arm's friction times ``max(0, 1 + k_θ sin θ)`` [-] (the pendulum's tilt loading
        the arm's bearing); no family of the residual search has it, so the tests use it as an
        effect the search was never told about.
    drive_dead_band_nm : float
        A dead band b of the drive [Nm]: the torque it applies is ``a − clip(a, −b, b)`` of the
        torque a it is asked for (after its gain), as an H-bridge that needs a minimum duty
        before the motor turns; applied by the runners' actuator stage with the gain and lag
        (kernels.dead_band), not by FurutaPlant.
    """

    position_friction_amplitude: float = 0.0
    position_friction_harmonic: float = 1.0
    position_friction_phase: float = 0.0
    friction_drift_rate: float = 0.0
    motor_gain_error: float = 0.0
    actuator_delay: int = 0
    actuator_lag: float = 0.0
    pendulum_viscous: float = 0.0
    pendulum_coulomb: float = 0.0
    pendulum_coulomb_width: float = 1e-3
    resonance_frequency: float = 250.0
    resonance_damping: float = 0.02
    resonance_gain: float = 0.0
    arm_friction: bool = True
    arm_friction_model: str = 'lugre'
    ripple_amplitude: float = 0.0
    ripple_harmonic: float = 1.0
    ripple_phase: float = 0.0
    friction_bump_amplitude: float = 0.0
    friction_bump_center: float = 0.0
    friction_bump_width: float = 0.5
    quadratic_drag: float = 0.0
    motor_resistance_ohm: float = 0.0
    motor_torque_constant: float = 0.0
    motor_emf_constant: float = 0.0
    friction_step_time: float = 0.0
    friction_step_factor: float = 1.0
    motor_voltage_offset_v: float = 0.0
    drive_dead_time_s: float = 0.0
    arm_spring_nm_per_rad: float = 0.0
    drive_dead_band_nm: float = 0.0
    theta_friction_slope: float = 0.0

    def __post_init__(self) -> None:
        """Refuse values the plant cannot use, naming the field."""
        if not isinstance(self.arm_friction, bool):
            raise PlantParameterError('arm_friction', self.arm_friction, 'must be true or false')
        delay = self.actuator_delay
        if isinstance(delay, bool) or not isinstance(delay, (int, float)) or not math.isfinite(delay):
            raise PlantParameterError('actuator_delay', delay, 'must be a finite number')
        if self.arm_friction_model not in ARM_FRICTION_MODELS:
            raise PlantParameterError('arm_friction_model', self.arm_friction_model,
                                      f'must be one of {", ".join(ARM_FRICTION_MODELS)}')
        require_finite_numbers(self, PlantParameterError,
                               skip=('arm_friction', 'arm_friction_model', 'actuator_delay'))
        for name in ('actuator_lag', 'pendulum_viscous', 'pendulum_coulomb', 'resonance_gain',
                     'resonance_damping', 'quadratic_drag', 'motor_resistance_ohm',
                     'motor_torque_constant', 'motor_emf_constant', 'friction_step_time',
                     'drive_dead_time_s', 'arm_spring_nm_per_rad', 'drive_dead_band_nm'):
            if getattr(self, name) < 0:
                raise PlantParameterError(name, getattr(self, name), 'must be >= 0')
        for name in ('pendulum_coulomb_width', 'resonance_frequency', 'friction_bump_width',
                     'friction_step_factor'):
            if getattr(self, name) <= 0:
                raise PlantParameterError(name, getattr(self, name), 'must be > 0')
        if not float(self.actuator_delay).is_integer() or self.actuator_delay < 0:
            raise PlantParameterError('actuator_delay', self.actuator_delay,
                                      'must be a whole number of samples >= 0')
        object.__setattr__(self, 'actuator_delay', int(self.actuator_delay))  # 2.0 from YAML -> 2
        if self.position_friction_amplitude <= -1 or self.position_friction_amplitude >= 1:
            raise PlantParameterError('position_friction_amplitude',
                                      self.position_friction_amplitude, 'must be in (-1, 1)')
        motor = ('motor_resistance_ohm', 'motor_torque_constant', 'motor_emf_constant')
        if any(getattr(self, n) for n in motor):
            for name in motor:
                if getattr(self, name) <= 0:
                    raise PlantParameterError(name, getattr(self, name), 'must be > 0 for a '
                                              'voltage-driven motor (all three, or none)')
        if self.motor_voltage_offset_v != 0.0 and self.motor_resistance_ohm == 0.0:
            raise PlantParameterError('motor_voltage_offset_v', self.motor_voltage_offset_v,
                                      'needs a voltage-driven motor (motor_resistance_ohm, '
                                      'motor_torque_constant, motor_emf_constant)')
        if self.friction_bump_amplitude <= -1:
            raise PlantParameterError('friction_bump_amplitude', self.friction_bump_amplitude,
                                      'must be > -1 (friction cannot reverse)')

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> PlantEffects:
        """Build from a mapping; unknown keys are refused by name."""
        return build_from_mapping(cls, values, PlantParameterError, 'plant effect')

    @property
    def vector(self) -> np.ndarray:
        """The kernels' effects vector (furuta_plant_sim.kernels layout)."""
        return np.array([
            self.position_friction_amplitude, self.position_friction_harmonic,
            self.position_friction_phase, self.friction_drift_rate, self.pendulum_viscous,
            self.pendulum_coulomb, self.pendulum_coulomb_width,
            2.0 * math.pi * self.resonance_frequency, self.resonance_damping, self.resonance_gain,
            ARM_FRICTION_MODELS[self.arm_friction_model] if self.arm_friction else 0.0,
            self.ripple_amplitude, self.ripple_harmonic,
            self.ripple_phase, self.friction_bump_amplitude, self.friction_bump_center,
            self.friction_bump_width, self.quadratic_drag, self.back_emf_damping,
            self.friction_step_time, self.friction_step_factor, self.arm_spring_nm_per_rad,
            self.drive_offset_torque, self.theta_friction_slope])

    @property
    def back_emf_damping(self) -> float:
        """k_t k_m / R_m of a voltage-driven motor [Nm s/rad]; 0 for a torque-driven one."""
        if self.motor_resistance_ohm == 0.0:
            return 0.0
        return self.motor_torque_constant * self.motor_emf_constant / self.motor_resistance_ohm

    @property
    def drive_offset_torque(self) -> float:
        """k_t V_off / R_m: the torque of the drive's voltage offset [Nm]; 0 without one."""
        if self.motor_resistance_ohm == 0.0:
            return 0.0
        return self.motor_torque_constant * self.motor_voltage_offset_v / self.motor_resistance_ohm


class FurutaPlant:
    """The pendulum with LuGre friction in the arm joint, integrated sample by sample.

    Parameters
    ----------
    params : FurutaParams
        Mechanics and actuator.
    friction : FrictionParams
        The plant's own arm friction (continuous LuGre, eqs. 1.1-1.4 in the Freidovich form).
    effects : PlantEffects
        Unmodelled effects.
    x0 : sequence of 4 floats
        Initial (φ, φ̇, θ, θ̇); the bristles start relaxed (z_F = 0).
    min_substeps : int
        Fewest integration sub-steps per :meth:`advance` call (kernels.plant_advance adds more
        while the arm slips fast).
    """

    def __init__(self, params: FurutaParams, friction: FrictionParams,
                 effects: PlantEffects | None = None, x0: tuple[float, ...] = (0, 0, 0, 0),
                 min_substeps: int = 1) -> None:
        self.params = params
        self.friction = friction
        self.effects = effects or PlantEffects()
        self.min_substeps = int(min_substeps)
        self.y = np.zeros(kernels.N_PLANT_STATE)
        self.y[:4] = x0
        self.t = 0.0
        self._dv = np.array(params.dynamics_vector)
        self._fv = np.array(friction.vector)
        self._ev = self.effects.vector
        self._work = np.zeros((6, kernels.N_PLANT_STATE))
        # drive dead time: the torque acting now, and those applied but not yet acting (start, Nm)
        self._acting = 0.0
        self._pending: collections.deque[tuple[float, float]] = collections.deque()

    @property
    def state(self) -> np.ndarray:
        """Mechanical state (φ, φ̇, θ, θ̇)."""
        return self.y[:4].copy()

    def reset_state(self, x0: tuple[float, ...]) -> None:
        """Back to ``x0`` with the friction state at zero and no torque acting, as built.

        The time ``t`` runs on.
        """
        self.y[:] = 0.0
        self.y[:4] = x0
        self._acting = 0.0
        self._pending.clear()

    def arm_friction(self) -> float:
        """Friction torque in the arm joint now [Nm]."""
        return kernels.arm_friction(self.y, self.t, self._fv, self._ev)

    def advance(self, motor_torque: float, dt: float) -> int:
        """Integrate over dt with the motor torque M_M applied now [Nm]; returns the sub-steps taken.

        Without a drive dead time the torque is held over dt (ZOH). With one (d), it acts from
        ``t + d``: the span is integrated piecewise, each torque held over its part.
        """
        d = self.effects.drive_dead_time_s
        if d == 0.0:
            n, _ = kernels.plant_advance(self.y, self.t, dt, self.min_substeps, float(motor_torque),
                                         self._dv, self._fv, self._ev, self._work)
            self.t += dt
            return n
        self._pending.append((self.t + d, float(motor_torque)))
        end, n = self.t + dt, 0
        tiny = 1e-9 * dt  # a change this close to a span's edge falls on the edge
        while True:
            if self._pending and self._pending[0][0] <= self.t + tiny:
                self._acting = self._pending.popleft()[1]
                continue
            stop = self._pending[0][0] if self._pending and self._pending[0][0] < end - tiny else end
            m, _ = kernels.plant_advance(self.y, self.t, stop - self.t, self.min_substeps,
                                         self._acting, self._dv, self._fv, self._ev, self._work)
            n += m
            self.t = stop
            if stop == end:
                return n


def load_kernels() -> None:
    """Advance a throwaway plant once, so a node does not pay numba's first call on the loop.

    numba loads even a cached kernel on its first call in a process: 0.30 s for the plant kernel
    (measured in a fresh interpreter; the second call takes 10 µs). The device emulator paid it
    at the release of the pendulum, stalled 0.3 s, then ran the missed periods back to back with
    a stale command, which is how the closed loop through hw_bridge lost the pendulum.
    """
    FurutaPlant(FurutaParams(), FrictionParams(), x0=(0.0, 0.0, 0.1, 0.0)).advance(0.0, 1e-3)
