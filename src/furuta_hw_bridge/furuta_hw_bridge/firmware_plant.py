"""``firmware_sim``: the reference firmware, built natively, with the project's plant behind it.

The native build of src/furuta_hw_bridge/firmware (``furuta_firmware_host``; ``make setup``
builds it into build/firmware/native/ and env.sh names it in ``FURUTA_FIRMWARE_HOST``) is the
firmware's own logic over a host hardware layer: its serial port is a pseudo-terminal that
hw_bridge opens as the board's USB port, and its clock, encoder counters and e-stop come from
this process, one record per device period (the layout is in host/hardware_host.h). Here the
plant (FurutaPlant, as plant_sim's and device_emulator's) turns the firmware's H-bridge output
into torque by the DC motor's equation, M = k_t (V - k_m φ̇) / R_m with V = duty x supply (no
torque while the output is disabled: the motor coasts), and the state into the counters of
encoders that powered up at φ = 0 with the pendulum hanging. No second plant in C++.

As device_emulator, the pendulum is held at its initial state until the firmware's output has
been enabled (valid commands coming) for ``--release-after`` periods; SIGUSR1 puts it back and
holds it again; SIGUSR2 presses or releases the e-stop.

With ``--simavr`` the board is the Mega 2560 image itself (the .elf that gets flashed; env.sh
names it in ``FURUTA_FIRMWARE_IMAGE``) run by simavr's atmega2560 core in ``furuta_firmware_avr``
(firmware/simavr, ``FURUTA_FIRMWARE_AVR``): encoder edges on its interrupt pins, the PWM duty and
direction read back from its timer and pins, its UART on the pty, its clock the simulated cycles.
Its configuration is the image's; opening its port resets it, as a Mega's USB port does.

    ros2 run furuta_hw_bridge firmware_sim --link /tmp/furuta_tty   # prints the device path
    ros2 run furuta_hw_bridge firmware_sim --simavr --link /tmp/furuta_tty
"""

from __future__ import annotations

import argparse
import math
import os
import pathlib
import select
import signal
import struct
import subprocess
import sys
from collections.abc import Callable

from furuta_plant_sim.kernels import dead_band
from furuta_ros_support.realtime import freeze_startup_objects, set_fifo_priority

from .emulator import PacedPlant, encoder_counts, stop_on_sigint_and_sigterm
from .frames import FrameParser, InfoFrame, InfoRequestFrame
from .scaling import DeviceScaling

FIRMWARE_ENV = 'FURUTA_FIRMWARE_HOST'
IMAGE_ENV = 'FURUTA_FIRMWARE_IMAGE'  # the Mega 2560 image, as flashed
SIMAVR_ENV = 'FURUTA_FIRMWARE_AVR'   # the board under simavr that runs it (firmware/simavr)
_INPUTS = struct.Struct('<IiiB')  # t_us, arm counts, pendulum counts, e-stop
_OUTPUT = struct.Struct('<fBI')   # duty, enabled, command frames the firmware accepted so far
ANSWER_TIMEOUT_S = 2.0  # the firmware answers a period in microseconds; a stalled machine in less


class FirmwareError(RuntimeError):
    """The native firmware could not be started or stopped answering."""


