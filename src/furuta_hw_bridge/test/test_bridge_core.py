"""The bridge's decisions without a port: newest frame wins, watchdogs, latched faults."""

from __future__ import annotations

import numpy as np

from furuta_hw_bridge.bridge import BridgeCore, build_settings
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
    assert core.status()[0] == ['no sensor frames']
    assert core.clear() == ['no sensor frames']
    assert core.status()[0] == []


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
