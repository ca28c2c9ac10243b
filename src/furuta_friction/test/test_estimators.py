"""Interface, static maps, observers and parameter validation of the estimators (issue: Cores)."""

import math

import numpy as np
import pytest

from furuta_friction.estimators import MODEL_NAMES, make_estimator
from furuta_friction.params import FrictionParameterError, FrictionParams

T = 1e-4
P = FrictionParams()


@pytest.mark.parametrize('model', MODEL_NAMES)
def test_every_model_has_the_common_interface(model: str) -> None:
    """Each name builds, steps, reports a finite state and resets to zero."""
    est = make_estimator(model, P, T)
    forces = [est.step(v, control=0.01, position_error=0.001, velocity_error=0.0)
              for v in np.linspace(-0.5, 0.5, 101)]
    assert all(math.isfinite(f) for f in forces)
    assert abs(forces[-1]) <= max(P.F_s_pos, P.F_s_neg) + 0.5 * P.F_v_pos + 0.05
    est.reset()
    assert est.z == 0.0
    assert est.step(0.0) == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize(('model', 'moving_pos', 'rest_pos', 'rest_neg'), [
    ('coulomb', 0.014, 0.014, -0.012),
    ('coulomb_stiction', 0.014, 0.019, -0.017),
    ('coulomb_stribeck', 0.014 + 0.005 * math.exp(-(0.01 / 0.04) ** 2), 0.019, -0.017),
    ('coulomb_viscous', 0.014 + 0.005 * math.exp(-(0.01 / 0.04) ** 2) + 0.00023 * 0.01,
     0.019, -0.017),
])
def test_coulomb_approach_one_variants(model: str, moving_pos: float, rest_pos: float,
                                       rest_neg: float) -> None:
    """Fig. 3.4 maps while moving; at rest F_s sgn(u) (F_c for the plain map); dead zones."""
    est = make_estimator(model, P, T)
    np.testing.assert_allclose(est.step(0.01), moving_pos, rtol=1e-12)
    np.testing.assert_allclose(est.step(0.5e-4, control=0.1), rest_pos)  # inside thres_coul_vel
    np.testing.assert_allclose(est.step(0.0, control=-0.1), rest_neg)
    assert est.step(0.0, control=0.5e-4) == 0.0  # inside thres_coul_cont


def test_regularized_coulomb_is_linear_through_zero() -> None:
    """Fig. 3.6: linear transition of width coulomb_reg_vel, saturating at F_c±."""
    est = make_estimator('coulomb_regularized', P, T)
    np.testing.assert_allclose(est.step(0.5e-3), 0.5 * 0.014)
    np.testing.assert_allclose(est.step(-0.25e-3), -0.25 * 0.012)
    np.testing.assert_allclose(est.step(2.0), 0.014)
    np.testing.assert_allclose(est.step(-2.0), -0.012)


def test_observers_reduce_to_open_loop_lugre_without_tracking_error() -> None:
    """Eqs. 5.2/5.3 inject nothing when y = φ - φ_ref = 0 (and φ̇ error = 0)."""
    v = 0.05 * np.sin(np.linspace(0, 6 * math.pi, 3000))
    open_loop = make_estimator('lugre_freidovich', P, T)
    expected = [open_loop.step(x) for x in v]
    for model in ('lugre_observer_shiriaev', 'lugre_observer_freidovich'):
        est = make_estimator(model, P, T)
        np.testing.assert_allclose([est.step(x) for x in v], expected, rtol=0, atol=0)


@pytest.mark.parametrize('model', ['lugre_observer_shiriaev', 'lugre_observer_freidovich'])
def test_observer_raises_the_estimate_when_the_arm_lags_behind(model: str) -> None:
    """A positive control error φ_ref - φ > 0 increases the friction estimate (section 6.2.2)."""
    open_loop = make_estimator('lugre_freidovich', P, T)
    est = make_estimator(model, P, T)
    for _ in range(2000):
        base = open_loop.step(0.0)
        corrected = est.step(0.0, position_error=-0.01)
    assert corrected > base + 1e-3


@pytest.mark.parametrize(('field', 'value'), [
    ('sigma_0', 0.0), ('sigma_0', -340.0), ('v_s', 0.0), ('v_s', -0.04),
    ('F_s_pos', 0.01), ('F_s_neg', 0.001), ('sigma_1', float('nan')),
    ('F_c_pos', float('inf')), ('v_d', float('-inf')), ('F_v_neg', -1e-4),
    ('dahl_exponent', 0.0), ('rho_obs1', 0.0),
])
def test_bad_parameters_are_refused_naming_field_and_value(field: str, value: float) -> None:
    """Issue test 9: construction refuses the value, and the error names both."""
    with pytest.raises(FrictionParameterError) as info:
        FrictionParams(**{field: value})
    assert info.value.field == field
    assert field in str(info.value) and repr(value) in str(info.value)


def test_unknown_model_and_unknown_parameter_are_refused() -> None:
    """Unknown names are refused with the name in the message."""
    with pytest.raises(FrictionParameterError, match="model = 'lugre2'"):
        make_estimator('lugre2', P, T)
    with pytest.raises(FrictionParameterError, match="sigma_2 = 1"):
        FrictionParams.from_mapping({'sigma_2': 1})
    with pytest.raises(FrictionParameterError, match='sample_time'):
        make_estimator('lugre', P, float('nan'))


def test_replace_keeps_validation() -> None:
    """A copy with a bad change is refused like a new construction."""
    assert P.replace(F_c_pos=0.01).F_c_pos == 0.01
    with pytest.raises(FrictionParameterError, match='F_s_pos'):
        P.replace(F_c_pos=0.05)
