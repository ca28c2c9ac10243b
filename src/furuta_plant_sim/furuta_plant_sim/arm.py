"""The arm alone (pendulum detached, section 4.1): identification experiments and unmodelled effects.

``J_arm φ̈ = M_M − M_F`` (eq. 4.1) with continuous LuGre friction M_F (eq. 3.13, the same
kernels as the full plant), driven by one of the experiments of chapter 4:

- ``'torque'``: an open-loop motor moment M_M(t) (ramps 4.2.1, constant moments 4.2.2,
  sub-stiction ramps 4.2.3);
- ``'p_position'``: P control of the arm angle in volts, u = K_p (φ_ref − φ), M_M = u / k_u
  (the natural-frequency experiment of 4.1);
- ``'pi_velocity'``: PI control of the arm velocity to a constant reference (4.2.4).

Effects a real arm has and a rigid body with friction lacks can be switched on (:class:`ArmEffects`),
so the identification and residual tools can be tested on data with an effect nobody told them
about. The loop runs compiled: control at ``T`` (sample and hold), plant sub-steps of ``T/substeps``
(explicit in φ, φ̇ — σ0/J and σ1/J are far below 1/h² and 1/h — and exact exponential steps in z).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from furuta_friction import kernels as fk
from furuta_friction._jit import njit
from furuta_friction.fields import require_finite_numbers
from furuta_friction.params import FrictionParams

from .kernels import quantize

EXPERIMENTS = ('torque', 'p_position', 'pi_velocity')


@dataclasses.dataclass(frozen=True)
class ArmEffects:
    """Effects of a real arm beyond J φ̈ = M_M − M_F (all off by default).

    Attributes
    ----------
    spring_nm_per_rad, spring_zero_rad : a position spring −k (φ − φ_0) (cables) [Nm/rad, rad].
    offset_nm : a constant torque offset [Nm].
    ripple_nm, ripple_per_rev, ripple_phase_rad : torque ripple / cogging A sin(n φ + ψ) [Nm].
    friction_harmonic, friction_per_rev, friction_phase_rad : friction scaled by
        (1 + a cos(n φ + ψ)) (position-dependent friction, section 4.2.1) [-].
    gain_error : the motor delivers (1 + e) times the commanded moment [-].
    lag_s : first-order lag of the motor moment, time constant [s].
    back_emf_nm_s_per_rad : a voltage-driven motor's back-EMF damping k_t k_m / R [Nm s/rad].
    drift_per_s : friction scaled by (1 + r t) (wear, temperature, section 3.2.1) [1/s].
    """

    spring_nm_per_rad: float = 0.0
    spring_zero_rad: float = 0.0
    offset_nm: float = 0.0
    ripple_nm: float = 0.0
    ripple_per_rev: float = 0.0
    ripple_phase_rad: float = 0.0
    friction_harmonic: float = 0.0
    friction_per_rev: float = 0.0
    friction_phase_rad: float = 0.0
    gain_error: float = 0.0
    lag_s: float = 0.0
    back_emf_nm_s_per_rad: float = 0.0
    drift_per_s: float = 0.0

    def __post_init__(self) -> None:
        """Refuse non-finite values and impossible ones, naming the field."""
        require_finite_numbers(self, lambda name, value, reason: ValueError(
            f'effects.{name} = {value!r}: {reason}'))
        for name in ('lag_s', 'back_emf_nm_s_per_rad', 'spring_nm_per_rad'):
            if getattr(self, name) < 0:
                raise ValueError(f'effects.{name} = {getattr(self, name)!r}: must be >= 0')
        if abs(self.friction_harmonic) >= 1 or self.gain_error <= -1:
            raise ValueError('effects.friction_harmonic must be in (-1, 1) and gain_error > -1')

    @property
    def vector(self) -> np.ndarray:
        """Field values in declaration order (the compiled loop's layout)."""
        return np.array([float(getattr(self, f.name)) for f in dataclasses.fields(self)])


@dataclasses.dataclass(frozen=True)
class ArmTape:
    """Samples of an arm experiment at t_k = k T."""

    t: np.ndarray              # [s]
    phi: np.ndarray            # measured (quantised) arm angle [rad]
    phi_dot: np.ndarray        # measured velocity (first-order filter of the true one) [rad/s]
    torque: np.ndarray         # commanded motor moment M_M over [t_k, t_k+1) [Nm]
    voltage: np.ndarray        # the same as the voltage at the socket, k_u M_M [V]
    phi_true: np.ndarray       # [rad]
    phi_dot_true: np.ndarray   # [rad/s]
    friction: np.ndarray       # M_F at t_k [Nm]


@njit
def _arm_friction(y: np.ndarray, pv: np.ndarray, ev: np.ndarray) -> float:
    """M_F at the state y = (φ, φ̇, z, lagged moment, t), with the position and drift scales."""
    scale = (1.0 + ev[12] * y[4]) * (1.0 + ev[6] * math.cos(ev[7] * y[0] + ev[8]))
    return scale * fk.lugre_force(y[2], y[1], pv, 0.0)


@njit
def _arm_advance(y: np.ndarray, m_cmd: float, dt: float, substeps: int, J: float, pv: np.ndarray,
                 ev: np.ndarray) -> None:
    """Advance y = (φ, φ̇, z, lagged moment, t) over dt with the moment m_cmd held (in place)."""
    h = dt / substeps
    for _ in range(substeps):
        if ev[10] > 0.0:
            y[3] += (m_cmd - y[3]) * (1.0 - math.exp(-h / ev[10]))
        else:
            y[3] = m_cmd
        friction = _arm_friction(y, pv, ev)
        phi, v = y[0], y[1]
        motor = (1.0 + ev[9]) * y[3] + ev[2] + ev[3] * math.sin(ev[4] * phi + ev[5]) \
            - ev[0] * (phi - ev[1]) - ev[11] * v
        # z first with v held (exact), then v and φ (semi-implicit Euler)
        y[2] = fk.lugre_exact_step(y[2], v, pv, h, 0.0)
        y[1] = v + h * (motor - friction) / J
        y[0] = phi + h * y[1]
        y[4] += h


@njit
def _arm_loop(n: int, T: float, substeps: int, J: float, k_u: float, u_max: float, mode: int,
              command: np.ndarray, gains: np.ndarray, pv: np.ndarray, ev: np.ndarray, q: float,
              velocity_tau: float, x0: np.ndarray, noise: np.ndarray, out: np.ndarray) -> None:
    y = np.array([x0[0], x0[1], x0[2], 0.0, 0.0])
    v_meas = y[1]
    integ = 0.0
    tmax = u_max / k_u
    for k in range(n):
        phi_m = quantize(y[0], q) + noise[k, 0]
        if velocity_tau > 0.0:
            v_meas += (y[1] - v_meas) * (1.0 - math.exp(-T / velocity_tau))
        else:
            v_meas = y[1]
        v_m = v_meas + noise[k, 1]
        if mode == 0:
            m_cmd = command[k]
        elif mode == 1:
            m_cmd = gains[0] * (command[k] - phi_m) / k_u
        else:
            err = command[k] - v_m
            integ += err * T
            m_cmd = gains[0] * err + gains[1] * integ
        m_cmd = max(-tmax, min(tmax, m_cmd))
        out[k, 0] = phi_m
        out[k, 1] = v_m
        out[k, 2] = m_cmd
        out[k, 3] = y[0]
        out[k, 4] = y[1]
        out[k, 5] = _arm_friction(y, pv, ev)
        _arm_advance(y, m_cmd, T, substeps, J, pv, ev)


class ArmPlant:
    """The arm as a plant to step, for plant_sim with the pendulum detached (same kernel).

    ``state`` is (φ, φ̇, 0, 0): the pendulum angle is reported as upright and still.
    """

    def __init__(self, friction: FrictionParams, *, J_arm: float = 0.0014,
                 effects: ArmEffects | None = None, x0: tuple[float, float] = (0.0, 0.0),
                 substep: float = 1e-5) -> None:
        if not J_arm > 0:
            raise ValueError(f'J_arm = {J_arm!r}: must be > 0')
        self._pv = friction.vector
        self._ev = (effects or ArmEffects()).vector
        self.J_arm = float(J_arm)
        self.substep = float(substep)
        self._y = np.array([float(x0[0]), float(x0[1]), 0.0, 0.0, 0.0])

    @property
    def t(self) -> float:
        """Simulated time [s]."""
        return float(self._y[4])

    @property
    def state(self) -> np.ndarray:
        """(φ, φ̇, θ = 0, θ̇ = 0)."""
        return np.array([self._y[0], self._y[1], 0.0, 0.0])

    def reset_state(self, x0: tuple[float, ...]) -> None:
        """Back to (φ, φ̇) = ``x0[:2]`` with the friction state at zero, as built; the time runs on."""
        self._y[:4] = (float(x0[0]), float(x0[1]), 0.0, 0.0)

    def arm_friction(self) -> float:
        """M_F now [Nm]."""
        return float(_arm_friction(self._y, self._pv, self._ev))

    def advance(self, motor_torque: float, dt: float) -> int:
        """Hold the moment over dt; returns the sub-steps taken."""
        n = max(1, int(math.ceil(dt / self.substep - 1e-9)))
        _arm_advance(self._y, float(motor_torque), float(dt), n, self.J_arm, self._pv, self._ev)
        return n


def simulate_arm(*, experiment: str, command: np.ndarray, friction: FrictionParams,
                 J_arm: float = 0.0014, k_u: float = 10.96, u_max: float = 10.0,
                 gains: tuple[float, float] = (0.0, 0.0), effects: ArmEffects | None = None,
                 quantization: float = 1e-4, velocity_filter_s: float = 1e-3,
                 noise_std: tuple[float, float] = (0.0, 0.0), seed: int = 0, dt: float = 1e-4,
                 substeps: int = 10, x0: tuple[float, float] = (0.0, 0.0)) -> ArmTape:
    """Run one arm experiment; ``command`` has one value per period T = dt.

    Parameters
    ----------
    experiment : ``'torque'`` (command = M_M [Nm]), ``'p_position'`` (command = φ_ref [rad],
        gains = (K_p [V/rad], -)) or ``'pi_velocity'`` (command = φ̇_ref [rad/s],
        gains = (k_p [Nm s/rad], k_i [Nm/rad])).
    friction : the arm's LuGre parameters (Table C.2 by default in FrictionParams).
    J_arm : arm inertia [kg m²] (0.0014, section 4.1).
    quantization : encoder resolution of φ [rad] (1e-4, section 4.2.3; 0 for none).
    velocity_filter_s : time constant of the device's velocity reconstruction [s] (0: exact).
    noise_std : white noise added to (φ, φ̇) measurements [rad, rad/s].
    """
    if experiment not in EXPERIMENTS:
        raise ValueError(f'experiment = {experiment!r}: must be one of {", ".join(EXPERIMENTS)}')
    command = np.ascontiguousarray(command, dtype=float)
    if command.ndim != 1 or not np.all(np.isfinite(command)):
        raise ValueError(f'command: shape {command.shape}, must be a finite 1-D array')
    for name, value in (('J_arm', J_arm), ('k_u', k_u), ('dt', dt)):
        if not value > 0:
            raise ValueError(f'{name} = {value!r}: must be > 0')
    effects = effects or ArmEffects()
    n = len(command)
    rng = np.random.default_rng(seed)
    noise = rng.standard_normal((n, 2)) * np.asarray(noise_std, dtype=float)
    out = np.empty((n, 6))
    x = np.array([x0[0], x0[1], 0.0])
    _arm_loop(n, dt, int(substeps), J_arm, k_u, u_max, EXPERIMENTS.index(experiment), command,
              np.asarray(gains, dtype=float), friction.vector, effects.vector, quantization,
              velocity_filter_s, x, noise, out)
    return ArmTape(t=np.arange(n) * dt, phi=out[:, 0], phi_dot=out[:, 1], torque=out[:, 2],
                   voltage=out[:, 2] * k_u, phi_true=out[:, 3], phi_dot_true=out[:, 4],
                   friction=out[:, 5])


# -- the experiments of chapter 4 as command signals ---------------------------------------------

def triangle_torque(amplitude_nm: float, period_s: float, cycles: int, dt: float) -> np.ndarray:
    """Slow ramps up and down, 0 → +A → −A → 0 per period (Fig. 4.4) [Nm]."""
    t = np.arange(int(round(cycles * period_s / dt))) * dt
    phase = np.mod(t / period_s, 1.0)
    return amplitude_nm * np.where(phase < 0.25, 4 * phase, np.where(
        phase < 0.75, 2 - 4 * phase, 4 * phase - 4))


def ramp_to(level_nm: float, duration_s: float, dt: float) -> np.ndarray:
    """A ramp from 0 to ``level_nm`` over ``duration_s`` (4.2.3) [Nm]."""
    return np.linspace(0.0, level_nm, int(round(duration_s / dt)))


def load_kernels() -> None:
    """Advance a throwaway arm once (numba's first call in a process; see plant.load_kernels)."""
    ArmPlant(FrictionParams()).advance(0.0, 1e-3)
