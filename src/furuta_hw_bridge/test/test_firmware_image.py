"""The Mega 2560 image, the .elf that gets flashed, run by simavr's atmega2560 core.

``furuta_firmware_avr`` (firmware/simavr; ``make setup`` builds it and installs simavr's
library from Debian when it is missing) wires the image as the board is wired: quadrature edges
on the encoder interrupt pins, the PWM duty and direction read back from Timer1 and the pins,
the e-stop pin, UART0 on a pty, a reset when the pty is opened. What the native build's tests
check of the firmware's logic is checked here of the image, board layer included, in lockstep
with the simulated clock (one record per device period, whatever the wall clock does): the
checks count device periods, and the simulated MCU runs at about 1-2x real time on this
machine, too close to the wall clock for a real-time test to count periods exactly.
"""

from __future__ import annotations

import os
import pathlib
import random
import re
import shutil
import subprocess
import time
import tty

import numpy as np
import pytest

from furuta_hw_bridge.bridge import BridgeCore, build_settings
from furuta_hw_bridge.firmware_plant import IMAGE_ENV, SIMAVR_ENV, FirmwareError, FirmwarePlant, ImageProcess
from furuta_hw_bridge.frames import (
    FLAG_ESTOP,
    FLAG_WATCHDOG,
    CommandFrame,
    EncoderSensorFrame,
    FrameParser,
    InfoFrame,
    InfoRequestFrame,
    VoltageCommandFrame,
)
from furuta_hw_bridge.ros_parameters import SPECS

FIRMWARE = pathlib.Path(__file__).resolve().parents[1] / 'firmware'


@pytest.fixture(scope='module')
def board() -> tuple[str, str]:
    """(simavr board, image) from env.sh; missing ones fail, naming what builds them."""
    harness, image = os.environ.get(SIMAVR_ENV, ''), os.environ.get(IMAGE_ENV, '')
    assert harness and os.access(harness, os.X_OK), f'{SIMAVR_ENV} = {harness!r}: run `make setup` first'
    assert image and os.path.isfile(image), f'{IMAGE_ENV} = {image!r}: run `make setup` first'
    return harness, image


def config_h() -> dict[str, int]:
    """The numbers boards/mega2560/config.h builds into the image."""
    text = (FIRMWARE / 'boards' / 'mega2560' / 'config.h').read_text()
    return {name: int(value) for name, value in re.findall(r'constexpr \w+ (k\w+) = (\d+)', text)}


