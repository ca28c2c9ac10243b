"""``device_emulator``: the pendulum's interface board emulated behind a pseudo-terminal.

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
from collections.abc import Callable

from furuta_friction.params import FrictionParams
from furuta_plant_sim.model import FurutaParams
from furuta_plant_sim.plant import FurutaPlant, load_kernels
from furuta_ros_support.realtime import freeze_startup_objects, set_fifo_priority

from .frames import FLAG_ENABLE, FLAG_WATCHDOG, CommandFrame, FrameParser, SensorFrame, volts_to_counts
from .scaling import DeviceScaling


class DeviceEmulator:
    """One interface board: frames in and out, the plant in between."""

    def __init__(self, fd: int, *, rate_hz: float = 1000.0, watchdog: float = 0.05,
                 x0: tuple[float, ...] = (0.0, 0.0, 0.1, 0.0), release_after: int = 100,
                 scaling: DeviceScaling | None = None,
                 on_release: Callable[[], None] | None = None,
                 on_trip: Callable[[float], None] | None = None) -> None:
        self.fd = fd
        self.on_release, self.on_trip = on_release, on_trip
        self.x0 = tuple(x0)
        self.reset_requested = False  # set from a signal handler, done at the next period
        self.period = 1.0 / rate_hz
        self.watchdog = watchdog
        self.release_after = release_after
        self.commands_received = 0
        self.scaling = scaling or DeviceScaling()
        self.plant = FurutaPlant(FurutaParams(k_u=self.scaling.k_u), FrictionParams(), x0=x0)
        load_kernels()  # before the first period: its 0.3 s stall would come at the release
        self.parser = FrameParser()
        self.counts = 0
        self.last_command = -math.inf
        self.seq = 0
        # timing the device itself cannot have: counted, so a run can tell its own stalls apart
        self.periods = self.late_periods = self.watchdog_trips = 0
        self.longest_lag_s = self.longest_command_gap_s = 0.0
        self._tripped = False
        os.set_blocking(fd, False)

    def sensor_frame(self, flags: int) -> bytes:
        """Encode the plant's state as the board would measure it."""
        phi, phi_dot, theta, theta_dot = self.plant.state
        s = self.scaling
        wrapped = math.atan2(math.sin(theta), math.cos(theta))
        top = max(-math.pi / 3, min(math.pi / 3, wrapped))
        frame = SensorFrame(
            seq=self.seq, encoder=s.phi_to_encoder(phi),
            pot_360=volts_to_counts(wrapped / s.pot_360_rad_per_volt),
            pot_top=volts_to_counts(top / s.pot_top_rad_per_volt),
            vel_arm=volts_to_counts(phi_dot / s.arm_velocity_rad_s_per_volt),
            vel_pendulum=volts_to_counts(theta_dot / s.pendulum_velocity_rad_s_per_volt),
            device_time_us=int(self.plant.t * 1e6), flags=flags)
        self.seq += 1
        return frame.encode()

    def reset(self) -> None:
        """The plant back at its initial state, held until ``release_after`` more commands came."""
        self.plant.reset_state(self.x0)
        self.commands_received, self.counts, self.reset_requested = 0, 0, False

    def step(self, now: float) -> None:
        """One device period: read commands, apply, advance, report."""
        if self.reset_requested:
            self.reset()
        try:
            data = os.read(self.fd, 4096)
        except (BlockingIOError, OSError):
            data = b''
        for frame in self.parser.feed(data):
            if isinstance(frame, CommandFrame):
                self.counts = frame.voltage if frame.flags & FLAG_ENABLE else 0
                if self.commands_received >= self.release_after:
                    self.longest_command_gap_s = max(self.longest_command_gap_s,
                                                     now - self.last_command)
                self.last_command = now
                self.commands_received += 1
                if self.commands_received == self.release_after and self.on_release:
                    self.on_release()
        flags = 0
        released = self.commands_received >= self.release_after
        tripped = now - self.last_command > self.watchdog
        if tripped:
            self.counts, flags = 0, FLAG_WATCHDOG
            if released and not self._tripped:
                self.watchdog_trips += 1
                if self.on_trip:
                    self.on_trip(now - self.last_command)
        self._tripped = tripped
        if released:
            self.plant.advance(self.scaling.command_to_torque(self.counts), self.period)
        try:
            os.write(self.fd, self.sensor_frame(flags))
        except (BlockingIOError, OSError):
            pass  # nobody reading: a real board drops frames as well

    def timing_report(self) -> str:
        """One line on the emulator's own timing and the command stream it saw."""
        return (f'device_emulator: {self.periods} periods; after the release {self.late_periods} '
                f'started over a period late, longest lag {self.longest_lag_s * 1e3:.1f} ms, '
                f'longest command gap {self.longest_command_gap_s * 1e3:.1f} ms, '
                f'{self.watchdog_trips} watchdog trips')

    def run(self, seconds: float = math.inf) -> None:
        """Real-time loop at the device rate (sleeps to the next period)."""
        start = time.monotonic()
        k = 0
        while (now := time.monotonic()) - start < seconds:
            if self.commands_received >= self.release_after:  # held before: lateness is harmless
                lag = now - (start + k * self.period)
                self.late_periods += lag > self.period
                self.longest_lag_s = max(self.longest_lag_s, lag)
            self.step(now)
            self.periods = k = k + 1
            delay = start + k * self.period - time.monotonic()
            if delay > 0:
                time.sleep(delay)


def main(argv: list[str] | None = None) -> int:
    """Open a pty, publish its path, emulate until interrupted."""
    parser = argparse.ArgumentParser(prog='device_emulator', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--rate', type=float, default=1000.0, help='device rate [Hz]')
    parser.add_argument('--watchdog', type=float, default=0.05, help='command timeout [s]')
    parser.add_argument('--theta0', type=float, default=0.1, help='initial θ [rad]')
    parser.add_argument('--link', help='create a symlink to the device at this path')
    parser.add_argument('--release-after', type=int, default=100,
                        help='hold the pendulum until this many commands arrived')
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
    # the first line, always: callers read the device from it; 'released' follows at the release
    print(device, flush=True)
    if report.refused:
        print(f'device_emulator: {report.message()}', file=sys.stderr)
    emulator = DeviceEmulator(master, rate_hz=args.rate, watchdog=args.watchdog,
                              x0=(0.0, 0.0, args.theta0, 0.0), release_after=args.release_after,
                              on_release=lambda: print('released', flush=True),
                              on_trip=lambda s: print(f'watchdog: output zero {s * 1e3:.1f} ms after the '
                                                      'last command', flush=True))
    signal.signal(signal.SIGUSR1, lambda *_: setattr(emulator, 'reset_requested', True))
    freeze_startup_objects()
    try:
        emulator.run()
    except KeyboardInterrupt:
        pass
    print(emulator.timing_report(), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
