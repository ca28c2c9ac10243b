"""The display twins of the loop topics: one message per 20 ms of stamp time, from any start."""

from __future__ import annotations

import pytest

pytest.importorskip('rclpy')

from furuta_ros_support.ros_plumbing import DISPLAY_PERIOD_NS, display_due, display_topic  # noqa: E402


def shown(stamps_ns: list[int]) -> list[int]:
    """The stamps of ``stamps_ns`` that go to the twin, in order."""
    out, next_ns = [], 0
    for ns in stamps_ns:
        if (due := display_due(ns, next_ns)) is not None:
            out.append(ns)
            next_ns = due
    return out


@pytest.mark.parametrize('period_ns, start_ns', [(1_000_000, 0), (1_000_000, 7_300_000_123),
                                                 (2_000_000, 0), (100_000, 5_000_000)])
def test_one_message_per_display_period(period_ns: int, start_ns: int) -> None:
    """A 1 kHz, 500 Hz or 10 kHz stream gives its twin the first message of each 20 ms."""
    stamps = [start_ns + k * period_ns for k in range(int(2e9) // period_ns)]  # 2 s of stamps
    twin = shown(stamps)
    assert len(twin) in (100, 101)  # 2 s at 50 Hz, however the start falls in a period
    assert all(b - a == DISPLAY_PERIOD_NS for a, b in zip(twin[1:], twin[2:], strict=False))
    assert twin[0] == stamps[0]


def test_stamps_that_go_back_start_the_twin_again() -> None:
    """A plant restarted in lockstep counts from 0 again: its first state is shown at once."""
    twin = shown([5_000_000_000 + k * 1_000_000 for k in range(50)] + [k * 1_000_000 for k in range(50)])
    assert twin == [5_000_000_000, 5_020_000_000, 5_040_000_000, 0, 20_000_000, 40_000_000]


def test_a_late_message_in_the_same_period_is_not_shown_twice() -> None:
    """Stamps a little back within a period (a repeated state) do not go again."""
    assert shown([20_000_000, 19_000_000, 21_000_000, 40_000_000]) == [20_000_000, 40_000_000]


@pytest.mark.parametrize('topic, twin', [('/furuta/measured_state', '/furuta/display/measured_state'),
                                         ('/furuta/friction_estimate', '/furuta/display/friction_estimate')])
def test_twin_names(topic: str, twin: str) -> None:
    """/furuta/X -> /furuta/display/X."""
    assert display_topic(topic) == twin
