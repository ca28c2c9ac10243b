"""The bridge's decisions without a port: newest frame wins, watchdogs, latched faults."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from furuta_hw_bridge.bridge import (
    BridgeCore,
    PortError,
    build_settings,
    identify_board,
    open_with_retry,
    select_board,
)
from furuta_hw_bridge.frames import (
    FLAG_ESTOP,
    FLAG_WATCHDOG,
    EncoderSensorFrame,
    InfoFrame,
    InfoRequestFrame,
    SensorFrame,
    VoltageCommandFrame,
    decode,
)
from furuta_hw_bridge.ros_parameters import SPECS

DEFAULTS = {s.name: s.default for s in SPECS}
SCALING = build_settings({**DEFAULTS, 'encoder_counts_per_rev': 4096})
MS = 1_000_000


def frame(seq: int, encoder: int, flags: int = 0) -> bytes:
    """A sensor frame with the arm at ``encoder`` counts."""
    return SensorFrame(seq, encoder, 0, 0, 0, 0, seq * 1000, flags).encode()


def test_of_several_frames_only_the_newest_is_a_state_and_the_rest_are_counted() -> None:
    """Three frames in one read: one state (the third), two skipped."""
    core = BridgeCore('360', 50 * MS)
    x = core.newest_state(frame(1, 100) + frame(2, 200) + frame(3, 1024), SCALING, 0)
    np.testing.assert_allclose(x[0], SCALING.encoder_to_phi(1024))
    assert core.frames_skipped == 2
    assert core.newest_state(b'', SCALING, 0) is None


def test_silence_latches_a_fault_and_quiet_commands_ask_for_zero() -> None:
    """No frame for longer than the watchdog: a fault until cleared; no command: send zero."""
    core = BridgeCore('360', 50 * MS)
    assert core.watchdog(0) is False  # arms
    core.command(0.01, SCALING, now_ns=10 * MS)
    assert core.watchdog(40 * MS) is False
    assert core.watchdog(61 * MS) is True  # the controller went quiet
    quiet = 'no /furuta/arm_torque for 51 ms (watchdog 50 ms): torque zero'
    assert core.status()[0] == ['no sensor frames', quiet]
    assert core.clear() == ['no sensor frames']  # latched; the quiet commands are not
    assert core.status()[0] == [quiet]


def test_commands_that_stop_are_reported_until_the_next_one() -> None:
    """Quiet beyond the watchdog: the status says torque zero and for how long; a command ends it."""
    core = BridgeCore('360', 20 * MS)
    core.watchdog(0)
    core.newest_state(frame(1, 0, 0), SCALING, 5 * MS)
    core.command(0.01, SCALING, now_ns=10 * MS)
    assert core.watchdog(30 * MS) is False and not core.commands_stopped  # 20 ms: not more
    assert core.watchdog(31 * MS) is True and core.commands_stopped
    faults, values = core.status()
    assert faults[-1] == 'no /furuta/arm_torque for 21 ms (watchdog 20 ms): torque zero', faults
    assert values['theta'] == '0'  # the newest frame's θ, for an operator
    core.command(0.01, SCALING, now_ns=32 * MS)
    assert not core.commands_stopped and not any('arm_torque' in f for f in core.status()[0])
    assert core.watchdog(40 * MS) is False


def test_a_command_is_clamped_to_the_socket_voltage() -> None:
    """U = k_u M clamped to ±u_max: 1 Nm asks 10 V, i.e. 10 / k_u Nm."""
    core = BridgeCore('360', 50 * MS)
    _, applied = core.command(1.0, SCALING)
    np.testing.assert_allclose(applied, 10.0 / 10.96, rtol=1e-3)


def test_the_device_watchdog_flag_is_reported() -> None:
    """A frame carrying the device's watchdog flag shows as a fault on the status."""
    core = BridgeCore('360', 50 * MS)
    core.newest_state(frame(1, 0, FLAG_WATCHDOG), SCALING, 0)
    assert 'device watchdog tripped' in core.status()[0]


class FakeClock:
    """A monotonic clock that only sleep() advances."""

    def __init__(self) -> None:
        self.now = 0.0

    def sleep(self, seconds: float) -> None:
        """Advance the clock."""
        self.now += seconds


