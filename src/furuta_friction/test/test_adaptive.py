"""lugre_adaptive: the update law, its regressor, projection, memory and parameters file (issue 16)."""

import math

import numpy as np
import pytest
import yaml

from furuta_friction import kernels
from furuta_friction.adaptation import (
    FORCE_NAMES,
    ArmInnovation,
    StatusValues,
    adapted_params,
    checks,
    write_adapted,
)
from furuta_friction.estimators import AdaptedMemory, make_estimator
from furuta_friction.params import FrictionParameterError, FrictionParams

T = 1e-4
P = FrictionParams()
NOMINAL = np.array(P.vector[:4])


def _velocity_profile(n: int = 4000, seed: int = 3) -> np.ndarray:
    """Slides both ways, sticks, reverses: every branch of the kernel."""
    t = np.arange(n) * T
    rng = np.random.default_rng(seed)
    v = 0.2 * np.sin(2 * np.pi * 3.0 * t) + 0.01 * rng.standard_normal(n)
    v[1000:1200] = 0.0
    return v


def test_zero_gain_is_lugre_freidovich_exactly() -> None:
    """γ = 0, λ = 0: every estimate and every z_F equal lugre_freidovich's, bit for bit."""
    adaptive = make_estimator('lugre_adaptive', P.replace(adapt_gain=0.0), T)
    fixed = make_estimator('lugre_freidovich', P, T)
    rng = np.random.default_rng(0)
    for v in _velocity_profile():
        s = 1e-3 * rng.standard_normal()
        assert adaptive.step(v, innovation=s) == fixed.step(v, innovation=s)
        assert adaptive.z == fixed.z
    assert adaptive.forces == tuple(NOMINAL)


@pytest.mark.parametrize('index', range(4))
def test_the_regressor_is_the_sensitivity_of_the_estimate(index: int) -> None:
    """ψ_j that the law uses equals ∂F_F/∂θ_j by finite differences, mid-transient."""
    v = _velocity_profile()
    k = 2500  # sliding, after a stick and reversals
    gain, h = 1e-6, 1e-7
    adaptive = make_estimator('lugre_adaptive', P.replace(adapt_gain=gain), T)
    for i in range(k + 1):
        adaptive.step(v[i], innovation=1.0 if i == k else 0.0)
    psi = -(np.array(adaptive.forces) - NOMINAL) / (T * gain)

    def estimate_at_k(params: FrictionParams) -> float:
        est = make_estimator('lugre_freidovich', params, T)
        return [est.step(x) for x in v[:k + 1]][-1]
    up = P.replace(**{FORCE_NAMES[index]: NOMINAL[index] + h})
    down = P.replace(**{FORCE_NAMES[index]: NOMINAL[index] - h})
    np.testing.assert_allclose(psi[index], (estimate_at_k(up) - estimate_at_k(down)) / (2 * h),
                               rtol=1e-4, atol=1e-9)


def test_sliding_forward_behind_the_observer_raises_the_forward_forces() -> None:
    """Steady v > 0, s < 0 (the arm moved less than predicted): F_c+ and F_s+ rise, F_±- stay."""
    est = make_estimator('lugre_adaptive', P.replace(adapt_gain=50.0), T)
    for _ in range(2000):
        est.step(0.03, innovation=0.0)
    for _ in range(100):
        est.step(0.03, innovation=-1e-4)
    ratio = np.array(est.forces) / NOMINAL
    assert ratio[0] > 1.0 and ratio[2] > 1.0
    np.testing.assert_array_equal(ratio[[1, 3]], [1.0, 1.0])
    e = math.exp(-(0.03 / P.v_s) ** 2)  # steady sliding: ψ = (1 - e, 0, e, 0)
    np.testing.assert_allclose((ratio[0] - 1) * NOMINAL[0] / ((ratio[2] - 1) * NOMINAL[2]),
                               (1 - e) / e, rtol=1e-2)


@pytest.mark.parametrize('innovation', [1.0, -1.0])
def test_projection_keeps_the_forces_in_their_bounds(innovation: float) -> None:
    """A huge gain and a constant error: each force at f_min or f_max of nominal, F_s >= F_c."""
    p = P.replace(adapt_gain=1e6, adapt_min_factor=0.6, adapt_max_factor=1.5)
    est = make_estimator('lugre_adaptive', p, T)
    for v in _velocity_profile():
        est.step(v, innovation=innovation)
        f = np.array(est.forces)
        assert np.all(f >= 0.6 * NOMINAL - 1e-15) and np.all(f <= 1.5 * NOMINAL + 1e-15)
        assert f[2] >= f[0] and f[3] >= f[1]


@pytest.mark.parametrize(('changes', 'velocity', 'innovation'), [
    ({'adapt_dead_zone': 1e-3}, 0.1, 0.9e-3),     # inside the dead zone
    ({'adapt_min_speed': 0.05}, 0.04, 1e-2),      # sticking / too slow
    ({}, 0.1, math.nan),                          # a non-finite error
    ({}, math.nan, 1e-3),                         # a non-finite velocity
])
def test_no_update_inside_the_dead_zones_or_on_bad_input(changes: dict, velocity: float,
                                                         innovation: float) -> None:
    """The forces stay nominal (and finite) where the law must not move them."""
    est = make_estimator('lugre_adaptive', P.replace(adapt_gain=100.0, **changes), T)
    for _ in range(500):
        est.step(velocity, innovation=innovation)
    np.testing.assert_array_equal(est.forces, NOMINAL)


