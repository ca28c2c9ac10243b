"""The reference firmware's native build against frames.py and the plant: codec, watchdog, e-stop.

The native build (``make setup`` writes it; env.sh names it in FURUTA_FIRMWARE_HOST) is the
firmware's own logic (firmware/src) over the host hardware layer, so what is checked here is
what runs on the board, but for its hardware layer. Random inputs come from fixed seeds: a
CRC-16 lets a random 16-bit pattern through once in 65536, so a stream with thousands of damaged
frames may by chance hold one that passes; with a fixed seed that outcome is the same every
run, and the firmware must then agree with frames.py on it too.
"""

from __future__ import annotations

import os
import pathlib
import random
import subprocess
import time
import tty

import numpy as np
import pytest

from furuta_hw_bridge.bridge import BridgeCore, build_settings
from furuta_hw_bridge.emulator import encoder_counts
from furuta_hw_bridge.firmware_plant import FIRMWARE_ENV, FirmwareError, FirmwarePlant, FirmwareProcess
from furuta_hw_bridge.frames import (
    FLAG_ESTOP,
    FLAG_WATCHDOG,
    CommandFrame,
    EncoderSensorFrame,
    FrameParser,
    InfoFrame,
    InfoRequestFrame,
    VoltageCommandFrame,
    decode,
)
from furuta_hw_bridge.ros_parameters import SPECS

N_FRAMES = 100_000
MAX_FRAME = 24  # bytes, the longest frame type


@pytest.fixture(scope='module')
def firmware() -> str:
    """Path of the native build; a missing one fails (the suite's setup builds it)."""
    path = os.environ.get(FIRMWARE_ENV, '')
    assert path and os.access(path, os.X_OK), f'{FIRMWARE_ENV} = {path!r}: run `make setup` first'
    return path


def codec(firmware: str, requests: list[str]) -> list[str]:
    """Answers of ``furuta_firmware_host --codec`` to the request lines."""
    out = subprocess.run([firmware, '--codec'], input='\n'.join(requests) + '\n', capture_output=True,
                         text=True, check=True, timeout=120)
    return out.stdout.splitlines()


def random_device_frame(rng: random.Random) -> EncoderSensorFrame | InfoFrame:
    """A random frame the board sends: 80 % sensor frames, 20 % info frames."""
    if rng.random() < 0.8:
        return EncoderSensorFrame(rng.randrange(1 << 16), rng.randrange(-(1 << 31), 1 << 31),
                                  rng.randrange(-(1 << 31), 1 << 31), rng.randrange(1 << 32),
                                  rng.randrange(256))
    return InfoFrame(rng.randrange(1 << 32), rng.randrange(1 << 32), rng.randrange(1 << 16),
                     (rng.randrange(256), rng.randrange(256), rng.randrange(256)),
                     rng.randrange(1 << 16), rng.randrange(1 << 16))


def random_host_frame(rng: random.Random) -> CommandFrame | VoltageCommandFrame | InfoRequestFrame:
    """A random frame the bridge sends: info requests, thesis commands and voltage commands."""
    kind = rng.random()
    if kind < 0.1:
        return InfoRequestFrame()
    cls = CommandFrame if kind < 0.4 else VoltageCommandFrame
    return cls(rng.randrange(1 << 16), rng.randrange(-32768, 32768), rng.randrange(256))


def test_the_firmware_encodes_every_device_frame_as_frames_py(firmware: str) -> None:
    """1e5 random encoder sensor and info frames: the firmware's bytes are frames.py's."""
    rng = random.Random(18)
    frames = [random_device_frame(rng) for _ in range(N_FRAMES)]
    requests = [(f'S {f.flags} {f.seq} {f.arm_counts} {f.pendulum_counts} {f.device_time_us}'
                 if isinstance(f, EncoderSensorFrame) else
                 f'I {f.arm_counts_per_rev} {f.pendulum_counts_per_rev} {f.supply_mv} '
                 f'{" ".join(map(str, f.firmware_version))} {f.watchdog_ms} {f.rate_hz}') for f in frames]
    answers = codec(firmware, requests)
    assert len(answers) == N_FRAMES
    mismatched = [(f, a) for f, a in zip(frames, answers, strict=True) if bytes.fromhex(a[2:]) != f.encode()]
    assert not mismatched, mismatched[:3]
    assert all(decode(bytes.fromhex(a[2:])) == f for f, a in zip(frames[:1000], answers[:1000], strict=True))


