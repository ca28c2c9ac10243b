"""What the hardware bridge decides, without rclpy or a serial port: frames in, states and faults out.

:class:`BridgeCore` turns the bytes read from the interface board into the newest measured
state (scaled by :class:`~furuta_hw_bridge.scaling.DeviceScaling`; of several frames read at
once only the newest counts, the rest are counted as skipped, so a backlog cannot become a
standing delay), torques into command frames (u = k_u M clamped to ±u_max), and keeps the
watchdogs: zero torque when commands stop for ``watchdog_ns``, a latched fault when sensor frames
stop (counted from the first check, so a device that never sends trips it too) or the line is
lost. :func:`open_with_retry` waits for a port that appears late; :func:`identify_board` asks
the board what it is (an encoder board answers with an info frame; a thesis-style one does not).
The hw_bridge node owns the port and the topics.

With an encoder board, φ and θ come from counts (θ = π where the board started: hanging), the
velocities from the counts' difference over ``velocity_window_us`` of device time (the board has
no analog velocity channels; the high-gain observer estimates its own), and a torque becomes a
voltage by the motor's equation (DeviceScaling.hbridge_volts) with the newest arm speed.
"""

from __future__ import annotations

import collections
import dataclasses
import math
import time
from collections.abc import Callable
from typing import TypeVar

from .frames import (
    FLAG_ENABLE,
    FLAG_ESTOP,
    FLAG_WATCHDOG,
    PROTOCOL_VERSION,
    CommandFrame,
    EncoderSensorFrame,
    FrameParser,
    InfoFrame,
    InfoRequestFrame,
    SensorFrame,
    VoltageCommandFrame,
    counts_to_volts,
    volts_to_millivolts,
)
from .scaling import DeviceScaling, ThetaSelector

PortT = TypeVar('PortT')


class PortError(RuntimeError):
    """The serial port could not be opened in the time allowed, or its board is not the one asked."""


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


def identify_board(read: Callable[[], bytes], write: Callable[[bytes], object], wait_s: float, *,
                   ask_every_s: float = 0.1, clock: Callable[[], float] = time.monotonic
                   ) -> InfoFrame | None:
    """The board's info frame, or None for a thesis-style board.

    Sends an info request every ``ask_every_s`` (a board that resets when its port opens, as an
    Arduino's does, misses the first ones in its bootloader) until an info frame comes, for up
    to ``wait_s`` [s]. Ten thesis sensor frames (type 0x01) before that end the wait early:
    such a board never answers. ``read`` returns what arrived (it may block briefly).
    Raises ValueError when the board speaks another protocol version.
    """
    parser = FrameParser()
    deadline, next_ask, thesis_frames = clock() + wait_s, clock(), 0
    while (now := clock()) < deadline:
        if now >= next_ask:
            write(InfoRequestFrame().encode())
            next_ask = now + ask_every_s
        for frame in parser.feed(read()):
            if isinstance(frame, InfoFrame):
                if frame.protocol != PROTOCOL_VERSION:
                    raise ValueError(f'board protocol: {frame.protocol}, this bridge speaks '
                                     f'{PROTOCOL_VERSION}')
                return frame
            thesis_frames += isinstance(frame, SensorFrame)
        if thesis_frames >= 10:
            return None
    return None


def select_board(board: str, read: Callable[[], bytes], write: Callable[[bytes], object], wait_s: float,
                 port: str) -> InfoFrame | None:
    """The board as the ``board`` parameter asks: 'thesis' (None), 'encoder' or 'auto'.

    Raises :class:`PortError` naming the port when 'encoder' gets no info frame within
    ``wait_s`` or the board speaks another protocol version.
    """
    if board == 'thesis':
        return None
    try:
        info = identify_board(read, write, wait_s)
    except ValueError as exc:
        raise PortError(f'port = {port!r}: {exc}') from None
    if board == 'encoder' and info is None:
        raise PortError(f'board = encoder: no info frame from {port!r} within info_wait_s = {wait_s:g} s')
    return info


def build_settings(v: dict) -> DeviceScaling:
    """Scaling snapshot of the parameter values ``v``; refusals name the parameter."""
    return dataclasses.replace(DeviceScaling(), k_u=float(v['k_u']), u_max=float(v['u_max']),
                               encoder_counts_per_rev=int(v['encoder_counts_per_rev']),
                               motor_r_ohm=float(v['motor_r_ohm']),
                               motor_k_t_nm_per_a=float(v['motor_k_t']),
                               motor_k_m_v_s_per_rad=float(v['motor_k_m']))


def board_description(board: InfoFrame | None) -> str:
    """One line on the board, for the log and /furuta/status."""
    if board is None:
        return 'thesis-style (potentiometers, ±10 V amplifier input)'
    major, minor, patch = board.firmware_version
    return (f'encoder board, firmware {major}.{minor}.{patch}, {board.arm_counts_per_rev} / '
            f'{board.pendulum_counts_per_rev} counts per revolution (arm / pendulum), supply '
            f'{board.supply_mv / 1e3:g} V, {board.rate_hz} Hz, watchdog {board.watchdog_ms} ms')


