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


#: the brake's own overshoot past the limit: it starts on a sample boundary (1e-4 s at up to
#: 8 rad/s: under 1 mrad), and after the catch the LQ law moves the arm (measured 0 at 0.8 rad)
LIMIT_TOLERANCE_RAD = 0.01


@pytest.mark.parametrize('model', MODELS)
@pytest.mark.parametrize(('noisy', 'seed'), [(False, 0), (True, 1)])
def test_with_a_travel_limit_the_arm_stays_inside_it_and_the_pendulum_is_still_caught(
        model: str, noisy: bool, seed: int) -> None:
    """arm_limit 0.8 rad (the free swing-up travels 1.4): caught within 10 s, |φ| ≤ 0.8 rad throughout.

    Measured: none 5.66 s, coulomb 3.62 s, lugre_freidovich 3.69 s; peak |φ| 0.80 rad.
    """
    scenario = swing_up_scenario(model, noisy=noisy, seed=seed, arm_limit=0.8)
    result = swing_up_result(simulate(scenario=scenario))
    assert result.catch_s < 10.0, result
    assert result.peak_arm_rad <= 0.8 + LIMIT_TOLERANCE_RAD, result


def test_without_the_limit_the_same_run_travels_beyond_it() -> None:
    """The limit is what holds the arm: off, the same swing-up passes 0.8 rad (1.39 measured)."""
    result = swing_up_result(simulate(scenario=swing_up_scenario('none', noisy=False)))
    assert result.peak_arm_rad > 1.0, result


@pytest.mark.parametrize(('field', 'value'), [('excite_torque', -0.1), ('catch_angle', math.nan),
                                              ('release_angle', 0.1), ('brake_accel', 0.0),
                                              ('arm_limit', -1.0)])
def test_swing_up_constants_are_refused_by_name(field: str, value: float) -> None:
    """A negative, non-finite or inconsistent constant names the field."""
    with pytest.raises(ValueError, match=field):
        SwingUpParams(**{field: value})
