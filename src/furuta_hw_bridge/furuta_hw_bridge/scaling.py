"""Units of the device: encoder counts and potentiometer voltages to angles, torque to voltage.

Pure functions (no rclpy, no serial), shared by the bridge node and the device emulator, so the
two sides of the line agree by construction. Defaults describe the interface board of the frame
format (furuta_hw_bridge.frames): a 65536-count arm encoder (resolution 9.6e-5 rad, the o(1e-4)
of section 4.2.3), the 360° pendulum potentiometer over ±10 V for ±π, the upright potentiometer
over ±10 V for ±60° (section 2.1), analog velocity channels of ±10 V for ±20 rad/s (arm) and
±50 rad/s (pendulum), and the motor input ±10 V with u = k_u M (section 4.1).

An encoder board (the reference firmware) drives a DC motor through an H-bridge: a voltage, not a
torque. There the bridge inverts the motor's steady-state equation (armature inductance left out,
its time constant being far below the 1 ms period): M = k_t i and V = R_m i + k_m φ̇, so
V = (R_m / k_t) M + k_m φ̇, where the thesis's amplifier had u = k_u M; R_m / k_t plays k_u's part.
"""

from __future__ import annotations

import dataclasses
import math

from furuta_friction.fields import require_positive_numbers, value_error

from .frames import counts_to_volts, volts_to_counts


@dataclasses.dataclass(frozen=True)
class DeviceScaling:
    """Scale factors of the interface board."""

    encoder_counts_per_rev: int = 65536
    pot_360_rad_per_volt: float = math.pi / 10.0
    pot_top_rad_per_volt: float = (math.pi / 3.0) / 10.0
    arm_velocity_rad_s_per_volt: float = 2.0
    pendulum_velocity_rad_s_per_volt: float = 5.0
    k_u: float = 10.96
    u_max: float = 10.0
    motor_r_ohm: float = 2.6            # H-bridge drive: armature resistance R_m [Ω]
    motor_k_t_nm_per_a: float = 0.24    # torque constant k_t at the arm [Nm/A]
    motor_k_m_v_s_per_rad: float = 0.24  # back-EMF constant k_m at the arm [V s/rad]

    def __post_init__(self) -> None:
        """Refuse non-positive scales, naming the field."""
        require_positive_numbers(self, value_error)

    def encoder_to_phi(self, counts: int) -> float:
        """Arm angle [rad] of encoder counts."""
        return counts * 2.0 * math.pi / self.encoder_counts_per_rev

    def phi_to_encoder(self, phi: float) -> int:
        """Encoder counts of an arm angle (the device side)."""
        return int(round(phi / (2.0 * math.pi) * self.encoder_counts_per_rev))

    def torque_to_command(self, torque_nm: float) -> tuple[int, float]:
        """DAC counts and volts for a torque demand: u = k_u M, clamped to ±u_max (NaN -> 0)."""
        volts = self.k_u * torque_nm if math.isfinite(torque_nm) else 0.0
        volts = max(-self.u_max, min(self.u_max, volts))
        return volts_to_counts(volts), volts

    def hbridge_volts(self, torque_nm: float, phi_dot: float) -> float:
        """Motor voltage for a torque at arm speed ``phi_dot``: V = (R_m / k_t) M + k_m φ̇ [V]."""
        return self.motor_r_ohm / self.motor_k_t_nm_per_a * torque_nm + self.motor_k_m_v_s_per_rad * phi_dot

    def hbridge_torque(self, volts: float, phi_dot: float) -> float:
        """Motor torque of a voltage at arm speed ``phi_dot``: M = k_t (V - k_m φ̇) / R_m [Nm]."""
        return self.motor_k_t_nm_per_a * (volts - self.motor_k_m_v_s_per_rad * phi_dot) / self.motor_r_ohm

    def command_to_torque(self, counts: int) -> float:
        """Motor torque of DAC counts (the device side), M = u / k_u."""
        volts = max(-self.u_max, min(self.u_max, counts_to_volts(counts)))
        return volts / self.k_u


class ThetaSelector:
    """Which potentiometer gives θ (appendix B.2.3): ``'360'``, ``'top'`` or ``'auto'``.

    ``auto`` uses the finer upright potentiometer within ``switch_in`` of upright and returns to
    the 360° one beyond ``switch_out`` (hysteresis: the two readings differ by noise and the
    switching, section 3.1.3, should not chatter).
    """

    def __init__(self, mode: str = 'auto', switch_in: float = 0.5, switch_out: float = 0.7) -> None:
        if mode not in ('360', 'top', 'auto'):
            raise ValueError(f"theta_source = {mode!r}: must be '360', 'top' or 'auto'")
        self.mode = mode
        self.switch_in, self.switch_out = switch_in, switch_out
        self.using_top = mode == 'top'

    def select(self, theta_360: float, theta_top: float) -> float:
        """θ [rad] from the two readings [rad]."""
        if self.mode == '360':
            return theta_360
        if self.mode == 'top':
            return theta_top
        near = abs(math.atan2(math.sin(theta_360), math.cos(theta_360)))
        if self.using_top and near > self.switch_out:
            self.using_top = False
        elif not self.using_top and near < self.switch_in:
            self.using_top = True
        return theta_top if self.using_top else theta_360
