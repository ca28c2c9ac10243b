"""lugre_adaptive in closed loop on the fast runner: the acceptance runs of issue 16.

Plant forces 0.7x and 1.3x the estimator's nominal Table C.2 (section 6.1.1's ±30 %), drifting
friction, and 10 minutes with encoders. Scores: Q11 (eq. 3.20) over spans of each run. Each
figure asserted here is also printed, with the other schemes beside it, by
benchmarks/bench_adaptive.py (docs/adaptation.md).
"""

import numpy as np
import pytest

from furuta_bench.sim.adaptive_runs import adaptive_scenario, force_ratios, gap_recovered, q11_between
from furuta_bench.sim.lockstep import simulate
from furuta_friction.params import FrictionParams

P = FrictionParams()
#: (1 µrad)²: Q11 differences below a micro-radian RMS are below any sensor of the rig (the
#: thesis's encoders resolve 1e-4 rad, section 4.2.3) and at the runner's numerical floor
NUMERICAL_FLOOR_RAD2 = 1e-12


def _q11(cycle: str, factor: float, model: str, params: FrictionParams, start: float, end: float,
         **kwargs) -> float:
    tape = simulate(scenario=adaptive_scenario(cycle=cycle, plant_factor=factor, model=model,
                                               duration_s=end, estimator_params=params, **kwargs))
    return q11_between(tape, start, end)


def test_zero_gain_is_lugre_freidovich_on_the_runner() -> None:
    """γ = 0: the whole closed loop, with encoders and noise, equals lugre_freidovich's exactly."""
    tapes = [simulate(scenario=adaptive_scenario(
        cycle='step', plant_factor=1.3, model=model, duration_s=2.0, noisy=True,
        estimator_params=P.replace(adapt_gain=0.0))) for model in ('lugre_adaptive', 'lugre_freidovich')]
    for field in ('measured_state', 'friction_estimate', 'friction_z', 'arm_torque', 'estimator_forces'):
        np.testing.assert_array_equal(getattr(tapes[0], field), getattr(tapes[1], field), err_msg=field)


@pytest.mark.parametrize('cycle', ['zero', 'step'])
@pytest.mark.parametrize('factor', [0.7, 1.3])
def test_the_adaptation_recovers_the_gap_to_the_true_forces(cycle: str, factor: float) -> None:
    """40 s from nominal forces: over the second 20 s, >= 80 % of the Q11 gap to true-force LuGre."""
    q_nominal = _q11(cycle, factor, 'lugre_freidovich', P, 20.0, 40.0)
    q_true = _q11(cycle, factor, 'lugre_freidovich', P.scaled_forces(factor), 20.0, 40.0)
    q_adaptive = _q11(cycle, factor, 'lugre_adaptive', P, 20.0, 40.0)
    print(f'{cycle} x{factor}: Q11 nominal {q_nominal:.4e}, true {q_true:.4e}, adaptive '
          f'{q_adaptive:.4e}: {gap_recovered(q_nominal, q_adaptive, q_true):.1%} of the gap')
    assert q_nominal > 1.005 * q_true  # there is a gap to close
    assert gap_recovered(q_nominal, q_adaptive, q_true) >= 0.8


@pytest.mark.parametrize('cycle', ['zero', 'step'])
def test_on_a_matching_plant_the_adaptation_costs_at_most_five_percent(cycle: str) -> None:
    """Plant = nominal: Q11 over the second 20 s within 5 % of fixed LuGre (or the numerical floor)."""
    q_fixed = _q11(cycle, 1.0, 'lugre_freidovich', P, 20.0, 40.0)
    q_adaptive = _q11(cycle, 1.0, 'lugre_adaptive', P, 20.0, 40.0)
    print(f'{cycle}: Q11 fixed {q_fixed:.4e}, adaptive {q_adaptive:.4e}')
    assert q_adaptive <= 1.05 * q_fixed + NUMERICAL_FLOOR_RAD2


def test_a_drift_of_the_friction_is_followed() -> None:
    """0.5 %/s drift of the whole friction, zero cycle: last 10 s of 60 s, Q11 <= ½ fixed LuGre's.

    The forces follow the drift; σ0, σ1 and F_v drift with it unadapted.
    """
    q_fixed = _q11('zero', 1.0, 'lugre_freidovich', P, 50.0, 60.0, drift_per_s=0.005)
    q_adaptive = _q11('zero', 1.0, 'lugre_adaptive', P, 50.0, 60.0, drift_per_s=0.005)
    print(f'drift: Q11 of the last 10 s fixed {q_fixed:.4e}, adaptive {q_adaptive:.4e}')
    assert q_adaptive <= 0.5 * q_fixed


@pytest.mark.parametrize(('factor', 'seed'), [(1.3, 0), (1.0, 0)])
def test_ten_minutes_with_encoders_and_noise(factor: float, seed: int) -> None:
    """Step cycle, 1e-4 rad noise, 2π/4096 encoders, 10 min: the forces near the truth, in bounds.

    On the 1.3x plant they end within 10 % of the truth, on the nominal one they stay within
    10 % of nominal throughout; within their projection bounds always.
    """
    tape = simulate(scenario=adaptive_scenario(cycle='step', plant_factor=factor, duration_s=600.0,
                                               model='lugre_adaptive', noisy=True, seed=seed))
    ratios = force_ratios(tape)
    print(f'x{factor}: forces/nominal at the end {np.round(ratios[-1], 3)}, '
          f'min {np.round(ratios.min(axis=0), 3)}, max {np.round(ratios.max(axis=0), 3)}')
    assert np.all(ratios >= P.adapt_min_factor) and np.all(ratios <= P.adapt_max_factor)
    if factor == 1.0:
        assert np.all(np.abs(ratios - 1.0) <= 0.1)
    else:
        np.testing.assert_allclose(ratios[-1], factor, rtol=0.1)
