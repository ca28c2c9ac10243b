"""/furuta/status values: counters exact at any size, measurements to 6 significant digits."""

from __future__ import annotations

import pytest

pytest.importorskip('rclpy')

from furuta_ros_support.ros_plumbing import status_text  # noqa: E402


@pytest.mark.parametrize('count', [0, 7, 999_999, 3_600_001, 86_400_000_123])
def test_a_counter_reads_back_exactly(count: int) -> None:
    """An hour (3.6e6 periods at 1 kHz) and a day at 1 MHz difference exactly, as the soak does."""
    assert int(status_text(count)) == count
    assert int(status_text(count + 1)) - int(status_text(count)) == 1


@pytest.mark.parametrize('value, text', [(0.123456789, '0.123457'), (1.0, '1'), (2.5e-7, '2.5e-07'),
                                         (float('nan'), 'nan')])
def test_a_measurement_is_given_to_six_digits(value: float, text: str) -> None:
    """Latencies, rates and angles: six significant digits, as before."""
    assert status_text(value) == text
