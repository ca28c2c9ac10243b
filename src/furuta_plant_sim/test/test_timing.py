"""LatencyHistogram against numpy's percentiles of the same samples."""

from __future__ import annotations

import math

import numpy as np
import pytest

from furuta_plant_sim.timing import LatencyHistogram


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
