"""What the hardware bridge decides, without rclpy or a serial port: frames in, states and faults out.

:class:`BridgeCore` turns the bytes read from the interface board into the newest measured
state (scaled by :class:`~furuta_hw_bridge.scaling.DeviceScaling`; of several frames read at
once only the newest counts, the rest are counted as skipped, so a backlog cannot become a
standing delay), torques into command frames (u = k_u M clamped to ±u_max), and keeps the
watchdogs: zero torque when commands stop for ``watchdog_ns``, a latched fault when sensor frames
stop (counted from the first check, so a device that never sends trips it too) or the line is
lost. :func:`open_with_retry` waits for a port that appears late. The hw_bridge node owns the
port and the topics.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from typing import TypeVar

from .frames import FLAG_ENABLE, FLAG_WATCHDOG, CommandFrame, FrameParser, SensorFrame, counts_to_volts
from .scaling import DeviceScaling, ThetaSelector

PortT = TypeVar('PortT')


class PortError(RuntimeError):
    """The serial port could not be opened in the time allowed."""


def open_with_retry(open_port: Callable[[], PortT], port: str, wait_s: float, *,
                    retry_s: float = 0.1, clock: Callable[[], float] = time.monotonic,
                    sleep: Callable[[float], None] = time.sleep) -> PortT:
    """``open_port()`` until it succeeds, retried every ``retry_s`` for up to ``wait_s`` [s].

    A USB adapter plugged in after the bridge starts, or an emulator started beside it by the
    same launch file, creates its device a moment later; 0 tries once. Raises
    :class:`PortError` naming the port, the wait and the last error.
    """
    deadline = clock() + wait_s
    while True:
        try:
            return open_port()
        except OSError as exc:  # serial.SerialException is an OSError
            if clock() + retry_s > deadline:
                raise PortError(f'port = {port!r}: could not be opened within port_wait_s = '
                                f'{wait_s:g} s: {exc}') from exc
        sleep(retry_s)


def build_settings(v: dict) -> DeviceScaling:
    """Scaling snapshot of the parameter values ``v``; refusals name the parameter."""
    return dataclasses.replace(DeviceScaling(), k_u=float(v['k_u']), u_max=float(v['u_max']),
                               encoder_counts_per_rev=int(v['encoder_counts_per_rev']))


class BridgeCore:
    """Frame parsing, scaling, command frames, watchdogs and latched faults of one device."""

    def __init__(self, theta_source: str, watchdog_ns: int) -> None:
        self.parser = FrameParser()
        self.theta = ThetaSelector(theta_source)
        self.watchdog_ns = watchdog_ns
        self.frames_skipped = 0
        self.faults: list[str] = []
        self.seq = 0
        self._last_frame_ns: int | None = None
        self._last_command_ns: int | None = None
        self._device_flags = 0
        self._watchdog_armed = False
        self._command_age_ns: int | None = None  # at the last watchdog check
        self.theta_rad = float('nan')  # of the newest frame, for the status

    def fault(self, reason: str) -> None:
        """Latch a fault (kept once) until :meth:`clear`."""
        if reason not in self.faults:
            self.faults.append(reason)

    def clear(self) -> list[str]:
        """Forget the latched faults; one still true comes back at the next watchdog check."""
        cleared, self.faults = self.faults, []
        return cleared

    def newest_state(self, data: bytes, s: DeviceScaling, now_ns: int
                     ) -> tuple[float, float, float, float] | None:
        """(φ, φ̇, θ, θ̇) of the newest sensor frame in ``data`` [rad, rad/s], or None."""
        sensors = [f for f in self.parser.feed(data) if isinstance(f, SensorFrame)]
        if not sensors:
            return None
        # the loop must act on the newest sample: older frames in the same read would only add
        # delay (a backlog never drains when read at the rate it is written)
        self.frames_skipped += len(sensors) - 1
        frame = sensors[-1]
        self._last_frame_ns = now_ns
        self._device_flags = frame.flags
        theta = self.theta_rad = self.theta.select(counts_to_volts(frame.pot_360) * s.pot_360_rad_per_volt,
                                                   counts_to_volts(frame.pot_top) * s.pot_top_rad_per_volt)
        return (s.encoder_to_phi(frame.encoder),
                counts_to_volts(frame.vel_arm) * s.arm_velocity_rad_s_per_volt,
                theta,
                counts_to_volts(frame.vel_pendulum) * s.pendulum_velocity_rad_s_per_volt)

    def command(self, torque_nm: float, s: DeviceScaling, now_ns: int | None = None
                ) -> tuple[CommandFrame, float]:
        """The command frame for ``torque_nm`` and the torque the clamped voltage asks [Nm].

        ``now_ns`` given: a command from the controller, which feeds the command watchdog.
        """
        if now_ns is not None:
            self._last_command_ns, self._command_age_ns = now_ns, 0
        counts, volts = s.torque_to_command(torque_nm)
        return CommandFrame(self.seq, counts, FLAG_ENABLE), volts / s.k_u

    def sent(self) -> None:
        """The last command frame reached the line."""
        self.seq += 1

    def zero_frame(self) -> CommandFrame:
        """A zero-torque frame (shutdown)."""
        return CommandFrame(self.seq, 0, FLAG_ENABLE)

    def watchdog(self, now_ns: int) -> bool:
        """One watchdog check; True when the controller went quiet and zero must be sent.

        Not latched: the next command ends it (:attr:`commands_stopped` says which holds now).
        """
        if not self._watchdog_armed:
            self._watchdog_armed = True
            self._last_frame_ns = now_ns
        if now_ns - self._last_frame_ns > self.watchdog_ns:
            self.fault('no sensor frames')
        self._command_age_ns = None if self._last_command_ns is None else now_ns - self._last_command_ns
        return self.commands_stopped

    @property
    def commands_stopped(self) -> bool:
        """True from a watchdog check that found no command for ``watchdog_ns`` until the next command."""
        return (self._command_age_ns is not None and self._command_age_ns > self.watchdog_ns
                and self._last_command_ns is not None)

    def status(self) -> tuple[list[str], dict[str, str]]:
        """Faults (latched and the device's own) and the counters for /furuta/status."""
        faults = self.faults + (['device watchdog tripped'] if
                                self._device_flags & FLAG_WATCHDOG else [])
        if self.commands_stopped:
            faults.append(f'no /furuta/arm_torque for {self._command_age_ns * 1e-6:.0f} ms (watchdog '
                          f'{self.watchdog_ns * 1e-6:g} ms): torque zero')
        return faults, {'frames_ok': str(self.parser.frames_ok), 'bad_crc': str(self.parser.bad_crc),
                        'frames_skipped': str(self.frames_skipped), 'theta': f'{self.theta_rad:.6g}',
                        'theta_from_top': str(self.theta.using_top).lower()}