def test_leakage_pulls_back_to_nominal() -> None:
    """σ-modification: with no error the forces decay to nominal at rate λ."""
    est = make_estimator('lugre_adaptive', P.replace(adapt_gain=0.0, adapt_leakage=2.0), T)
    est.resume(tuple(1.4 * NOMINAL))
    for _ in range(5000):  # 0.5 s
        est.step(0.1)
    np.testing.assert_allclose(np.array(est.forces) / NOMINAL - 1, 0.4 * math.exp(-1.0), rtol=1e-3)


def test_switching_away_and_back_resumes_what_was_learnt() -> None:
    """AdaptedMemory: adaptive -> fixed -> adaptive resumes; a new nominal set starts afresh."""
    p = P.replace(adapt_gain=50.0)
    memory, adaptive = AdaptedMemory(), make_estimator('lugre_adaptive', p, T)
    for _ in range(3000):
        adaptive.step(0.05, innovation=-2e-4)
    learnt = adaptive.forces
    assert learnt != tuple(NOMINAL)
    fixed = make_estimator('lugre_freidovich', P, T)
    memory.switch(adaptive, 0.0, fixed)
    assert fixed.z == pytest.approx(adaptive.z)
    back = make_estimator('lugre_adaptive', p.replace(adapt_gain=10.0), T)  # a gain change too
    memory.switch(fixed, 0.0, back)
    assert back.forces == learnt
    renewed = make_estimator('lugre_adaptive', p.replace(F_c_pos=0.015), T)
    memory.switch(back, 0.0, renewed)
    assert renewed.forces == (0.015, P.F_c_neg, P.F_s_pos, P.F_s_neg)


def test_status_values_report_the_forces_and_their_checks() -> None:
    """/furuta/status pairs: the model, the four forces, and for the adaptive model the checks."""
    est = make_estimator('lugre_adaptive', P.replace(adapt_gain=50.0), T)
    est.step(0.05, innovation=-1e-3)
    values = StatusValues()(est)
    assert values['model'] == 'lugre_adaptive'
    assert [float(values[n]) for n in FORCE_NAMES] == pytest.approx(est.forces, rel=1e-5)
    assert values['checks'].startswith('eq. 1.5 fails at |v| <= ')  # Table C.2's σ1 does
    assert 'checks' not in StatusValues()(make_estimator('lugre_freidovich', P, T))


def test_checks_of_table_c2_report_what_the_thesis_says() -> None:
    """Table C.2 fails eq. 1.5 at small |v| (section 4.2.5) and holds it once σ1(v) decayed."""
    result = checks(P)
    assert not result.passive and 0.0 < result.passive_below < 0.1
    assert checks(P.replace(sigma_1=0.0)).passive


def test_parameters_file_round_trips(tmp_path) -> None:
    """~/write_adapted's file: a ROS parameters file whose values rebuild the adapted set."""
    est = make_estimator('lugre_adaptive', P.replace(adapt_gain=50.0), T)
    for _ in range(2000):
        est.step(-0.05, innovation=3e-4)
    ok, message = write_adapted(est, tmp_path / 'adapted.yaml')
    assert ok and 'F_c_neg' in message
    values = yaml.safe_load((tmp_path / 'adapted.yaml').read_text())['friction_estimator'][
        'ros__parameters']
    assert values.pop('model') == 'lugre_adaptive'
    assert FrictionParams.from_mapping(values) == adapted_params(est.params, est.forces)
    ok, message = write_adapted(est, tmp_path / 'no_such_dir' / 'adapted.yaml')
    assert not ok and 'adapted_file' in message and 'no_such_dir' in message


@pytest.mark.parametrize('order', [('measured', 'estimated'), ('estimated', 'measured')])
def test_the_innovation_pairs_states_by_stamp(order: tuple[str, str]) -> None:
    """φ - φ̂ of the same stamp, in either arrival order; unpaired stamps do not count."""
    angles = {'measured': 0.30, 'estimated': 0.28}
    innovation = ArmInnovation()
    innovation.add(order[0], 100, angles[order[0]])
    assert innovation.value == 0.0
    innovation.add(order[1], 200, 9.9)   # another stamp: no pair
    assert innovation.value == 0.0
    innovation.add(order[1], 100, angles[order[1]])
    assert innovation.value == pytest.approx(0.02)
    for ns in range(1000, 1200):         # one side alone stays bounded
        innovation.add('measured', ns, 0.0)
    assert len(innovation._angles['measured']) <= ArmInnovation.KEEP


@pytest.mark.parametrize(('field', 'value'), [
    ('adapt_gain', -1.0), ('adapt_min_factor', 0.0), ('adapt_min_factor', 1.2),
    ('adapt_max_factor', 0.9), ('adapt_dead_zone', -1e-3), ('adapt_leakage', math.inf),
])
def test_bad_adaptation_parameters_are_refused(field: str, value: float) -> None:
    """Each refused with the field and the value in the message."""
    with pytest.raises(FrictionParameterError, match=field):
        P.replace(**{field: value})


def test_kernel_state_layout_holds_the_adaptive_state() -> None:
    """The estimator state vector has room for the flag, four forces and four sensitivities."""
    assert kernels.N_STATE == kernels.ADAPT_SENSITIVITIES + kernels.N_ADAPTED
    assert kernels.N_PARAMS == len(FrictionParams.field_names())
