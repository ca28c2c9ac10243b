"""Frame parser under fuzzing, device scaling, θ selection, and the emulator over a real pty."""

import math
import os
import random
import time
import tty

import pytest

from furuta_hw_bridge.emulator import DeviceEmulator
from furuta_hw_bridge.frames import (
    FLAG_ENABLE,
    FLAG_WATCHDOG,
    CommandFrame,
    EncoderSensorFrame,
    FrameParser,
    InfoFrame,
    InfoRequestFrame,
    SensorFrame,
    VoltageCommandFrame,
)
from furuta_hw_bridge.scaling import DeviceScaling, ThetaSelector


def test_parser_survives_a_million_random_and_mutated_frames() -> None:
    """≥ 1e6 frames: random bytes, bit flips, truncations, duplicates; no crash, CRC counted."""
    rng = random.Random(42)
    parser = FrameParser()
    valid_sent = 0
    good = [SensorFrame(i, rng.randrange(-2**31, 2**31), 0, 0, 0, 0, i).encode() for i in range(64)]
    good += [CommandFrame(i, rng.randrange(-32767, 32768)).encode() for i in range(64)]
    for _ in range(10_000):
        chunk = bytearray()
        for _frame in range(100):  # 100 frames per batch -> 1e6 in all
            frame = bytearray(rng.choice(good))
            kind = rng.randrange(6)
            if kind == 0:
                frame[rng.randrange(len(frame))] ^= 1 << rng.randrange(8)   # bit flip
            elif kind == 1:
                frame = frame[:rng.randrange(len(frame))]                     # truncated
            elif kind == 2:
                frame = bytearray(rng.randbytes(rng.randrange(1, 30)))        # garbage
            else:
                valid_sent += 1
            chunk += frame
        out = parser.feed(bytes(chunk))
        assert all(isinstance(f, (SensorFrame, CommandFrame)) for f in out)
    assert parser.bad_crc > 10_000
    # every intact frame that was not swallowed by a neighbouring corruption comes out
    assert 0.9 * valid_sent < parser.frames_ok <= valid_sent + parser.bad_crc
    assert len(parser._buffer) < 64  # bounded


def test_scaling_round_trips_and_clamps_the_voltage() -> None:
    """Encoder and DAC scaling; u = k_u M clamped to ±10 V; NaN gives 0 V."""
    s = DeviceScaling()
    assert s.encoder_to_phi(s.phi_to_encoder(1.2345)) == pytest.approx(1.2345, abs=1e-4)
    counts, volts = s.torque_to_command(0.5)
    assert volts == pytest.approx(5.48) and s.command_to_torque(counts) == pytest.approx(0.5, 1e-3)
    assert s.torque_to_command(5.0)[1] == 10.0 and s.torque_to_command(-5.0)[1] == -10.0
    assert s.torque_to_command(math.nan) == (0, 0.0)
    with pytest.raises(ValueError, match='k_u'):
        DeviceScaling(k_u=0.0)


def test_theta_selector_switches_with_hysteresis() -> None:
    """auto: top potentiometer near upright, 360° beyond, no chatter in between."""
    sel = ThetaSelector('auto')
    assert sel.select(0.3, 0.31) == 0.31            # inside switch_in: top
    assert sel.select(0.6, 0.61) == 0.61            # between: stays on top
    assert sel.select(0.8, 1.04) == 0.8             # beyond switch_out: 360°
    assert sel.select(0.6, 0.61) == 0.6             # between: stays on 360°
    assert ThetaSelector('360').select(0.1, 0.2) == 0.1
    with pytest.raises(ValueError, match='theta_source'):
        ThetaSelector('left')


def test_emulator_over_a_pty_applies_commands_and_trips_its_watchdog() -> None:
    """The emulated board moves the arm on a command and zeroes the output when commands stop."""
    master, slave = os.openpty()
    tty.setraw(slave)
    trips = []
    emulator = DeviceEmulator(master, rate_hz=1000, watchdog=0.02, x0=(0.0, 0.0, math.pi, 0.0),
                              release_after=1, on_trip=trips.append)
    os.set_blocking(slave, False)
    parser = FrameParser()
    now = time.monotonic()
    for k in range(50):
        os.write(slave, CommandFrame(k, 6000, FLAG_ENABLE).encode())
        emulator.step(now + k * 1e-3)
    frames = parser.feed(os.read(slave, 65536))
    assert frames and frames[-1].encoder > 0 and not frames[-1].flags & FLAG_WATCHDOG
    for k in range(50, 100):  # no more commands
        emulator.step(now + k * 1e-3)
    frames = parser.feed(os.read(slave, 65536))
    assert frames[-1].flags & FLAG_WATCHDOG and emulator.volts == 0.0
    # the first period more than 20 ms after the last command (at 49 ms) zeroed it, and said so
    assert len(trips) == 1 and 0.020 <= trips[0] <= 0.021 + 1e-9, trips
    moved = emulator.plant.state[0]
    assert moved > 0
    emulator.reset_requested = True  # SIGUSR1: back to x0, held until release_after commands
    emulator.step(now + 0.1)
    assert tuple(emulator.plant.state) == (0.0, 0.0, math.pi, 0.0) and emulator.commands_received == 0
    emulator.step(now + 0.101)
    assert tuple(emulator.plant.state) == (0.0, 0.0, math.pi, 0.0)  # held: no command since
    os.close(master)
    os.close(slave)