class ImageBench:
    """The test as hw_bridge on the image's port: opened raw (the MCU resets), periods one by one.

    The image's period k runs in record k, about 0.8 ms into it (its boot after the open's reset
    takes that long), and its frame takes 0.3 ms on the wire: a frame may come out in the next
    record, so checks look frames up by seq (:attr:`sensor`).
    """

    def __init__(self, harness: str, image: str, tmp_path: pathlib.Path, **kwargs: object) -> None:
        self.fw = ImageProcess(harness, image, link=str(tmp_path / 'tty'), **kwargs)
        self.fd = os.open(self.fw.device, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        tty.setraw(self.fd)
        self.parser = FrameParser()
        self.raw = b''
        self.sensor: dict[int, EncoderSensorFrame] = {}
        self.period_us = 1_000_000 // self.fw.config['rate_hz']
        self.k = 0

    def send(self, data: bytes) -> None:
        """Bytes to the board's port, through the kernel before the next period."""
        os.write(self.fd, data)
        time.sleep(0.005)  # a pty hands bytes over through the kernel's work queue: on a busy machine, late

    def period(self, arm: int = 0, pendulum: int = 0, estop: bool = False) -> tuple[float, bool, list]:
        """One device period, the encoders moving to these counts; output and the frames sent."""
        duty, enabled = self.fw.period(self.k * self.period_us, arm, pendulum, estop)
        self.k += 1
        time.sleep(0.001)
        try:
            data = os.read(self.fd, 1 << 16)
        except BlockingIOError:
            data = b''
        self.raw += data
        frames = self.parser.feed(data)
        self.sensor.update((f.seq, f) for f in sensor_frames(frames))
        return duty, enabled, frames

    def settle(self) -> list:
        """The frames still on their way through the pty: read until 50 ms pass without a byte."""
        frames, quiet_since = [], time.monotonic()
        while time.monotonic() - quiet_since < 0.05:
            time.sleep(0.005)
            try:
                data = os.read(self.fd, 1 << 16)
            except BlockingIOError:
                continue
            self.raw += data
            frames += self.parser.feed(data)
            quiet_since = time.monotonic()
        self.sensor.update((f.seq, f) for f in sensor_frames(frames))
        return frames

    def close(self) -> str:
        """Close the port and stop the board; its report."""
        os.close(self.fd)
        return self.fw.close()


def sensor_frames(frames: list) -> list[EncoderSensorFrame]:
    """The encoder sensor frames among ``frames``."""
    return [f for f in frames if isinstance(f, EncoderSensorFrame)]


def encoder_tracking(harness: str, image: str, tmp_path: pathlib.Path, seed: int = 5) -> tuple[list, list]:
    """Both encoders driven through random moves, either way, for 400 periods.

    Up to 20 edges per period on the arm and 15 on the pendulum (20 and 15 kHz of edges at
    1 kHz: an arm at 30 rad/s and a pendulum at 23 rad/s with 4096 counts, 3x what swing-up
    from rest reaches, docs/firmware.md).

    Returns the sensor frames and each period's counts; a frame sampled in period k has counts
    between period k-1's and period k's (the edges come spread over the period). The encoders
    stand still in the first period: the MCU boots in it after the open's reset, and edges
    before its interrupts are attached are lost, as on a board.
    """
    rng = random.Random(seed)
    bench = ImageBench(harness, image, tmp_path)
    counts, frames = [(0, 0)], []
    try:
        frames += sensor_frames(bench.period(0, 0)[2])
        counts.append((0, 0))
        for _ in range(400):
            arm, pendulum = counts[-1]
            counts.append((arm + rng.randint(-20, 20), pendulum + rng.randint(-15, 15)))
            frames += sensor_frames(bench.period(*counts[-1])[2])
        frames += sensor_frames(bench.settle())
        raw, parser = bench.raw, bench.parser
    finally:
        bench.close()
    assert parser.bytes_skipped == 0 and parser.bad_crc == 0
    # byte for byte what frames.py encodes: the stream is the frames, nothing between them (the
    # last one may still be on its way)
    joined = b''.join(f.encode() for f in FrameParser().feed(raw))
    assert raw.startswith(joined) and len(raw) - len(joined) < 24
    return frames, counts


def tracking_errors(frames: list[EncoderSensorFrame], counts: list[tuple[int, int]], hanging: int) -> list:
    """Frames whose counts lie outside the span their period's edges covered."""
    bad = []
    for f in frames:
        (a0, p0), (a1, p1) = counts[f.seq], counts[f.seq + 1]
        pend = f.pendulum_counts - hanging
        if not (min(a0, a1) <= f.arm_counts <= max(a0, a1) and min(p0, p1) <= pend <= max(p0, p1)):
            bad.append((f.seq, f.arm_counts, pend, (a0, a1), (p0, p1)))
    return bad


def test_the_image_sends_frames_py_frames_with_the_counts_of_its_encoder_pins(
        board: tuple[str, str], tmp_path: pathlib.Path) -> None:
    """400 periods of random moves on both encoders: every frame as frames.py encodes it.

    One frame per period, seq from 0 (the open reset the MCU), the device clock 1 ms apart
    (to 60 µs: the Arduino clock's 4 µs steps, the poll loop's and the interrupts' jitter; the
    interrupts' load at higher edge rates is in docs/firmware.md), and every count
    inside the span of the edges its period put on the pins: the interrupt pins, the x4
    decoding and the 32-bit counters of the board layer, on the 8-bit core.
    """
    frames, counts = encoder_tracking(*board, tmp_path)
    assert [f.seq for f in frames] == list(range(len(frames))) and len(frames) >= 400
    steps = np.diff([f.device_time_us for f in frames])
    assert np.all(np.abs(steps - 1000) <= 60), steps
    assert tracking_errors(frames, counts, config_h()['kPendulumCountsPerRev'] // 2) == []
    assert np.ptp([f.arm_counts for f in frames]) > 100 and np.ptp([f.pendulum_counts for f in frames]) > 60


def test_the_image_says_what_it_is_and_reads_theta_pi_hanging(board: tuple[str, str],
                                                               tmp_path: pathlib.Path) -> None:
    """The info frame carries config.h's numbers; after the open's reset, hanging is θ = π, φ = 0."""
    c = config_h()
    bench = ImageBench(*board, tmp_path)
    try:
        bench.period()
        bench.send(InfoRequestFrame().encode())
        frames = bench.period()[2] + bench.period()[2] + bench.settle()
    finally:
        bench.close()
    info = [f for f in frames if isinstance(f, InfoFrame)]
    assert info == [InfoFrame(c['kArmCountsPerRev'], c['kPendulumCountsPerRev'], c['kSupplyMillivolts'],
                              (1, 0, 0), c['kWatchdogMs'], c['kRateHz'])]
    assert bench.fw.info == info[0]  # the boot probe read the same
    sensor = sensor_frames(frames)[0]
    assert (sensor.arm_counts, sensor.pendulum_counts) == (0, c['kPendulumCountsPerRev'] // 2)
    core = BridgeCore('360', 50_000_000, info[0])
    x = core.newest_state(sensor.encode(), build_settings({s.name: s.default for s in SPECS}), 0)
    assert x[0] == 0.0 and x[2] == np.pi


def test_a_configuration_the_image_was_not_built_with_is_refused(board: tuple[str, str]) -> None:
    """Asking the image for another rate than config.h's names the field and both values."""
    with pytest.raises(FirmwareError, match=r'rate_hz = 500: the image was built with 1000'):
        ImageProcess(*board, rate_hz=500)
    with pytest.raises(FirmwareError, match=r"image = '/nonexistent.elf': no such file"):
        ImageProcess(board[0], '/nonexistent.elf')


def test_the_image_watchdog_drives_through_period_n_and_flags_from_n_plus_1(
        board: tuple[str, str], tmp_path: pathlib.Path) -> None:
    """One +6 V command, then none: duty 0.5 for exactly kWatchdogMs periods, then zero and flagged.

    Counted in device periods of the simulated clock: the frames after the command are fresh
    for N = watchdog x rate periods and flagged from N + 1 on, the output enabled as long.
    """
    c = config_h()
    n = c['kWatchdogMs'] * c['kRateHz'] // 1000
    bench = ImageBench(*board, tmp_path)
    try:
        duty, enabled, frames = bench.period()
        assert (duty, enabled) == (0.0, False)
        bench.send(VoltageCommandFrame(1, 6000).encode())
        outputs = [bench.period() for _ in range(n + 6)]
        late = bench.settle()
    finally:
        report = bench.close()
    flags = [bool(f.flags & FLAG_WATCHDOG) for fs in [*(o[2] for o in outputs), late]
             for f in sensor_frames(fs)]
    first = flags.index(False)
    assert flags[first:] == [False] * n + [True] * (len(flags) - first - n), flags
    drive = [(round(d, 4), e) for d, e, _ in outputs]
    start = drive.index((0.5, True))
    assert drive[start:start + n - 1] == [(0.5, True)] * (n - 1) and drive[-1] == (0.0, False), drive
    assert '1 commands' in report and '1 resets by a port open' in report, report


def test_the_image_estop_zeroes_at_once_and_only_a_new_command_drives_again(
        board: tuple[str, str], tmp_path: pathlib.Path) -> None:
    """The e-stop pin high zeroes and flags the output in its period; released, a command is needed.

    Beyond the supply the duty is clamped to ±1 (the direction pin low for negative); a thesis
    command of -32767 is -10 V; the enable bit clear drives nothing.
    """
    supply_v = config_h()['kSupplyMillivolts'] / 1e3
    bench = ImageBench(*board, tmp_path)
    try:
        bench.period()
        bench.send(VoltageCommandFrame(1, -30000).encode())
        assert bench.period()[:2] == (-1.0, True)
        assert bench.period(estop=True)[:2] == (0.0, False)
        pressed = bench.k - 1
        bench.send(VoltageCommandFrame(2, 6000).encode())  # while pressed: not acted on
        assert bench.period(estop=True)[1] is False
        assert bench.period()[1] is False  # released: no command since
        released = bench.k - 1
        bench.send(VoltageCommandFrame(3, 6000).encode())
        assert bench.period()[:2] == (pytest.approx(6.0 / supply_v, abs=1.5e-3), True)
        bench.send(CommandFrame(4, -32767).encode())
        assert bench.period()[0] == pytest.approx(-10.0 / supply_v, abs=1.5e-3)  # PWM steps of 1/400
        bench.send(VoltageCommandFrame(5, 6000, flags=0).encode())
        assert bench.period()[1] is False
        bench.period()
        bench.settle()
    finally:
        bench.close()
    assert bench.sensor[pressed - 1].flags == 0 and bench.sensor[pressed].flags & FLAG_ESTOP
    assert bench.sensor[pressed + 1].flags & FLAG_ESTOP and bench.sensor[released].flags == FLAG_WATCHDOG
    assert bench.sensor[released + 1].flags == 0


def test_the_image_acts_on_the_commands_frames_py_accepts_from_a_damaged_stream(
        board: tuple[str, str], tmp_path: pathlib.Path) -> None:
    """Chunks of commands with damaged ones among them: the output follows the intact ones only.

    Each period gets one chunk: intact voltage commands, commands with a flipped bit (CRC
    refused), cut-off ones and noise; the image's duty is that of the last command frames.py
    accepts from the whole stream so far, whatever the damage around it.
    """
    rng = random.Random(31)
    python = FrameParser()
    bench = ImageBench(*board, tmp_path)
    expected_mv, checked = 0, 0
    try:
        bench.period()
        for k in range(60):
            chunk = b''
            for _ in range(rng.randint(1, 3)):
                frame = bytearray(VoltageCommandFrame(k, rng.randrange(-11000, 11000, 100)).encode())
                kind = rng.random()
                if kind < 0.3:
                    frame[rng.randrange(2, len(frame))] ^= 1 << rng.randrange(8)
                elif kind < 0.45:
                    frame = frame[:rng.randrange(3, len(frame))]
                elif kind < 0.55:
                    frame = bytearray(rng.randrange(256) for _ in range(rng.randrange(1, 8)))
                chunk += bytes(frame)
            accepted = [f for f in python.feed(chunk) if isinstance(f, VoltageCommandFrame)]
            if accepted:
                expected_mv = accepted[-1].voltage_mv
            bench.send(chunk)
            bench.period()  # the chunk may still be coming in at this period's output
            duty, enabled, _ = bench.period()
            if enabled:
                assert duty == pytest.approx(expected_mv / 12000, abs=1.5e-3), (k, duty, expected_mv)
                checked += 1
    finally:
        bench.close()
    assert python.bad_crc > 5 and checked > 30, (python.bad_crc, checked)


def test_the_bring_up_signs_of_eq_2_28_hold_through_the_image_and_the_plant(
        board: tuple[str, str], tmp_path: pathlib.Path) -> None:
    """+2 V for 50 ms on the hanging pendulum, through the image's PWM and the plant behind it.

    The arm's counts go up (+φ), the pendulum's first go down from cpr / 2 (θ below π, the bob
    lagging, eq. 2.25-2.26 with cos θ = -1); hw_bridge's state says the same, φ to half a count
    of the plant's.
    """
    fw = ImageProcess(*board, link=str(tmp_path / 'tty'))
    fd = os.open(fw.device, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    tty.setraw(fd)
    plant = FirmwarePlant(fw, x0=(0.0, 0.0, np.pi, 0.0), release_after=1)
    data, phi = b'', []  # φ at each period's start: the counts its edges lead to
    try:
        for k in range(50):
            os.write(fd, VoltageCommandFrame(k, 2000).encode())
            time.sleep(0.002)
            phi.append(plant.plant.state[0])
            plant.step(k * 1e-3)
            plant.periods += 1
            try:
                data += os.read(fd, 1 << 16)
            except BlockingIOError:
                pass
    finally:
        os.close(fd)
        fw.close()
    frames = sensor_frames(FrameParser().feed(data))
    assert frames[-1].arm_counts > 0 and frames[-1].pendulum_counts < 2048, frames[-1]
    core = BridgeCore('360', 50_000_000, fw.info)
    x = core.newest_state(data, build_settings({s.name: s.default for s in SPECS}), 0)
    assert x[0] > 0 and x[1] > 0 and x[2] < np.pi and x[3] < 0, x
    # the newest frame, period j's, was sampled on the way from φ(j - 1) to φ(j), to half a count
    j = frames[-1].seq
    assert min(phi[j - 1], phi[j]) - np.pi / 4096 <= x[0] <= max(phi[j - 1], phi[j]) + np.pi / 4096


def build_image_with(tmp_path: pathlib.Path, replace: tuple[str, str]) -> str:
    """The Mega image built again from a copy of the firmware with one text of config.h replaced."""
    src = tmp_path / 'firmware'
    shutil.copytree(FIRMWARE, src)
    config = src / 'boards' / 'mega2560' / 'config.h'
    text = config.read_text()
    assert replace[0] in text
    config.write_text(text.replace(*replace))
    build = tmp_path / 'build'
    core = pathlib.Path(os.environ[IMAGE_ENV]).parent / 'core'
    if core.is_dir():  # the Arduino core as the setup built it: only the project's code again
        shutil.copytree(core, build / 'mega2560' / 'core', copy_function=shutil.copy2)
    subprocess.run(['make', '-s', '-C', str(src), f'BUILD={build}', 'board'], check=True,
                   capture_output=True, timeout=600)
    return str(build / 'mega2560' / 'furuta_firmware.elf')


@pytest.mark.parametrize('swap', [
    ('kArmA = 2, kArmB = 3', 'kArmA = 18, kArmB = 3'),                # arm A on the pendulum's INT3
    ('kPendulumA = 18, kPendulumB = 19', 'kPendulumA = 19, kPendulumB = 2'),  # B on the arm's INT4
], ids=['arm-A-on-pin-18', 'pendulum-B-on-pin-2'])
def test_an_encoder_pin_moved_in_config_h_fails_the_tracking_check(
        board: tuple[str, str], tmp_path: pathlib.Path, swap: tuple[str, str]) -> None:
    """The check above on an image whose config.h wires an encoder to the wrong interrupt pin.

    Built from a copy of the firmware here; the board under simavr keeps the reference wiring,
    as the copper of a real one would, so the counts go wrong and the check says so.
    """
    image = build_image_with(tmp_path, swap)
    frames, counts = encoder_tracking(board[0], image, tmp_path)
    assert len(tracking_errors(frames, counts, config_h()['kPendulumCountsPerRev'] // 2)) > len(frames) // 2


def test_a_pwm_pin_moved_in_config_h_drives_nothing_the_board_reads(board: tuple[str, str],
                                                                    tmp_path: pathlib.Path) -> None:
    """The PWM moved to pin 9 (OC2B): Timer1 is set up as before, but pin 11 is never an output.

    The board reads OC1A on pin 11 (PB5): a command that drives duty 0.5 on the reference image
    drives nothing here.
    """
    image = build_image_with(tmp_path, ('kPwmPin = 11', 'kPwmPin = 9'))
    bench = ImageBench(board[0], image, tmp_path)
    try:
        bench.period()
        bench.send(VoltageCommandFrame(1, 6000).encode())
        duty, enabled, _ = bench.period()
    finally:
        bench.close()
    assert enabled and duty == 0.0
