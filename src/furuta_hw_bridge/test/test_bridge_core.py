"""The bridge's decisions without a port: newest frame wins, watchdogs, latched faults."""

from __future__ import annotations

import numpy as np
import pytest

from furuta_hw_bridge.bridge import BridgeCore, PortError, build_settings, open_with_retry
from furuta_hw_bridge.frames import FLAG_WATCHDOG, SensorFrame

SCALING = build_settings({'k_u': 10.96, 'u_max': 10.0, 'encoder_counts_per_rev': 4096})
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
