"""``device_emulator``: the pendulum's interface board emulated behind a pseudo-terminal.

``--board thesis`` (the default) plays the thesis-style board (potentiometers, analog velocities,
±10 V amplifier input); ``--board encoder`` plays an encoder board as the reference firmware is
(info frame, two encoders' counts, an H-bridge with the DC motor's back-EMF). The firmware
itself, built natively, runs behind the same plant with ``firmware_sim`` (firmware_plant.py).

The plant model (FurutaPlant, the same as plant_sim and the fast runner) runs in real time at the
device rate; every period it reads the command frames that arrived, applies the latest voltage
(zero once no valid command came for ``watchdog`` seconds, flagged in the sensor frame), advances
the plant and writes one sensor frame. The bridge opens the pty's other end like a serial port.
The pendulum is held at its initial state until ``release_after`` commands have arrived, as an
operator releases the real pendulum once the loop runs (processes that start together on a small
machine deliver the first commands irregularly). SIGUSR1 puts the plant back at its initial state
and holds it there until ``release_after`` more commands came (simulation only: what an operator
does by hand when the pendulum has fallen); each trip of the watchdog after a release prints a
line with the time from the last command to the zeroed output.

    ros2 run furuta_hw_bridge device_emulator --link /tmp/furuta_tty   # prints the device path

No rclpy here: it stands in for hardware.
"""

from __future__ import annotations

import argparse
import math
import os
import pathlib
import signal
import sys
import time
import tty
from collections.abc import Callable, Sequence

from furuta_friction.params import FrictionParams
from furuta_plant_sim.model import FurutaParams
from furuta_plant_sim.plant import FurutaPlant, load_kernels
from furuta_ros_support.realtime import freeze_startup_objects, set_fifo_priority

from .frames import (
    FLAG_ENABLE,
    FLAG_WATCHDOG,
    CommandFrame,
    EncoderSensorFrame,
    FrameParser,
    InfoFrame,
    InfoRequestFrame,
    SensorFrame,
    VoltageCommandFrame,
    counts_to_volts,
    volts_to_counts,
)
from .scaling import DeviceScaling


class PacedPlant:
    """The plant behind a device: in real time at the device rate, held until released.

    Subclasses implement :meth:`device_period` (what the board does in one period) and count
    :attr:`commands_received`; the pendulum is released when ``release_after`` came.
    """

    report_name = 'device'
    # late periods run back to back until the plant is on time again; a device whose own clock is
    # simulated (and may run slower than the wall's) sets it False: the schedule then starts over
    # from a period a whole period late, never faster than real time
    catch_up = True

    def __init__(self, *, rate_hz: float, x0: tuple[float, ...], release_after: int,
                 scaling: DeviceScaling | None, on_release: Callable[[], None] | None,
                 on_trip: Callable[[float], None] | None) -> None:
        self.on_release, self.on_trip = on_release, on_trip
        self.x0 = tuple(x0)
        self.reset_requested = False  # set from a signal handler, done at the next period
        self.period = 1.0 / rate_hz
        self.release_after = release_after
        self.commands_received = 0
        self.last_command = -math.inf  # when the last command (or period driven by one) came
        self.scaling = scaling or DeviceScaling()
        self.plant = FurutaPlant(FurutaParams(k_u=self.scaling.k_u), FrictionParams(), x0=x0)
        load_kernels()  # before the first period: its 0.3 s stall would come at the release
        # timing the device itself cannot have: counted, so a run can tell its own stalls apart
        self.periods = self.late_periods = self.watchdog_trips = 0
        self.longest_lag_s = self.longest_command_gap_s = 0.0
        self._tripped = False

    @property
    def released(self) -> bool:
        """True once ``release_after`` commands came since the start or the last reset."""
        return self.commands_received >= self.release_after

    def count_command(self, now: float) -> None:
        """One more command (or period driven by one) at ``now``; the release at ``release_after``."""
        if self.released:
            self.longest_command_gap_s = max(self.longest_command_gap_s, now - self.last_command)
        self.last_command = now
        self.commands_received += 1
        if self.commands_received == self.release_after and self.on_release:
            self.on_release()

    def note_output(self, zeroed: bool, since_last_command_s: float) -> None:
        """Count a watchdog trip after the release, once per trip."""
        if zeroed and self.released and not self._tripped:
            self.watchdog_trips += 1
            if self.on_trip:
                self.on_trip(since_last_command_s)
        self._tripped = zeroed

    def reset(self) -> None:
        """The plant back at its initial state, held until ``release_after`` more commands came."""
        self.plant.reset_state(self.x0)
        self.commands_received, self.reset_requested = 0, False

    def device_period(self, now: float) -> None:
        """One period of the board: read, apply, advance the plant when released, report."""
        raise NotImplementedError

    def step(self, now: float) -> None:
        """One device period, after a reset asked for by a signal."""
        if self.reset_requested:
            self.reset()
        self.device_period(now)

    def timing_report(self) -> str:
        """One line on the emulator's own timing and the command stream it saw."""
        return (f'{self.report_name}: {self.periods} periods; after the release {self.late_periods} '
                f'started over a period late, longest lag {self.longest_lag_s * 1e3:.1f} ms, '
                f'{self.command_gap_text()}, {self.watchdog_trips} watchdog trips')

    def command_gap_text(self) -> str:
        """The longest gap between two commands after the release [wall clock]."""
        return f'longest command gap {self.longest_command_gap_s * 1e3:.1f} ms'

    def run(self, seconds: float = math.inf) -> None:
        """Real-time loop at the device rate (sleeps to the next period)."""
        begin = start = time.monotonic()
        k = 0
        while (now := time.monotonic()) - begin < seconds:
            lag = now - (start + k * self.period)
            if lag > self.period and not self.catch_up:
                start += lag  # the schedule starts over from this period
            if self.released:  # held before: lateness is harmless
                self.late_periods += lag > self.period
                self.longest_lag_s = max(self.longest_lag_s, lag)
            self.step(now)
            self.periods = k = k + 1
            delay = start + k * self.period - time.monotonic()
            if delay > 0:
                time.sleep(delay)


