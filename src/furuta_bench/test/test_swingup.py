"""Swing-up from the pendulum hanging at rest, with and without friction compensation."""

from __future__ import annotations

import math

import pytest

from furuta_bench.sim.lockstep import simulate
from furuta_bench.sim.swingup_runs import swing_up_result, swing_up_scenario
from furuta_controller.swingup import SwingUpParams

MODELS = ('none', 'coulomb', 'lugre_freidovich', 'lugre_observer_freidovich')


@pytest.mark.parametrize('model', MODELS)
@pytest.mark.parametrize(('noisy', 'seed'), [(False, 0), (True, 0), (True, 1)])
def test_from_rest_the_pendulum_is_caught_within_10_s_and_the_arm_stays_within_2_rad(
        model: str, noisy: bool, seed: int) -> None:
    """Caught (|θ| < 0.1 rad, held 5 s) within 10 s, |φ| < 2 rad throughout (Table C.2 friction).

    Measured: none 5.07 s, coulomb and lugre_freidovich 3.50 s, observer 2 3.60 s; peak arm
    1.33-1.39 rad; with noise and 2π/4096 encoders within 1 ms of those.
    """
    result = swing_up_result(simulate(scenario=swing_up_scenario(model, noisy=noisy, seed=seed)))
    assert result.catch_s < 10.0, result
    assert result.peak_arm_rad < 2.0, result


def test_compensation_catches_sooner_than_none() -> None:
    """Coulomb and lugre_freidovich need less time than none (here: 3.5 s against 5.1 s)."""
    times = {m: swing_up_result(simulate(scenario=swing_up_scenario(m, noisy=True))).catch_s
             for m in ('none', 'coulomb', 'lugre_freidovich')}
    assert times['coulomb'] < times['none'] and times['lugre_freidovich'] < times['none'], times


@pytest.mark.parametrize(('field', 'value'), [('excite_torque', -0.1), ('catch_angle', math.nan),
                                              ('release_angle', 0.1)])
def test_swing_up_constants_are_refused_by_name(field: str, value: float) -> None:
    """A negative, non-finite or inconsistent constant names the field."""
    with pytest.raises(ValueError, match=field):
        SwingUpParams(**{field: value})
