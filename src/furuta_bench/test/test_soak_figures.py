"""The soak's figures (furuta_bench.analysis.soak): memory growth, missed windows, a complete bag."""

from __future__ import annotations

import math

import numpy as np
import pytest

from furuta_bench.analysis.soak import (
    PlantSample,
    first_and_last_missed,
    missed_percent,
    rss_growth_percent,
    states_recorded,
)

S = 1_000_000_000


def _plant(seconds: int, missed_per_s: list[int] | None = None, rate: int = 1000) -> list[PlantSample]:
    """1 Hz statistics of a plant at ``rate`` periods a second, stamped 0.5 s into each second."""
    missed_per_s = missed_per_s or [0] * seconds
    out, missed = [], 0
    for k in range(seconds):
        missed += missed_per_s[k]
        out.append(PlantSample(k * S + S // 2, (k + 1) * rate, missed))
    return out


def test_growth_is_the_largest_resident_set_after_the_baseline_over_the_baseline() -> None:
    """Growth before ``after_s`` does not count; a peak after it does, and a later drop hides nothing."""
    samples = [(0.0, 50_000), (30.0, 90_000), (60.0, 100_000), (90.0, 104_000), (120.0, 101_000)]
    np.testing.assert_allclose(rss_growth_percent(samples, 60.0), 4.0)
    assert math.isnan(rss_growth_percent([(0.0, 1), (10.0, 2)], 60.0))


def test_missed_percent_uses_the_statistics_around_the_window() -> None:
    """From the last statistics at or before the start to the first at or after the end."""
    plant = _plant(20, [0] * 10 + [10] * 10)  # 1 % missed from the 11th second on
    np.testing.assert_allclose(missed_percent(plant, 1 * S, 9 * S), 0.0)
    np.testing.assert_allclose(missed_percent(plant, 11 * S, 18 * S), 1.0)
    first, last = first_and_last_missed(plant, 1 * S, 19 * S, 8.0)
    np.testing.assert_allclose((first, last), (0.0, 1.0))


@pytest.mark.parametrize('start, end, match', [(-5 * S, 3 * S, 'do not cover'),
                                               (3 * S, 50 * S, 'do not cover')])
def test_a_window_the_statistics_do_not_cover_is_refused_with_its_times(start: int, end: int,
                                                                       match: str) -> None:
    """No statistics before or after the window: a ValueError that gives the window."""
    with pytest.raises(ValueError, match=match):
        missed_percent(_plant(20), start, end)


def test_a_span_longer_than_the_run_is_refused() -> None:
    """first_and_last_missed names span_s and the run's length."""
    with pytest.raises(ValueError, match='span_s = 30'):
        first_and_last_missed(_plant(20), 1 * S, 19 * S, 30.0)


def _stamps(seconds: int, rate: int = 1000) -> np.ndarray:
    """One state per period, the first at 0."""
    return np.arange(seconds * rate, dtype=np.int64) * (S // rate)


def test_every_state_published_between_two_statistics_is_found_in_a_complete_bag() -> None:
    """States stamped in (s_a, s_b] number exactly periods_b - periods_a."""
    c = states_recorded(_stamps(20), _plant(20))
    # statistics at 1.5 s ... 18.5 s (a margin of 1 s inside the states 0..19.999 s)
    assert (c.first_ns, c.last_ns) == (1 * S + S // 2, 18 * S + S // 2)
    assert c.recorded == c.published == 17_000 and c.complete


@pytest.mark.parametrize('lost', [1, 7, 500])
def test_a_bag_that_lost_states_is_incomplete_by_exactly_what_it_lost(lost: int) -> None:
    """Drop ``lost`` states in the middle: the count falls short by that many."""
    t = _stamps(20)
    t = np.delete(t, np.arange(9000, 9000 + lost))
    c = states_recorded(t, _plant(20))
    assert c.published - c.recorded == lost and not c.complete


def test_a_bag_too_short_for_two_statistics_is_refused() -> None:
    """Fewer than two statistics inside the recorded span: a ValueError that says so."""
    with pytest.raises(ValueError, match='need two'):
        states_recorded(_stamps(2), _plant(2))
    with pytest.raises(ValueError, match='no states'):
        states_recorded(np.zeros(0, np.int64), _plant(2))