def test_the_emulator_plays_an_encoder_board_as_the_firmware_does() -> None:
    """--board encoder answers info requests, counts as the firmware and drives a DC motor.

    The info frame follows the period's sensor frame, the counts read θ = π hanging (cpr / 2),
    and 6 V on a 12 V supply is M = k_t (V - k_m φ̇) / R_m: the arm turns positive.
    """
    master, slave = os.openpty()
    tty.setraw(slave)
    emulator = DeviceEmulator(master, rate_hz=1000, watchdog=0.05, x0=(0.0, 0.0, math.pi, 0.0),
                              release_after=1, board='encoder')
    os.set_blocking(slave, False)
    parser = FrameParser()
    os.write(slave, InfoRequestFrame().encode())
    time.sleep(0.002)
    emulator.step(0.0)
    time.sleep(0.002)
    sensor, info = parser.feed(os.read(slave, 4096))
    assert isinstance(info, InfoFrame) and info.arm_counts_per_rev == 4096 and info.watchdog_ms == 50
    assert (sensor.arm_counts, sensor.pendulum_counts, sensor.flags) == (0, 2048, FLAG_WATCHDOG)
    os.write(slave, VoltageCommandFrame(1, 6000).encode())
    time.sleep(0.002)
    emulator.step(0.001)
    s = emulator.scaling
    phi_dot = emulator.plant.state[1]  # one period of motion: the back-EMF is there already
    assert 0 < phi_dot < 1.0
    assert emulator.torque() == pytest.approx(s.motor_k_t_nm_per_a * (6.0 - s.motor_k_m_v_s_per_rad * phi_dot)
                                              / s.motor_r_ohm, rel=1e-9)
    for k in range(2, 40):
        os.write(slave, VoltageCommandFrame(k, 6000).encode())
        time.sleep(0.0005)
        emulator.step(k * 1e-3)
    time.sleep(0.002)
    frames = [f for f in parser.feed(os.read(slave, 65536)) if isinstance(f, EncoderSensorFrame)]
    assert frames[-1].arm_counts > 0 and not frames[-1].flags & FLAG_WATCHDOG
    with pytest.raises(ValueError, match="board = 'usb': must be 'thesis' or 'encoder'"):
        DeviceEmulator(master, board='usb')
    os.close(master)
    os.close(slave)


@pytest.mark.parametrize('catch_up', [True, False])
def test_a_late_device_catches_up_or_starts_its_schedule_over(monkeypatch: pytest.MonkeyPatch,
                                                              catch_up: bool) -> None:
    """One period that takes 3.5 periods: run back to back after it, or started over from it.

    On a clock of the test's own (time.monotonic and time.sleep replaced), 1 kHz: a device that
    keeps the wall's time (the native firmware, the emulator) runs the three missed periods at
    once; one whose own clock is simulated (the image under simavr) goes on one period apart,
    never faster than real time.
    """
    from furuta_hw_bridge import emulator

    clock = [0.0]
    monkeypatch.setattr(emulator.time, 'monotonic', lambda: clock[0])
    monkeypatch.setattr(emulator.time, 'sleep', lambda s: clock.__setitem__(0, clock[0] + s))
    starts: list[float] = []

    class Device(emulator.PacedPlant):
        def device_period(self, now: float) -> None:
            starts.append(now)
            clock[0] += 3.5e-3 if len(starts) == 5 else 0.1e-3

    device = Device(rate_hz=1000, x0=(0.0, 0.0, 0.1, 0.0), release_after=0, scaling=None,
                    on_release=None, on_trip=None)
    device.catch_up = catch_up
    device.run(seconds=0.012)
    gaps = [round(b - a, 6) for a, b in zip(starts, starts[1:], strict=False)]
    assert gaps[:3] == [1e-3] * 3 and gaps[4] == 3.5e-3
    if catch_up:
        assert gaps[5:8] == [1e-4, 1e-4, 3e-4] and device.late_periods == 2, gaps
    else:
        assert set(gaps[5:]) == {1e-3} and device.late_periods == 1, gaps