def parse_answers(lines: list[str]) -> tuple[list[bytes], list[tuple[int, ...]], tuple[int, ...]]:
    """Accepted frames, decoded host frames and the counters of one ``P`` request's answer."""
    accepted = [bytes.fromhex(x[2:]) for x in lines if x.startswith('F ')]
    host = [tuple(map(int, x[2:].split())) for x in lines if x.startswith('H ')]
    counters = tuple(map(int, lines[-1][2:].split()))
    return accepted, host, counters


def parse_streams(answers: list[str]) -> list[tuple[list[bytes], list[tuple[int, ...]], tuple[int, ...]]]:
    """The answers to several ``P`` requests, split at their counter lines and parsed."""
    chunks, chunk = [], []
    for line in answers:
        chunk.append(line)
        if line.startswith('C '):
            chunks.append(parse_answers(chunk))
            chunk = []
    return chunks


def test_the_firmware_decodes_every_host_frame_as_frames_py(firmware: str) -> None:
    """1e5 random host frames in 100 streams: the firmware reads the fields frames.py wrote.

    Command, voltage command and info request frames, every one accepted.
    """
    rng = random.Random(1818)
    streams = [[random_host_frame(rng) for _ in range(N_FRAMES // 100)] for _ in range(100)]
    chunks = parse_streams(codec(firmware, ['P ' + b''.join(f.encode() for f in s).hex() for s in streams]))
    assert len(chunks) == 100
    for frames, (accepted, host, counters) in zip(streams, chunks, strict=True):
        assert accepted == [f.encode() for f in frames]
        assert counters == (len(frames), 0, 0, 0)
        expected = [(4, 0, 0, 0) if isinstance(f, InfoRequestFrame) else
                    (2 if isinstance(f, CommandFrame) else 6, f.flags, f.seq,
                     f.voltage if isinstance(f, CommandFrame) else f.voltage_mv) for f in frames]
        assert host == expected


def damaged_stream(rng: random.Random, n_frames: int) -> tuple[bytes, int]:
    """Frames with damage between and inside them; returns the bytes and how many are intact."""
    out, intact = bytearray(), 0
    for _ in range(n_frames):
        frame = bytearray(random_host_frame(rng).encode() if rng.random() < 0.5
                          else random_device_frame(rng).encode())
        damage = rng.random()
        if damage < 0.15:  # one byte changed: a CRC-16 catches every error burst of 16 bits or less
            i = rng.randrange(len(frame))
            frame[i] ^= rng.randrange(1, 256)
        elif damage < 0.3:  # cut short: the next frame's bytes complete it
            del frame[rng.randrange(1, len(frame)):]
        elif damage < 0.4:  # zeroed from somewhere on
            i = rng.randrange(2, len(frame))
            frame[i:] = bytes(len(frame) - i)
        else:
            intact += 1
        out += frame
        if rng.random() < 0.1:  # garbage between frames, sync bytes included
            out += bytes(rng.choice((0xA5, 0x5A, rng.randrange(256))) for _ in range(rng.randrange(1, 8)))
    # the line goes on: bytes after the last frame let a parser decide on a frame cut short
    # there, which waits for as many bytes as its type says
    return bytes(out) + bytes(2 * MAX_FRAME), intact


def test_crc_and_length_errors_are_refused_as_frames_py_refuses_them(firmware: str) -> None:
    """Damaged streams: the firmware accepts and counts exactly what frames.FrameParser does.

    200 streams of 100 frames, 40 % damaged (a changed byte, cut short, zeroed) with garbage
    between them; with these seeds that is every intact frame and nothing else.
    """
    rng = random.Random(2718)
    streams = [damaged_stream(rng, 100) for _ in range(200)]
    chunks = parse_streams(codec(firmware, ['P ' + s.hex() for s, _ in streams]))
    refused = 0
    assert len(chunks) == 200
    for (stream, intact), (accepted, _, counters) in zip(streams, chunks, strict=True):
        python = FrameParser()
        frames = python.feed(stream)
        assert accepted == [f.encode() for f in frames]
        assert counters == (python.frames_ok, python.bad_crc, python.bad_type, python.bytes_skipped)
        assert len(accepted) == intact
        refused += python.bad_crc
    assert refused > 1000  # the damage was there to refuse


class Bench:
    """The test as hw_bridge: the firmware's pty opened raw, periods driven one by one."""

    def __init__(self, firmware: str, tmp_path: pathlib.Path, **config: int) -> None:
        self.fw = FirmwareProcess(firmware, link=str(tmp_path / 'tty'), **config)
        self.fd = os.open(self.fw.device, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        tty.setraw(self.fd)
        self.parser = FrameParser()
        self.period_us = 1_000_000 // config.get('rate_hz', 1000)
        self.k = 0

    def send(self, frame: CommandFrame | VoltageCommandFrame | InfoRequestFrame) -> None:
        """Write one frame to the board's port."""
        os.write(self.fd, frame.encode())
        time.sleep(0.002)  # a pty hands bytes over through the kernel's work queue, not at once

    def period(self, estop: bool = False, x: tuple[float, ...] = (0.0, 0.0, np.pi, 0.0)
               ) -> tuple[float, bool, list]:
        """One firmware period at the next tick; its output and the frames it sent."""
        arm, pendulum = encoder_counts(x, self.fw.config['arm_cpr'], self.fw.config['pendulum_cpr'])
        duty, enabled = self.fw.period(self.k * self.period_us, arm, pendulum, estop)
        self.k += 1
        time.sleep(0.002)
        try:
            data = os.read(self.fd, 4096)
        except BlockingIOError:
            data = b''
        return duty, enabled, self.parser.feed(data)

    def close(self) -> str:
        """Close the port and stop the firmware; its report."""
        os.close(self.fd)
        return self.fw.close()


def test_the_watchdog_zeroes_the_output_in_the_first_period_past_it(firmware: str,
                                                                     tmp_path: pathlib.Path) -> None:
    """The watchdog zeroes and flags the output at the first period more than 20 ms on.

    1 kHz, watchdog 20 ms, 12 V supply: 6 V drives duty 0.5 at once; then no more commands.
    """
    bench = Bench(firmware, tmp_path, rate_hz=1000, watchdog_ms=20, supply_mv=12000)
    try:
        duty, enabled, frames = bench.period()
        assert (duty, enabled) == (0.0, False) and frames[0].flags & FLAG_WATCHDOG  # no command yet
        bench.send(VoltageCommandFrame(1, 6000))
        k_command = bench.k
        outputs = [bench.period() for _ in range(25)]
        drive = [enabled for _, enabled, _ in outputs]
        assert drive == [True] * 21 + [False] * 4, drive  # periods k+0 .. k+20 are within 20 ms
        assert outputs[0][0] == pytest.approx(0.5)
        flags = [f.flags for _, _, fs in outputs for f in fs]
        assert [bool(f & FLAG_WATCHDOG) for f in flags] == [False] * 21 + [True] * 4
        seqs = [f.seq for _, _, fs in outputs for f in fs]
        assert seqs == list(range(k_command, k_command + 25))  # one frame per period
    finally:
        report = bench.close()
    assert '26 periods' in report and '1 commands' in report, report


def test_the_estop_zeroes_at_once_and_only_a_new_command_drives_again(firmware: str,
                                                                      tmp_path: pathlib.Path) -> None:
    """The e-stop zeroes and flags the output in the period it is pressed.

    Released: still no output until the next command. Commands beyond the supply are clamped
    to duty ±1; a thesis-board command is ±32767 = ±10 V; the enable bit clear is no output.
    """
    bench = Bench(firmware, tmp_path, rate_hz=500, watchdog_ms=50, supply_mv=24000)
    try:
        bench.send(VoltageCommandFrame(1, -30000))
        assert bench.period()[:2] == (-1.0, True)
        duty, enabled, frames = bench.period(estop=True)
        assert (duty, enabled) == (0.0, False) and frames[-1].flags == FLAG_ESTOP
        bench.send(VoltageCommandFrame(2, 12000))  # while pressed: not acted on
        assert bench.period(estop=True)[1] is False
        duty, enabled, frames = bench.period()
        assert enabled is False and frames[-1].flags == FLAG_WATCHDOG  # released: no command since
        bench.send(VoltageCommandFrame(3, 12000))
        assert bench.period()[:2] == (0.5, True)
        bench.send(CommandFrame(4, -32767))  # the thesis board's command: -10 V
        assert bench.period()[0] == pytest.approx(-10.0 / 24.0, abs=1e-4)
        bench.send(VoltageCommandFrame(5, 12000, flags=0))  # enable bit clear: no output
        assert bench.period()[1] is False
    finally:
        bench.close()


def test_the_pwm_offset_gives_back_the_bridges_dead_band(firmware: str, tmp_path: pathlib.Path) -> None:
    """``--dead-band-mv 300``: a nonzero command gets 0.3 V in its own direction; zero stays zero.

    The duty is (V ± 0.3 V) / 12 V, still clamped to ±1. Behind an H-bridge that loses its
    first 0.3 V (FirmwarePlant's ``hbridge_dead_band_v``) the motor then gets the commanded
    6 V; without the offset it gets 5.7 V, 5 % of the torque lost.
    """
    duties = {}
    for offset_mv in (300, 0):
        (tmp_path / str(offset_mv)).mkdir()
        bench = Bench(firmware, tmp_path / str(offset_mv), rate_hz=1000, watchdog_ms=50, supply_mv=12000,
                      dead_band_mv=offset_mv)
        try:
            outputs = []
            for seq, mv in enumerate((6000, -6000, 0, 11800)):
                bench.send(VoltageCommandFrame(seq, mv))
                outputs.append(bench.period()[:2])
            bench.send(CommandFrame(9, -32767))  # the thesis board's -10 V
            outputs.append(bench.period()[:2])
            duties[offset_mv] = outputs
            if offset_mv:
                bridge = FirmwarePlant(bench.fw, hbridge_dead_band_v=0.3)
                bench.send(VoltageCommandFrame(10, 6000))
                bridge.duty, bridge.enabled = bench.period()[:2]
                with_offset = bridge.torque()
        finally:
            bench.close()
    assert all(enabled for _, enabled in duties[300])
    np.testing.assert_allclose([d for d, _ in duties[300]], [0.525, -0.525, 0.0, 1.0, -10.3 / 12.0],
                               atol=1e-4)
    np.testing.assert_allclose([d for d, _ in duties[0]], [0.5, -0.5, 0.0, 11.8 / 12.0, -10.0 / 12.0],
                               atol=1e-4)
    scaling = bridge.scaling
    np.testing.assert_allclose(with_offset, scaling.hbridge_torque(6.0, 0.0), rtol=1e-3)
    bridge.duty = 0.5  # the same command without the offset: the bridge keeps 0.3 V of it
    np.testing.assert_allclose(bridge.torque(), scaling.hbridge_torque(5.7, 0.0), rtol=1e-6)


def test_a_bad_dead_band_is_refused_by_name(firmware: str) -> None:
    """Out of range for the native build, or a negative simulated bridge band: named with the value."""
    with pytest.raises(FirmwareError, match=r'--dead-band-mv = -1: must be an integer in \[0, 32767\]'):
        FirmwareProcess(firmware, dead_band_mv=-1)
    fw = FirmwareProcess(firmware)
    try:
        with pytest.raises(ValueError, match=r'hbridge_dead_band_v = -0.1: must be a voltage >= 0'):
            FirmwarePlant(fw, hbridge_dead_band_v=-0.1)
    finally:
        fw.close()


def test_the_board_says_what_it_is_and_reports_theta_pi_hanging(firmware: str,
                                                                 tmp_path: pathlib.Path) -> None:
    """The info frame carries the configuration; hanging reads θ = π exactly, φ = 0.

    At power-up, through BridgeCore as hw_bridge reads them.
    """
    bench = Bench(firmware, tmp_path, rate_hz=1000, watchdog_ms=50, supply_mv=12000, arm_cpr=2000,
                  pendulum_cpr=4000)
    try:
        bench.send(InfoRequestFrame())
        _, _, frames = bench.period()
    finally:
        bench.close()
    sensor, info = frames
    assert info == InfoFrame(2000, 4000, 12000, (1, 0, 0), 50, 1000)
    assert (sensor.arm_counts, sensor.pendulum_counts) == (0, 2000)
    core = BridgeCore('360', 50_000_000, info)
    x = core.newest_state(sensor.encode(), build_settings({s.name: s.default for s in SPECS}), 0)
    assert x[0] == 0.0 and x[2] == np.pi


def test_a_missing_native_build_is_named() -> None:
    """No executable at the path: the error says which path and how to build it."""
    with pytest.raises(FirmwareError, match=r"firmware = '/nonexistent/fw': not an executable"):
        FirmwareProcess('/nonexistent/fw')


def test_the_board_build_fits_the_mega2560(firmware: str) -> None:
    """The suite's setup also built the Mega 2560 image, and it fits the board.

    Within its 253952 bytes of flash (the bootloader's part excluded) and 8 KiB of RAM.
    """
    elf = pathlib.Path(firmware).parents[1] / 'mega2560' / 'furuta_firmware.elf'
    assert (elf.with_suffix('.hex')).stat().st_size > 0
    sizes = subprocess.run(['avr-size', str(elf)], capture_output=True, text=True, check=True).stdout
    text, data, bss = map(int, sizes.splitlines()[1].split()[:3])
    assert text + data < 253952 and data + bss < 8192, sizes


def test_the_bring_up_sign_checks_hold_through_the_firmware_and_the_plant(
        firmware: str, tmp_path: pathlib.Path) -> None:
    """docs/firmware.md's bring-up checks, on the native firmware with the plant behind it.

    The pendulum hanging, +2 V for 50 ms: the arm's counts go up (+φ) and the pendulum's first
    go down from cpr / 2 (θ below π: the bob lags behind the arm, eq. 2.25-2.26 with cos θ = -1);
    hw_bridge's state says the same. The sign convention of eq. 2.28 in counts.
    """
    from furuta_hw_bridge.firmware_plant import FirmwarePlant

    fw = FirmwareProcess(firmware, rate_hz=1000, watchdog_ms=50, supply_mv=12000,
                         link=str(tmp_path / 'tty'))
    fd = os.open(fw.device, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    tty.setraw(fd)
    plant = FirmwarePlant(fw, x0=(0.0, 0.0, np.pi, 0.0), release_after=1)
    try:
        for k in range(50):
            os.write(fd, VoltageCommandFrame(k, 2000).encode())
            time.sleep(0.0005)
            sampled = plant.plant.state[0]  # the firmware samples before the plant's advance
            plant.step(k * 1e-3)
            plant.periods += 1
        time.sleep(0.002)
        data = os.read(fd, 1 << 16)
    finally:
        os.close(fd)
        fw.close()
    frames = [f for f in FrameParser().feed(data) if isinstance(f, EncoderSensorFrame)]
    assert frames[-1].arm_counts > 0 and frames[-1].pendulum_counts < 2048, frames[-1]
    core = BridgeCore('360', 50_000_000, InfoFrame(4096, 4096, 12000, (1, 0, 0), 50, 1000))
    x = core.newest_state(data, build_settings({s.name: s.default for s in SPECS}), 0)
    assert x[0] > 0 and x[1] > 0 and x[2] < np.pi and x[3] < 0, x
    np.testing.assert_allclose(x[0], sampled, atol=np.pi / 4096)  # to half a count


def stop_or_explain(proc: subprocess.Popen, timeout_s: float = 10.0) -> None:
    """SIGINT ``proc``; if it has not ended ``timeout_s`` later, fail with where its Python waits.

    firmware_plant did not end within 10 s of SIGINT in two suite runs started in the background
    (SIGINT inherited ignored: test_sigint_stops_the_plant_even_when_started_with_sigint_ignored);
    should it happen again, the stacks (py-spy) and what it printed are what it needs.
    """
    import shutil
    import signal

    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=timeout_s)
        return
    except subprocess.TimeoutExpired:
        pass
    spy = shutil.which('py-spy')
    stacks = (subprocess.run([spy, 'dump', '--pid', str(proc.pid)], capture_output=True, text=True,
                             timeout=30).stdout if spy else 'py-spy not found')
    proc.kill()
    out = proc.communicate()[0] if proc.stdout else ''
    pytest.fail(f'pid {proc.pid} still running {time.monotonic() - sent:.1f} s after SIGINT; '
                f'its stacks:\n{stacks}\nits output: {out!r}')


@pytest.mark.parametrize('module', ['firmware_plant', 'emulator'])
def test_sigint_stops_the_plant_even_when_started_with_sigint_ignored(firmware: str, module: str) -> None:
    """Started as ``cmd &`` from a script (SIGINT inherited ignored), SIGINT still ends it, with its report.

    A suite run launched in the background once left firmware_plant running 10 s after the
    test's SIGINT: Python installs no KeyboardInterrupt handler over an inherited SIG_IGN.
    """
    import signal
    import subprocess as sp
    import sys

    args = ['--firmware', firmware] if module == 'firmware_plant' else []
    proc = sp.Popen([sys.executable, '-m', f'furuta_hw_bridge.{module}', *args], stdout=sp.PIPE, text=True,
                    preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    assert proc.stdout.readline().startswith('/dev/pts/')
    stop_or_explain(proc)
    assert proc.returncode == 0 and 'periods' in proc.stdout.read()


def test_frame_tool_board_brings_up_the_native_firmware(firmware: str, tmp_path: pathlib.Path) -> None:
    """docs/firmware.md's bring-up tool against firmware_sim in real time, pendulum hanging.

    It names the board, +2 V for 0.3 s turns the arm to +φ with θ going below π first, and the
    board flags its output zeroed after the last command: the firmware's 50 ms watchdog, plus
    whatever this shared machine adds (bounded at 0.5 s here; the exact period is asserted by
    the deterministic watchdog test above).
    """
    import subprocess as sp
    import sys

    import serial

    from furuta_hw_bridge.bring_up import bring_up

    link = tmp_path / 'tty'
    sim = sp.Popen([sys.executable, '-m', 'furuta_hw_bridge.firmware_plant', '--firmware', firmware,
                    '--theta0', str(np.pi), '--release-after', '1', '--link', str(link)],
                   stdout=sp.PIPE, text=True)
    try:
        assert sim.stdout.readline().startswith('/dev/pts/')
        lines: list[str] = []
        with serial.Serial(str(link), 1_000_000, timeout=0.005) as port:
            result = bring_up(port, 2.0, 0.3, say=lines.append)
    finally:
        stop_or_explain(sim)
    assert lines[0].startswith('encoder board, firmware 1.0.0, 4096 / 4096 counts'), lines[0]
    assert result.theta_start_rad == np.pi and result.phi_start_rad == 0.0
    assert result.phi_end_rad > 0.05 and result.theta_min_rad < np.pi - 0.01, result
    assert result.watchdog_after_s is not None and 0.0 < result.watchdog_after_s < 0.5, result
    assert not result.estop_seen


def test_firmware_sim_tells_command_gaps_on_the_device_clock_and_the_estop_from_a_trip(
        firmware: str, tmp_path: pathlib.Path) -> None:
    """The plant behind the firmware counts commands, not periods the output drove.

    1 kHz, watchdog 20 ms: after the release, a 16 ms gap is reported (over half the watchdog),
    the e-stop (pressed, released, a command) is not a watchdog trip, a 25 ms silence is one.
    """
    fw = FirmwareProcess(firmware, rate_hz=1000, watchdog_ms=20, link=str(tmp_path / 'tty'))
    plant = FirmwarePlant(fw, release_after=2)
    fd = os.open(fw.device, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    tty.setraw(fd)

    def periods(n: int, command: bool = False) -> None:
        for _ in range(n):
            if command:
                os.write(fd, VoltageCommandFrame(plant.periods % 65536, 1000).encode())
                time.sleep(0.002)  # through the kernel's work queue before the period
            plant.step(time.monotonic())
            plant.periods += 1
            try:
                os.read(fd, 4096)  # the board's frames, not looked at here
            except BlockingIOError:
                pass
    try:
        periods(5, command=True)
        assert plant.released and plant.longest_device_gap_s == pytest.approx(1e-3)
        periods(15)
        periods(1, command=True)  # 16 periods after the last
        plant.estop = True
        periods(3)
        plant.estop = False
        periods(2)
        periods(3, command=True)
        assert plant.watchdog_trips == 0 and plant.estop_presses == 1
        periods(25)
        assert plant.watchdog_trips == 1
        report = plant.timing_report()
    finally:
        os.close(fd)
        fw.close()
    assert plant.long_gaps[0][1] == pytest.approx(16e-3) and plant.long_gap_count == 1, plant.long_gaps
    assert 'longest command gap' in report and '(device clock 16.0 ms)' in report, report
    assert '1 over 10 ms (16.0 ms at' in report and 'e-stop pressed 1x' in report, report
    assert report.endswith('1 watchdog trips'), report