def _interrupt(*_: object) -> None:
    raise KeyboardInterrupt


def stop_on_sigint_and_sigterm() -> None:
    """End the run on SIGINT (Ctrl-C) and SIGTERM alike: KeyboardInterrupt, then the reports.

    Set here, not left to Python: a process started in the background by a non-interactive
    shell (``cmd &`` in a script, a CI job) inherits SIGINT ignored, and Python then installs
    no handler of its own, so Ctrl-C or a test's SIGINT would never stop the loop.
    """
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)


def encoder_counts(x: Sequence[float], arm_cpr: int, pendulum_cpr: int) -> tuple[int, int]:
    """Raw quadrature counters of an encoder board at the state ``x`` = (φ, φ̇, θ, θ̇).

    The board powered up at φ = 0 with the pendulum hanging (θ = π), where both counters read 0.
    """
    return (int(round(x[0] / (2 * math.pi) * arm_cpr)),
            int(round((x[2] - math.pi) / (2 * math.pi) * pendulum_cpr)))


class DeviceEmulator(PacedPlant):
    """One interface board, thesis-style or encoder: frames in and out, the plant in between."""

    report_name = 'device_emulator'

    def __init__(self, fd: int, *, rate_hz: float = 1000.0, watchdog: float = 0.05,
                 x0: tuple[float, ...] = (0.0, 0.0, 0.1, 0.0), release_after: int = 100,
                 scaling: DeviceScaling | None = None, board: str = 'thesis',
                 info: InfoFrame | None = None,
                 on_release: Callable[[], None] | None = None,
                 on_trip: Callable[[float], None] | None = None) -> None:
        super().__init__(rate_hz=rate_hz, x0=x0, release_after=release_after, scaling=scaling,
                         on_release=on_release, on_trip=on_trip)
        if board not in ('thesis', 'encoder'):
            raise ValueError(f"board = {board!r}: must be 'thesis' or 'encoder'")
        self.fd, self.board = fd, board
        self.info = info or InfoFrame(4096, 4096, 12000, (0, 0, 0), int(watchdog * 1e3), int(rate_hz))
        self.watchdog = watchdog
        self.parser = FrameParser()
        self.volts = 0.0  # of the newest command
        self.seq = 0
        self._info_pending = False
        os.set_blocking(fd, False)

    def sensor_frame(self, flags: int) -> bytes:
        """Encode the plant's state as the board would measure it."""
        phi, phi_dot, theta, theta_dot = self.plant.state
        s = self.scaling
        t_us = int(self.plant.t * 1e6)
        if self.board == 'encoder':
            arm, pendulum = encoder_counts(self.plant.state, self.info.arm_counts_per_rev,
                                           self.info.pendulum_counts_per_rev)
            frame = EncoderSensorFrame(self.seq, arm, pendulum + self.info.pendulum_counts_per_rev // 2,
                                       t_us, flags)
        else:
            wrapped = math.atan2(math.sin(theta), math.cos(theta))
            top = max(-math.pi / 3, min(math.pi / 3, wrapped))
            frame = SensorFrame(
                seq=self.seq, encoder=s.phi_to_encoder(phi),
                pot_360=volts_to_counts(wrapped / s.pot_360_rad_per_volt),
                pot_top=volts_to_counts(top / s.pot_top_rad_per_volt),
                vel_arm=volts_to_counts(phi_dot / s.arm_velocity_rad_s_per_volt),
                vel_pendulum=volts_to_counts(theta_dot / s.pendulum_velocity_rad_s_per_volt),
                device_time_us=t_us, flags=flags)
        self.seq += 1
        return frame.encode()

    def torque(self) -> float:
        """The motor's torque at the newest command: u = k_u M, or the H-bridge's DC motor."""
        if self.board == 'thesis':
            return self.scaling.command_to_torque(volts_to_counts(self.volts))
        supply = self.info.supply_mv / 1e3
        return self.scaling.hbridge_torque(max(-supply, min(supply, self.volts)), self.plant.state[1])

    def reset(self) -> None:
        """The plant back at its initial state, held until ``release_after`` more commands came."""
        super().reset()
        self.volts = 0.0

    def device_period(self, now: float) -> None:
        """One device period: read commands, apply, advance, report."""
        try:
            data = os.read(self.fd, 4096)
        except (BlockingIOError, OSError):
            data = b''
        for frame in self.parser.feed(data):
            if isinstance(frame, InfoRequestFrame):
                self._info_pending = self.board == 'encoder'  # a thesis board does not answer
            elif isinstance(frame, (CommandFrame, VoltageCommandFrame)):
                volts = (frame.voltage_mv / 1e3 if isinstance(frame, VoltageCommandFrame)
                         else counts_to_volts(frame.voltage))
                self.volts = volts if frame.flags & FLAG_ENABLE else 0.0
                self.count_command(now)
        tripped = now - self.last_command > self.watchdog
        if tripped:
            self.volts = 0.0
        self.note_output(tripped, now - self.last_command)
        if self.released:
            self.plant.advance(self.torque(), self.period)
        try:
            os.write(self.fd, self.sensor_frame(FLAG_WATCHDOG if tripped else 0))
            if self._info_pending:
                os.write(self.fd, self.info.encode())
                self._info_pending = False
        except (BlockingIOError, OSError):
            pass  # nobody reading: a real board drops frames as well


