"""LatencyHistogram against numpy's percentiles of the same samples."""

from __future__ import annotations

import math

import numpy as np
import pytest

from furuta_plant_sim.timing import LatencyHistogram, MissedShareWatch


@pytest.mark.parametrize('q', [1.0, 50.0, 99.0, 99.9, 100.0])
@pytest.mark.parametrize('scale_s', [2e-4, 1e-3, 5e-2])
def test_percentiles_agree_with_numpy_within_one_bin(q: float, scale_s: float) -> None:
    """Any percentile of 20 000 lognormal latencies is within the 1 % bin width of numpy's."""
    rng = np.random.default_rng(7)
    samples = scale_s * rng.lognormal(0.0, 0.6, 20_000)
    h = LatencyHistogram(relative_width=0.01)
    for s in samples:
        h.record(float(s))
    exact = np.percentile(samples, q, method='inverted_cdf')  # the nearest-rank definition
    np.testing.assert_allclose(h.percentile(q), exact, rtol=0.01)
    assert h.count == len(samples)


def test_out_of_range_values_land_in_the_end_bins_and_nan_before_any_sample() -> None:
    """Nothing recorded is lost: out-of-range values are counted at the ends."""
    h = LatencyHistogram(low_s=1e-6, high_s=1.0)
    assert math.isnan(h.percentile(50))
    for value in (0.0, -1.0, math.nan, 1e-9, 5.0, math.inf):
        h.record(value)
    assert h.count == 6
    assert h.percentile(1) < 1.1e-6  # zero, negative, NaN and tiny: the first bin
    assert 0.9 < h.percentile(100) < 1.1  # beyond the range: the last bin


@pytest.mark.parametrize('kwargs, field', [({'low_s': 0.0}, 'low_s'), ({'high_s': 1e-7}, 'high_s'),
                                           ({'relative_width': 0.0}, 'relative_width')])
def test_bad_ranges_are_refused_by_name(kwargs: dict, field: str) -> None:
    """A range that cannot be binned is refused naming the argument."""
    with pytest.raises(ValueError, match=field):
        LatencyHistogram(**kwargs)


def test_a_bad_percentile_is_refused() -> None:
    """A percentile outside [0, 100] is refused with its value."""
    with pytest.raises(ValueError, match='q = 101'):
        LatencyHistogram().percentile(101)


def test_the_missed_share_is_judged_over_the_last_window_only() -> None:
    """1 kHz, 10 % tolerance, 5 s window: a start-up stall fades out, a lasting 20 % is caught."""
    watch = MissedShareWatch(0.10, window_s=5.0)
    periods = missed = 0
    verdicts, firsts = [watch.update(0.0, 0, 0)], []
    for second in range(1, 21):
        periods += 1000
        missed += 600 if second == 1 else (200 if second >= 12 else 10)
        warnings, first = watch.check(float(second), periods, missed, 1000.0)
        verdicts.append(bool(warnings))
        firsts.append(first)
    assert verdicts[:5] == [False] * 5  # less than 5 s of counts: no verdict
    assert verdicts[5] is True  # 0-5 s: the 600 of the first second and 4 x 10: 12.8 %
    assert verdicts[6:13] == [False] * 7  # 10 a second: 1 %; then 200 a second: 4.8 % of the window
    assert verdicts[13] is False and verdicts[14] is True  # 8.6 %, then 12.4 %
    assert all(verdicts[14:]) and watch.share == pytest.approx(0.2)
    assert firsts.index(True) == 4 and firsts.count(True) == 1  # logged once, at 5 s
    assert '20.0 % of the periods of the last 5 s missed (tolerance 10 %)' in watch.warning(1000.0)
    assert 'composed:=true' in watch.warning(1000.0) and 'realtime_priority' in watch.warning(1000.0)


@pytest.mark.parametrize('tolerance', [0.0, -0.1, 1.5, float('nan')])
def test_a_tolerance_outside_0_1_is_refused_by_name(tolerance: float) -> None:
    """A tolerance that cannot be a share is refused, naming the parameter."""
    with pytest.raises(ValueError, match='missed_share_tolerance'):
        MissedShareWatch(tolerance)