class FirmwareProcess:
    """The native firmware as a child process: one record in and one out per device period."""

    resets_on_open = False  # the native build keeps its counters when the port is opened

    def __init__(self, binary: str, *, rate_hz: int = 1000, watchdog_ms: int = 50,
                 supply_mv: int = 12000, arm_cpr: int = 4096, pendulum_cpr: int = 4096,
                 dead_band_mv: int = 0, link: str = '') -> None:
        if not binary or not os.access(binary, os.X_OK):
            raise FirmwareError(f'firmware = {binary!r}: not an executable; build it with `make setup` '
                                f'(or make -C src/furuta_hw_bridge/firmware native) and name it in '
                                f'{FIRMWARE_ENV} or --firmware')
        self.config = {'rate_hz': rate_hz, 'watchdog_ms': watchdog_ms, 'supply_mv': supply_mv,
                       'arm_cpr': arm_cpr, 'pendulum_cpr': pendulum_cpr, 'dead_band_mv': dead_band_mv}
        args = [binary] + [a for k, v in self.config.items() for a in (f'--{k.replace("_", "-")}', str(v))]
        self._start(args + (['--link', link] if link else []))

    def _start(self, args: list[str], header_lines: int = 0) -> list[str]:
        """Start the board; its pty's path from its first stderr line, and the next ``header_lines``."""
        # a session of its own: a Ctrl-C to this process group must not kill it before its
        # report; it ends when its input does, this process's death included
        self.proc = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, bufsize=0, start_new_session=True)
        self.commands = 0  # command frames the firmware had accepted at the last period
        self.device = self.proc.stderr.readline().decode().strip()
        header = [self.proc.stderr.readline().decode() for _ in range(header_lines)]
        if not self.device.startswith('/dev/') or not all(header):
            self.proc.kill()
            raise FirmwareError(f'{args[0]}: {self.device or "no device path"} '
                                f'{self.proc.stderr.read().decode().strip()}')
        return header

    def period(self, t_us: int, arm_counts: int, pendulum_counts: int, estop: bool = False
               ) -> tuple[float, bool]:
        """One device period at ``t_us``: the H-bridge's duty in [-1, 1] and whether it drives."""
        os.write(self.proc.stdin.fileno(), _INPUTS.pack(t_us & 0xFFFFFFFF, arm_counts, pendulum_counts,
                                                        int(estop)))
        data, out = b'', self.proc.stdout.fileno()
        while len(data) < _OUTPUT.size:
            if not select.select([out], [], [], ANSWER_TIMEOUT_S)[0]:
                self.proc.kill()
                raise FirmwareError(f'firmware answered {len(data)} of the {_OUTPUT.size} bytes of a period '
                                    f'within {ANSWER_TIMEOUT_S:g} s: a build of another record layout? '
                                    '`make setup` rebuilds it')
            chunk = os.read(out, _OUTPUT.size - len(data))
            if not chunk:
                raise FirmwareError(f'firmware exited with {self.proc.wait()}: '
                                    f'{self.proc.stderr.read().decode().strip()}')
            data += chunk
        duty, enabled, self.commands = _OUTPUT.unpack(data)
        return duty, bool(enabled)

    def close(self) -> str:
        """Stop the firmware (end of its input); its one-line report."""
        self.proc.stdin.close()
        try:
            self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        return self.proc.stderr.read().decode().strip()