def opener(fail_times: int):
    """An open() that raises OSError ``fail_times`` times, then returns 'port'; counts calls."""
    calls = []

    def open_port() -> str:
        calls.append(1)
        if len(calls) <= fail_times:
            raise OSError(2, 'No such file or directory')
        return 'port'
    return open_port, calls


@pytest.mark.parametrize('fail_times, wait_s, opened', [
    (0, 0.0, True),    # there already: one try, no wait
    (1, 0.0, False),   # wait 0: one try only
    (5, 1.0, True),    # appears after 0.5 s: retried every 0.1 s
    (20, 1.0, False),  # not within 1 s
])
def test_a_late_port_is_waited_for_within_port_wait_s(fail_times: int, wait_s: float, opened: bool) -> None:
    """Retries every 0.1 s until the port opens or port_wait_s is over; the error names both."""
    clock = FakeClock()
    open_port, calls = opener(fail_times)
    if opened:
        assert open_with_retry(open_port, '/dev/ttyX', wait_s, clock=lambda: clock.now,
                               sleep=clock.sleep) == 'port'
        assert len(calls) == fail_times + 1
    else:
        with pytest.raises(PortError, match=r"port = '/dev/ttyX': could not be opened within "
                           rf"port_wait_s = {wait_s:g} s: .*No such file"):
            open_with_retry(open_port, '/dev/ttyX', wait_s, clock=lambda: clock.now, sleep=clock.sleep)
        assert len(calls) == 1 + round(wait_s / 0.1) and clock.now <= wait_s + 1e-9


BOARD = InfoFrame(arm_counts_per_rev=4000, pendulum_counts_per_rev=2000, supply_mv=12000,
                  firmware_version=(1, 0, 0), watchdog_ms=50, rate_hz=1000)


def test_encoder_board_angles_and_speeds_over_the_velocity_window() -> None:
    """Counts to angles (θ = π at cpr / 2); speeds from the counts' difference over 5 ms.

    Of device time, every frame of a read counted for it, across the device clock's wrap.
    """
    core = BridgeCore('360', 50 * MS, BOARD, velocity_window_us=5000)
    t0 = (1 << 32) - 3000  # wraps 3 ms in
    frames = [EncoderSensorFrame(k, 10 * k, 1000 + 4 * k, (t0 + 1000 * k) & 0xFFFFFFFF) for k in range(8)]
    x = core.newest_state(b''.join(f.encode() for f in frames[:3]), SCALING, 0)  # 2 ms of history
    np.testing.assert_allclose(x, [20 * 2 * np.pi / 4000, 10 * 2 * np.pi / 4000 / 1e-3,
                                   1008 * 2 * np.pi / 2000, 4 * 2 * np.pi / 2000 / 1e-3])
    x = core.newest_state(b''.join(f.encode() for f in frames[3:]), SCALING, 0)
    assert core.frames_skipped == 2 + 4
    np.testing.assert_allclose(x[1], 50 * 2 * np.pi / 4000 / 5e-3)  # frames 2 .. 7: 5 ms
    np.testing.assert_allclose(x[2], np.pi + 28 * 2 * np.pi / 2000)
    assert core.newest_state(frame(9, 0), SCALING, 0) is None  # a thesis frame is not this board's


def test_encoder_board_commands_are_motor_volts_with_back_emf() -> None:
    """V = (R_m / k_t) M + k_m φ̇ in mV, clamped to the supply and u_max.

    The torque reported is what the clamped voltage gives at that speed; NaN asks 0 V.
    """
    core = BridgeCore('360', 50 * MS, BOARD, velocity_window_us=1000)
    s = build_settings({**DEFAULTS, 'u_max': 30.0})
    two = EncoderSensorFrame(0, 0, 1000, 0).encode() + EncoderSensorFrame(1, 4, 1000, 1000).encode()
    core.newest_state(two, s, 0)
    phi_dot = 4 * 2 * np.pi / 4000 / 1e-3
    frame_, applied = core.command(0.1, s)
    volts = s.motor_r_ohm / s.motor_k_t_nm_per_a * 0.1 + s.motor_k_m_v_s_per_rad * phi_dot
    assert isinstance(frame_, VoltageCommandFrame) and frame_.voltage_mv == round(volts * 1e3)
    np.testing.assert_allclose(applied, 0.1, atol=1e-4)
    frame_, applied = core.command(10.0, s)
    assert frame_.voltage_mv == 12000  # the supply
    np.testing.assert_allclose(applied, s.motor_k_t_nm_per_a * (12.0 - s.motor_k_m_v_s_per_rad * phi_dot)
                               / s.motor_r_ohm)
    assert core.command(10.0, build_settings({**DEFAULTS, 'u_max': 5.0}))[0].voltage_mv == 5000
    assert core.command(float('nan'), s)[0].voltage_mv == 0
    assert isinstance(core.zero_frame(), VoltageCommandFrame) and core.zero_frame().voltage_mv == 0