class BridgeCore:
    """Frame parsing, scaling, command frames, watchdogs and latched faults of one device."""

    def __init__(self, theta_source: str, watchdog_ns: int, board: InfoFrame | None = None,
                 velocity_window_us: int = 5000) -> None:
        self.board = board
        self.velocity_window_us = velocity_window_us
        # encoder board: (device time unwrapped [µs], its raw value, arm counts, pendulum counts)
        # (2048 samples: the longest window, 100 ms, at up to 20 kHz)
        self._samples: collections.deque[tuple[int, int, int, int]] = collections.deque(maxlen=2048)
        self.phi_dot = 0.0  # newest arm speed [rad/s]: the H-bridge's back-EMF term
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
        kind = SensorFrame if self.board is None else EncoderSensorFrame
        sensors = [f for f in self.parser.feed(data) if isinstance(f, kind)]
        if not sensors:
            return None
        # the loop must act on the newest sample: older frames in the same read would only add
        # delay (a backlog never drains when read at the rate it is written)
        self.frames_skipped += len(sensors) - 1
        frame = sensors[-1]
        self._last_frame_ns = now_ns
        self._device_flags = frame.flags
        if self.board is not None:
            return self._encoder_state(sensors)
        theta = self.theta_rad = self.theta.select(counts_to_volts(frame.pot_360) * s.pot_360_rad_per_volt,
                                                   counts_to_volts(frame.pot_top) * s.pot_top_rad_per_volt)
        return (s.encoder_to_phi(frame.encoder),
                counts_to_volts(frame.vel_arm) * s.arm_velocity_rad_s_per_volt,
                theta,
                counts_to_volts(frame.vel_pendulum) * s.pendulum_velocity_rad_s_per_volt)

    def _encoder_state(self, frames: list[EncoderSensorFrame]) -> tuple[float, float, float, float]:
        """Angles of the newest counts; speeds over the last ``velocity_window_us`` of device time."""
        samples = self._samples
        for f in frames:  # every sample counts for the speeds, not only the newest
            t = (f.device_time_us if not samples else
                 samples[-1][0] + ((f.device_time_us - samples[-1][1]) & 0xFFFFFFFF))
            samples.append((t, f.device_time_us, f.arm_counts, f.pendulum_counts))
        t1, _, arm1, pend1 = samples[-1]
        t0, _, arm0, pend0 = next((x for x in reversed(samples) if t1 - x[0] >= self.velocity_window_us),
                                  samples[0])
        arm_rad, pend_rad = self.board.rad_per_count
        dt = (t1 - t0) * 1e-6
        self.phi_dot = (arm1 - arm0) * arm_rad / dt if dt > 0 else 0.0
        theta_dot = (pend1 - pend0) * pend_rad / dt if dt > 0 else 0.0
        self.theta_rad = pend1 * pend_rad
        return arm1 * arm_rad, self.phi_dot, self.theta_rad, theta_dot

    def command(self, torque_nm: float, s: DeviceScaling, now_ns: int | None = None
                ) -> tuple[CommandFrame | VoltageCommandFrame, float]:
        """The command frame for ``torque_nm`` and the torque the clamped voltage asks [Nm].

        ``now_ns`` given: a command from the controller, which feeds the command watchdog.
        """
        if now_ns is not None:
            self._last_command_ns, self._command_age_ns = now_ns, 0
        if self.board is None:
            counts, volts = s.torque_to_command(torque_nm)
            return CommandFrame(self.seq, counts, FLAG_ENABLE), volts / s.k_u
        volts = s.hbridge_volts(torque_nm, self.phi_dot) if math.isfinite(torque_nm) else 0.0
        millivolts = volts_to_millivolts(volts, min(s.u_max, self.board.supply_mv / 1e3))
        return (VoltageCommandFrame(self.seq, millivolts, FLAG_ENABLE),
                s.hbridge_torque(millivolts / 1e3, self.phi_dot))

    def sent(self) -> None:
        """The last command frame reached the line."""
        self.seq += 1

    def zero_frame(self) -> CommandFrame | VoltageCommandFrame:
        """A zero-output frame (shutdown)."""
        return (CommandFrame if self.board is None else VoltageCommandFrame)(self.seq, 0, FLAG_ENABLE)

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
        faults = (self.faults + (['device watchdog tripped'] if self._device_flags & FLAG_WATCHDOG else [])
                  + (['device e-stop pressed: output zero'] if self._device_flags & FLAG_ESTOP else []))
        if self.commands_stopped:
            faults.append(f'no /furuta/arm_torque for {self._command_age_ns * 1e-6:.0f} ms (watchdog '
                          f'{self.watchdog_ns * 1e-6:g} ms): torque zero')
        return faults, {'frames_ok': str(self.parser.frames_ok), 'bad_crc': str(self.parser.bad_crc),
                        'frames_skipped': str(self.frames_skipped), 'theta': f'{self.theta_rad:.6g}',
                        'theta_from_top': str(self.theta.using_top).lower()}