def main(argv: list[str] | None = None) -> int:
    """Open a pty, publish its path, emulate until interrupted."""
    stop_on_sigint_and_sigterm()  # before anything: a caller may signal once it has read the first line
    parser = argparse.ArgumentParser(prog='device_emulator', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--rate', type=float, default=1000.0, help='device rate [Hz]')
    parser.add_argument('--watchdog', type=float, default=0.05, help='command timeout [s]')
    parser.add_argument('--theta0', type=float, default=0.1, help='initial θ [rad]')
    parser.add_argument('--link', help='create a symlink to the device at this path')
    parser.add_argument('--release-after', type=int, default=100,
                        help='hold the pendulum until this many commands arrived')
    parser.add_argument('--board', choices=('thesis', 'encoder'), default='thesis',
                        help='the board to play (encoder: as the reference firmware)')
    parser.add_argument('--realtime-priority', type=int, default=0,
                        help='SCHED_FIFO priority 1-99 of the emulator (a device keeps its own time)')
    args = parser.parse_args(argv)
    try:
        report = set_fifo_priority(args.realtime_priority)
    except ValueError as exc:
        parser.error(str(exc))
    master, slave = os.openpty()
    tty.setraw(slave)
    device = os.ttyname(slave)
    if args.link:
        link = pathlib.Path(args.link)
        link.unlink(missing_ok=True)
        link.symlink_to(device)
    emulator = DeviceEmulator(master, rate_hz=args.rate, watchdog=args.watchdog,
                              x0=(0.0, 0.0, args.theta0, 0.0), release_after=args.release_after,
                              board=args.board,
                              on_release=lambda: print('released', flush=True),
                              on_trip=lambda s: print(f'watchdog: output zero {s * 1e3:.1f} ms after the '
                                                      'last command', flush=True))
    signal.signal(signal.SIGUSR1, lambda *_: setattr(emulator, 'reset_requested', True))
    try:  # from the first line on, a signal ends the run with the report
        # the first line, always: callers read the device from it; 'released' follows at the release
        print(device, flush=True)
        if report.refused:
            print(f'device_emulator: {report.message()}', file=sys.stderr)
        freeze_startup_objects()
        emulator.run()
    except KeyboardInterrupt:
        pass
    print(emulator.timing_report(), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