def test_the_estop_flag_is_reported() -> None:
    """The board's e-stop flag shows as a fault on the status while it is set."""
    core = BridgeCore('360', 50 * MS, BOARD)
    core.newest_state(EncoderSensorFrame(1, 0, 0, 0, FLAG_ESTOP).encode(), SCALING, 0)
    assert 'device e-stop pressed: output zero' in core.status()[0]


class FakeBoard:
    """A port for identify_board: answers the n-th info request, or sends thesis frames."""

    def __init__(self, clock: FakeClock, answer_at: int | None, thesis: bool = False) -> None:
        self.clock, self.answer_at, self.thesis = clock, answer_at, thesis
        self.requests = 0
        self.pending = b''

    def write(self, data: bytes) -> None:
        """An info request; the answer waits for the next read."""
        assert decode(data) == InfoRequestFrame()
        self.requests += 1
        if self.requests == self.answer_at:
            self.pending += BOARD.encode()

    def read(self) -> bytes:
        """What arrived in one serial timeout."""
        self.clock.sleep(0.01)  # a serial read's timeout
        out, self.pending = self.pending, b''
        return out + (frame(0, 0) if self.thesis else b'')


@pytest.mark.parametrize('answer_at, thesis, expected, within_s', [
    (1, False, BOARD, 0.02),     # answers the first request
    (12, False, BOARD, 1.2),     # misses 11 (an Arduino in its bootloader): asked every 0.1 s
    (None, False, None, 3.0),    # never answers: thesis-style after info_wait_s
    (None, True, None, 0.1),     # thesis sensor frames: thesis-style after ten of them
])
def test_the_board_is_identified_by_its_info_frame(answer_at, thesis, expected, within_s) -> None:
    """identify_board asks every 0.1 s until an info frame comes or info_wait_s is over."""
    clock = FakeClock()
    board = FakeBoard(clock, answer_at, thesis)
    assert identify_board(board.read, board.write, 3.0, clock=lambda: clock.now) == expected
    assert clock.now <= within_s + 0.01 + 1e-9  # plus the read under way at the deadline


def test_another_protocol_version_is_refused() -> None:
    """An info frame of protocol 2 is an error naming both versions."""
    clock = FakeClock()
    answer = dataclasses.replace(BOARD, protocol=2).encode()
    with pytest.raises(ValueError, match='board protocol: 2, this bridge speaks 1'):
        identify_board(lambda: answer, lambda _: None, 1.0, clock=lambda: clock.now)


def test_select_board_follows_the_board_parameter() -> None:
    """select_board follows the board parameter; refusals are PortErrors naming the port.

    thesis asks nothing; encoder without an answer and another protocol are refused; auto
    without an answer is the thesis board.
    """
    clock = FakeClock()

    def silent() -> bytes:
        clock.sleep(0.01)
        return b''

    asked: list[bytes] = []
    assert select_board('thesis', silent, asked.append, 3.0, '/dev/ttyACM0') is None and not asked
    with pytest.raises(PortError, match=r"board = encoder: no info frame from '/dev/ttyACM0' within "
                       r"info_wait_s = 0.5 s"):
        select_board('encoder', silent, asked.append, 0.5, '/dev/ttyACM0')
    answer = dataclasses.replace(BOARD, protocol=2).encode()
    with pytest.raises(PortError, match=r"port = '/dev/ttyACM0': board protocol: 2"):
        select_board('auto', lambda: answer, asked.append, 0.5, '/dev/ttyACM0')
