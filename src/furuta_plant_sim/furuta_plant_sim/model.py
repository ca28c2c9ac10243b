"""Furuta pendulum mechanics (section 2.2): equations of motion, linearisation, energy.

State order of eq. 2.28: ``x = (φ, φ̇, θ, θ̇)`` with θ = 0 upright. Torques about the motor axis
in Nm: motor torque M_M, arm friction M_F, pendulum-joint friction M_FP (eq. 2.23).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from furuta_friction.fields import build_from_mapping, require_finite_numbers

from . import kernels

GRAVITY = 9.81  # [m/s²]


class PlantParameterError(ValueError):
    """A plant parameter was refused; names the parameter and the value."""

    def __init__(self, field: str, value: Any, reason: str) -> None:
        self.field = field
        self.value = value
        super().__init__(f'{field} = {value!r}: {reason}')


@dataclasses.dataclass(frozen=True)
class FurutaParams:
    """Mechanical and actuator parameters; defaults are Table C.2 and section 4.1.

    Attributes
    ----------
    R : float
        Arm length l_a [m] (0.254).
    L : float
        Distance of the pendulum mass from the pendulum joint l_p [m] (0.421).
    L2 : float
        Distance of the rod's centre of gravity from the joint l_2 = l_p/2 [m] (0.2105).
    m : float
        Pendulum mass m_p [kg] (0.015).
    m2 : float
        Rod mass m_2 [kg] (0.02).
    J : float
        Arm plus motor inertia about the motor axis [kg m²]; 0.0014 is the department model
        quoted in section 4.1.
    J_P : float or None
        Rod inertia about its centre of gravity [kg m²]. None: a uniform rod of length L,
        ``m2 L² / 12`` (the thesis gives no value).
    k_u : float
        Voltage constant [V/Nm]: the socket voltage for a torque M is ``u = k_u M``, so
        ``M_M = K_M u`` with ``K_M = 1/k_u`` [Nm/V]. Section 4.1 measures k_u = 10 K_uov = 10.96,
        the factor 10 converting dSPACE's normalised output (1 = 10 V) to volts (section 2.2.2).
    u_max : float
        Voltage limit at the socket [V] (±10 V, appendix B.1.4).
    g : float
        Gravity [m/s²].
    """

    R: float = 0.254
    L: float = 0.421
    L2: float = 0.2105
    m: float = 0.015
    m2: float = 0.02
    J: float = 0.0014
    J_P: float | None = None
    k_u: float = 10.96
    u_max: float = 10.0
    g: float = GRAVITY

    def __post_init__(self) -> None:
        """Fill J_P and refuse non-physical values, naming the field."""
        if self.J_P is None:
            object.__setattr__(self, 'J_P', self.m2 * self.L ** 2 / 12.0)
        require_finite_numbers(self, PlantParameterError)
        for field in dataclasses.fields(self):
            if field.name != 'J_P' and getattr(self, field.name) <= 0.0:
                raise PlantParameterError(field.name, getattr(self, field.name), 'must be > 0')
        if self.J_P < 0.0:
            raise PlantParameterError('J_P', self.J_P, 'must be >= 0')
        vector = np.array([self.C1, self.C2, self.C3, self.J, self.R, self.g])
        vector.flags.writeable = False
        object.__setattr__(self, '_dynamics_vector', vector)

    @property
    def dynamics_vector(self) -> np.ndarray:
        """(C1, C2, C3, J, R, g): what eqs. 2.25/2.26 need, for the kernels (read-only)."""
        return self._dynamics_vector

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> FurutaParams:
        """Build from a mapping (e.g. a YAML section); unknown keys are refused by name."""
        return build_from_mapping(cls, values, PlantParameterError, 'plant parameter')

    def as_dict(self) -> dict[str, float]:
        """All parameters as a plain dict."""
        return dataclasses.asdict(self)

    @property
    def C1(self) -> float:
        """Pendulum inertia about its joint, ``m L² + m2 L2² + J_P`` [kg m²] (eq. 2.25)."""
        return self.m * self.L ** 2 + self.m2 * self.L2 ** 2 + self.J_P

    @property
    def C2(self) -> float:
        """First moment of the pendulum, ``m L + m2 L2`` [kg m] (eq. 2.25)."""
        return self.m * self.L + self.m2 * self.L2

    @property
    def C3(self) -> float:
        """Pendulum masses at the arm tip, ``(m + m2) R²`` [kg m²] (eq. 2.25)."""
        return (self.m + self.m2) * self.R ** 2

    @property
    def torque_limit(self) -> float:
        """Largest motor torque the ±u_max socket voltage can ask for, ``u_max / k_u`` [Nm]."""
        return self.u_max / self.k_u

    def torque_to_voltage(self, torque_nm: float) -> float:
        """Socket voltage for a torque demand, ``u = k_u M`` [V] (section 4.1)."""
        return self.k_u * torque_nm

    def voltage_to_torque(self, volts: float) -> float:
        """Motor torque of a socket voltage, ``M_M = u / k_u`` [Nm] (section 2.2.2)."""
        return volts / self.k_u


def determinant(theta: float, p: FurutaParams) -> float:
    """Denominator of eqs. 2.25/2.26, ``C1 (C1 sin²θ + C3 + J) - C2² R² cos²θ`` [kg² m⁴]."""
    s, c = math.sin(theta), math.cos(theta)
    return p.C1 * (p.C1 * s * s + p.C3 + p.J) - (p.C2 * p.R * c) ** 2


def accelerations(x: np.ndarray | tuple[float, ...], motor_torque: float, arm_friction: float,
                  pendulum_friction: float, p: FurutaParams) -> tuple[float, float]:
    """Angular accelerations (φ̈, θ̈) of eqs. 2.25 and 2.26 [rad/s²].

    Parameters
    ----------
    x : sequence of float
        State (φ, φ̇, θ, θ̇) [rad, rad/s].
    motor_torque : float
        M_M [Nm].
    arm_friction : float
        M_F, friction torque opposing the arm [Nm] (enters as ``M_M - M_F``).
    pendulum_friction : float
        M_FP, friction torque in the pendulum joint [Nm].
    p : FurutaParams
        Plant parameters.
    """
    return kernels.accelerations(float(x[1]), float(x[2]), float(x[3]),
                                 float(motor_torque - arm_friction), float(pendulum_friction),
                                 p.dynamics_vector)


def state_derivative(x: np.ndarray, motor_torque: float, arm_friction: float,
                     pendulum_friction: float, p: FurutaParams) -> np.ndarray:
    """``dx/dt`` of the state (φ, φ̇, θ, θ̇) with the torques held (eqs. 2.25, 2.26)."""
    phi_ddot, theta_ddot = accelerations(x, motor_torque, arm_friction, pendulum_friction, p)
    return np.array([x[1], phi_ddot, x[3], theta_ddot])


def linearization(p: FurutaParams) -> tuple[np.ndarray, np.ndarray]:
    """Linear model about the upright equilibrium, eqs. 2.27-2.31.

    Returns ``(A_lin, B_lin)`` with ``dx/dt = A x + B u`` and ``u = (M_M - M_F, -M_FP)``. The
    thesis prints u1 = M_M + M_F in eq. 2.30; with eq. 2.23 (``f1 = M_M - M_F``) it is the net
    arm torque, as here.
    """
    C1, C2, C3, J, R, g = p.C1, p.C2, p.C3, p.J, p.R, p.g
    den = C1 * (C3 + J) - C2 ** 2 * R ** 2
    A = np.array([
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, C2 ** 2 * R * g / den, 0.0],
        [0.0, 0.0, 0.0, 1.0],
        [0.0, 0.0, g * C2 * (C3 + J) / den, 0.0],
    ])
    B = np.array([
        [0.0, 0.0],
        [C1, C2 * R],
        [0.0, 0.0],
        [C2 * R, C3 + J],
    ]) / den
    return A, B


def pendulum_energy(theta: float, theta_dot: float, p: FurutaParams) -> float:
    """Swing-up energy of eq. 3.1, ``E = ½ C1 θ̇² + C2 g (1 + cos θ)`` [J]; 0 hanging at rest.

    Not the energy of the whole pendulum: the arm's rotation is left out (section 3.1.3).
    """
    return 0.5 * p.C1 * theta_dot ** 2 + p.C2 * p.g * (1.0 + math.cos(theta))


def total_energy(x: np.ndarray | tuple[float, ...], p: FurutaParams) -> float:
    """Kinetic plus potential energy of arm and pendulum from the Lagrangian 2.16 [J].

    ``T = ½ (C1 sin²θ + C3 + J) φ̇² - C2 R φ̇ θ̇ cos θ + ½ C1 θ̇²``, ``V = g C2 cos θ``; conserved
    when all torques are zero.
    """
    _, phi_dot, theta, theta_dot = x[0], x[1], x[2], x[3]
    s, c = math.sin(theta), math.cos(theta)
    kinetic = 0.5 * (p.C1 * s * s + p.C3 + p.J) * phi_dot ** 2 \
        - p.C2 * p.R * phi_dot * theta_dot * c + 0.5 * p.C1 * theta_dot ** 2
    return kinetic + p.g * p.C2 * c


def rk4_step(x: np.ndarray, dt: float, motor_torque: float, arm_friction: float,
             pendulum_friction: float, p: FurutaParams) -> np.ndarray:
    """One classical Runge-Kutta step of the mechanics with the torques held over ``dt``.

    For the frictionless plant and for friction given as an input; the plant carrying its own
    LuGre friction integrates the bristle state together with the mechanics (furuta_plant_sim.plant).
    """
    k1 = state_derivative(x, motor_torque, arm_friction, pendulum_friction, p)
    k2 = state_derivative(x + 0.5 * dt * k1, motor_torque, arm_friction, pendulum_friction, p)
    k3 = state_derivative(x + 0.5 * dt * k2, motor_torque, arm_friction, pendulum_friction, p)
    k4 = state_derivative(x + dt * k3, motor_torque, arm_friction, pendulum_friction, p)
    return x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