class ImageProcess(FirmwareProcess):
    """The Mega 2560 image under simavr (``furuta_firmware_avr``): the board as flashed, simulated.

    Its device clock is the simulated MCU's cycle count, one record per device period as the
    native build's. Its configuration is the image's own (config.h), read from the info frame it
    answers at boot; a requested value that differs is refused, naming the field. Opening its
    port resets the MCU, as the Mega's DTR line does: the counters start at 0 there.
    """

    resets_on_open = True

    def __init__(self, harness: str, image: str, *, link: str = '', profile: bool = False,
                 **expected: int | None) -> None:
        if not harness or not os.access(harness, os.X_OK):
            raise FirmwareError(f'simavr board = {harness!r}: not an executable; `make setup` builds it '
                                f'(firmware/simavr, needs libsimavr-dev) and names it in {SIMAVR_ENV}')
        if not image or not os.path.isfile(image):
            raise FirmwareError(f'image = {image!r}: no such file; `make setup` builds the Mega 2560 image '
                                f'and names it in {IMAGE_ENV}')
        rate_hz = expected.get('rate_hz') or 1000
        args = [harness, image, '--probe', InfoRequestFrame().encode().hex(),
                '--period-us', str(1_000_000 // rate_hz)]
        args += ['--link', link] if link else []
        args += ['--profile'] if profile else []
        probe = self._start(args, header_lines=1)[0].split()
        if probe[:1] != ['probe']:
            self.close()
            raise FirmwareError(f'{harness}: {" ".join(probe) or "no probe line"}: not the simavr board')
        answers = [f for f in FrameParser().feed(bytes.fromhex(''.join(probe[1:])))
                   if isinstance(f, InfoFrame)]
        if not answers:
            self.close()
            raise FirmwareError(f'image = {image!r}: no info frame in its answer to an info request at boot')
        self.info = info = answers[0]
        self.config = {'rate_hz': info.rate_hz, 'watchdog_ms': info.watchdog_ms, 'supply_mv': info.supply_mv,
                       'arm_cpr': info.arm_counts_per_rev, 'pendulum_cpr': info.pendulum_counts_per_rev}
        for name, value in expected.items():
            if value is not None and name not in self.config:  # not in the info frame: config.h's
                self.close()
                raise FirmwareError(f'{name} = {value}: the image does not report it; set it in '
                                    'boards/mega2560/config.h and build the image again')
            if value is not None and value != self.config[name]:
                self.close()
                raise FirmwareError(f'{name} = {value}: the image was built with {self.config[name]} '
                                    '(boards/mega2560/config.h); build it again to change it')


class FirmwarePlant(PacedPlant):
    """The plant behind the firmware, in real time at the firmware's rate.

    Behind a board that resets when its port is opened (the image under simavr, as a real Mega),
    the counters start over at the open, so the pendulum hangs until commands come and is then
    lifted by hand to ``x0``'s θ over the first half of ``release_after`` (the encoders count
    the way up), and released there; the periods never run faster than real time.
    """

    report_name = 'firmware_sim'

    def __init__(self, firmware: FirmwareProcess, *, x0: tuple[float, ...] = (0.0, 0.0, 0.1, 0.0),
                 release_after: int = 100, scaling: DeviceScaling | None = None,
                 on_release: Callable[[], None] | None = None,
                 on_trip: Callable[[float], None] | None = None,
                 hbridge_dead_band_v: float = 0.0) -> None:
        if not (math.isfinite(hbridge_dead_band_v) and hbridge_dead_band_v >= 0.0):
            raise ValueError(f'hbridge_dead_band_v = {hbridge_dead_band_v!r}: must be a voltage >= 0')
        self.hbridge_dead_band_v = hbridge_dead_band_v
        self.lift_to = x0 if firmware.resets_on_open else None
        if self.lift_to is not None:
            x0 = (x0[0], 0.0, math.pi, 0.0)
            self.catch_up = False
        super().__init__(rate_hz=firmware.config['rate_hz'], x0=x0, release_after=release_after,
                         scaling=scaling, on_release=on_release, on_trip=on_trip)
        self.firmware = firmware
        self.supply_v = firmware.config['supply_mv'] / 1e3
        self.estop = False
        self.duty, self.enabled = 0.0, False
        self._commands_seen = 0
        self.last_command_device_s = -math.inf  # on the device's clock, which its watchdog reads
        self.longest_device_gap_s = 0.0
        # gaps over half the watchdog, on the device clock: (when [s], how long [s]); the first few
        self.long_gaps: list[tuple[float, float]] = []
        self.long_gap_count = 0
        self.estop_presses = 0
        self._estop_seen, self._estop_released_s = False, -math.inf

    def command_gap_text(self) -> str:
        """The longest gap between commands, on the wall clock and on the device's (its watchdog's)."""
        text = f'{super().command_gap_text()} (device clock {self.longest_device_gap_s * 1e3:.1f} ms)'
        half = self.firmware.config['watchdog_ms'] / 2
        if self.long_gap_count:
            text += (f', {self.long_gap_count} over {half:g} ms (' + ', '.join(
                f'{g * 1e3:.1f} ms at {t:.3f} s' for t, g in self.long_gaps) +
                (', ...' if self.long_gap_count > len(self.long_gaps) else '') + ')')
        return text + (f', e-stop pressed {self.estop_presses}x' if self.estop_presses else '')

    def torque(self) -> float:
        """The DC motor's torque at the firmware's output; none while the output is disabled.

        The H-bridge loses the first ``hbridge_dead_band_v`` of its output (``V − clip(V, −b, b)``),
        what the firmware's ``dead_band_mv`` gives back.
        """
        if not self.enabled:
            return 0.0
        volts = dead_band(self.duty * self.supply_v, self.hbridge_dead_band_v)
        return self.scaling.hbridge_torque(volts, self.plant.state[1])

    def device_period(self, now: float) -> None:
        """One firmware period: counters and clock in, H-bridge output out, the plant advanced."""
        c = self.firmware.config
        if self.lift_to is not None and not self.released:  # held, and lifted once commands come
            up = min(1.0, self.commands_received / max(1, self.release_after // 2))
            self.plant.reset_state((self.lift_to[0], 0.0, math.pi + (self.lift_to[2] - math.pi) * up, 0.0))
        arm, pendulum = encoder_counts(self.plant.state, c['arm_cpr'], c['pendulum_cpr'])
        # the device's clock is this loop's period grid: one record, one firmware period
        t_us = int(round(self.periods * self.period * 1e6))
        self.duty, self.enabled = self.firmware.period(t_us, arm, pendulum, self.estop)
        device_s = t_us * 1e-6
        if self.firmware.commands != self._commands_seen:  # a new command came in this period
            self._commands_seen = self.firmware.commands
            gap = device_s - self.last_command_device_s
            if self.released:
                self.longest_device_gap_s = max(self.longest_device_gap_s, gap)
                if gap > self.firmware.config['watchdog_ms'] * 0.5e-3:
                    self.long_gap_count += 1
                    if len(self.long_gaps) < 5:
                        self.long_gaps.append((device_s, gap))
            self.last_command_device_s = device_s
            self.count_command(now)
        if self.estop != self._estop_seen:
            self.estop_presses += self.estop
            if not self.estop:  # released: the firmware drives again only from a new command
                self._estop_released_s = device_s
        self._estop_seen = self.estop
        # a trip is the watchdog's: the output the e-stop (or the release after it) zeroes is not
        zeroed = not self.enabled and not self.estop and self.last_command_device_s > self._estop_released_s
        self.note_output(zeroed, device_s - self.last_command_device_s)
        if self.released:
            self.plant.advance(self.torque(), self.period)


def main(argv: list[str] | None = None) -> int:
    """Start the native firmware, publish its pty, run the plant behind it until interrupted."""
    # before the first line: a caller may signal once it has read it; the reports follow, the
    # firmware stopped
    stop_on_sigint_and_sigterm()
    parser = argparse.ArgumentParser(prog='firmware_sim', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--firmware', default=os.environ.get(FIRMWARE_ENV, ''),
                        help=f'the native build (default: ${FIRMWARE_ENV})')
    parser.add_argument('--simavr', action='store_true',
                        help='run the Mega 2560 image under simavr instead of the native build')
    parser.add_argument('--image', default=os.environ.get(IMAGE_ENV, ''),
                        help=f'with --simavr: the image (default: ${IMAGE_ENV})')
    parser.add_argument('--board', default=os.environ.get(SIMAVR_ENV, ''),
                        help=f'with --simavr: the simavr board (default: ${SIMAVR_ENV})')
    # with --simavr these are the image's own (config.h); given, they must match it
    parser.add_argument('--rate', type=int, help='device rate [Hz] (native: 1000)')
    parser.add_argument('--watchdog-ms', type=int, help='the firmware\'s command watchdog [ms] (native: 50)')
    parser.add_argument('--supply-mv', type=int, help='H-bridge supply [mV] (native: 12000)')
    parser.add_argument('--counts-per-rev', type=int, help='both encoders, x4 decoded (native: 4096)')
    parser.add_argument('--dead-band-mv', type=int,
                        help="the firmware's PWM offset: added to a nonzero command (native: 0)")
    parser.add_argument('--hbridge-dead-band-v', type=float, default=0.0,
                        help='the simulated H-bridge loses this much of its output voltage [V]')
    parser.add_argument('--theta0', type=float, default=0.1, help='initial θ [rad] (held there)')
    parser.add_argument('--link', default='', help='create a symlink to the device at this path')
    parser.add_argument('--release-after', type=int, default=100,
                        help='hold the pendulum until the output was enabled this many periods')
    parser.add_argument('--realtime-priority', type=int, default=0, help='SCHED_FIFO priority 1-99')
    args = parser.parse_args(argv)
    if not (math.isfinite(args.hbridge_dead_band_v) and args.hbridge_dead_band_v >= 0.0):
        parser.error(f'--hbridge-dead-band-v = {args.hbridge_dead_band_v!r}: must be a voltage >= 0')
    config = {'rate_hz': args.rate, 'watchdog_ms': args.watchdog_ms, 'supply_mv': args.supply_mv,
              'arm_cpr': args.counts_per_rev, 'pendulum_cpr': args.counts_per_rev,
              'dead_band_mv': args.dead_band_mv}
    try:
        report = set_fifo_priority(args.realtime_priority)
        if args.simavr:
            firmware: FirmwareProcess = ImageProcess(args.board, args.image, link=args.link, **config)
        else:  # what is not given: the native build's defaults (FirmwareProcess's)
            firmware = FirmwareProcess(args.firmware, link=args.link,
                                       **{k: v for k, v in config.items() if v is not None})
    except (ValueError, FirmwareError) as exc:
        parser.error(str(exc))
    plant = FirmwarePlant(firmware, x0=(0.0, 0.0, args.theta0, 0.0), release_after=args.release_after,
                          hbridge_dead_band_v=args.hbridge_dead_band_v,
                          on_release=lambda: print('released', flush=True),
                          on_trip=lambda s: print('output disabled by the firmware (its watchdog or '
                                                  f'the e-stop), {s * 1e3:.1f} ms on its clock after '
                                                  'the last command', flush=True))
    signal.signal(signal.SIGUSR1, lambda *_: setattr(plant, 'reset_requested', True))
    signal.signal(signal.SIGUSR2, lambda *_: setattr(plant, 'estop', not plant.estop))
    try:  # from the first line on, a signal ends the run with the reports and the firmware stopped
        # the first line, always: callers read the device from it; 'released' follows at the release
        print(firmware.device, flush=True)
        if report.refused:
            print(f'firmware_sim: {report.message()}', file=sys.stderr)
        freeze_startup_objects()
        plant.run()
    except KeyboardInterrupt:
        pass
    except FirmwareError as exc:  # the firmware died: say so, the plant's report follows
        print(f'firmware_sim: {exc}', file=sys.stderr)
    print(plant.timing_report(), flush=True)
    print(firmware.close(), flush=True)
    if args.link:
        pathlib.Path(args.link).unlink(missing_ok=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
