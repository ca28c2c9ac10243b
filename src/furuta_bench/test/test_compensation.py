"""The loop parts that take up what the residual search finds: estimator terms, drive correction, files."""

from __future__ import annotations

import math
import pathlib

import numpy as np
import pytest
import yaml

from furuta_bench.analysis.compensation import (
    CONTROLLER,
    ESTIMATOR,
    NOT_COMPENSATED,
    extended_model,
    loop_parameters,
    parameters_file_text,
)
from furuta_controller.filters import DriveCompensation, FirstOrderLowPass
from furuta_friction import kernels as fk
from furuta_friction.estimators import make_estimator
from furuta_friction.params import FrictionParameterError, FrictionParams
from furuta_plant_sim import kernels as pk
from furuta_plant_sim.plant import PlantEffects

RNG = np.random.default_rng(7)
PHI = RNG.uniform(-1.5, 1.5, 200)
VEL = RNG.uniform(-3.0, 3.0, 200)


@pytest.mark.parametrize(('plant', 'estimator'), [
    ({'ripple_amplitude': 3e-3, 'ripple_harmonic': 12.0, 'ripple_phase': 1.0},
     {'ripple_nm': 3e-3, 'ripple_harmonic': 12.0, 'ripple_phase': 1.0}),
    ({'quadratic_drag': 2e-3}, {'drag_nm_s2': 2e-3}),
    ({'ripple_amplitude': 1e-3, 'ripple_harmonic': 3.0, 'quadratic_drag': 5e-4},
     {'ripple_nm': 1e-3, 'ripple_harmonic': 3.0, 'drag_nm_s2': 5e-4}),
])
def test_the_estimate_cancels_the_plants_ripple_and_drag(plant: dict, estimator: dict) -> None:
    """Compensating with the plant's own ripple and drag leaves no extra torque on the arm."""
    ev, pv = PlantEffects(**plant).vector, FrictionParams(**estimator).vector
    net = [pk.arm_extra_torque(p, v, ev) + fk.extended_estimate(0.0, p, v, pv)
           for p, v in zip(PHI, VEL, strict=True)]
    np.testing.assert_allclose(net, 0.0, atol=1e-15)


@pytest.mark.parametrize(('plant', 'estimator'), [
    ({'friction_bump_amplitude': 0.8, 'friction_bump_center': 0.3, 'friction_bump_width': 0.4},
     {'bump_amplitude': 0.8, 'bump_centre': 0.3, 'bump_width': 0.4}),
    ({'friction_bump_amplitude': -0.5, 'friction_bump_center': -0.2, 'friction_bump_width': 1.0},
     {'bump_amplitude': -0.5, 'bump_centre': -0.2, 'bump_width': 1.0}),
    ({'position_friction_amplitude': 0.3, 'position_friction_harmonic': 2.0,
      'position_friction_phase': 0.5, 'friction_bump_amplitude': 0.4, 'friction_bump_width': 0.3},
     {'pos_amplitude': 0.3, 'pos_harmonic': 2.0, 'pos_phase': 0.5, 'bump_amplitude': 0.4,
      'bump_width': 0.3}),
])
def test_the_estimate_scales_like_the_plants_friction(plant: dict, estimator: dict) -> None:
    """Friction in φ: the estimate's scale is the plant friction's scale at every φ."""
    ev, pv = PlantEffects(**plant).vector, FrictionParams(**estimator).vector
    np.testing.assert_allclose([fk.extended_estimate(0.01, p, 0.0, pv) for p in PHI],
                               [0.01 * pk.friction_scale(p, 0.0, 0.0, ev) for p in PHI], rtol=1e-14)


def test_every_estimator_model_carries_the_extensions() -> None:
    """The same terms on every model's output, through the estimator classes."""
    p = FrictionParams(drag_nm_s2=1e-3, ripple_nm=2e-3, ripple_harmonic=4.0)
    for name in ('none', 'coulomb', 'lugre_freidovich'):
        plain, extended = make_estimator(name, FrictionParams(), 1e-3), make_estimator(name, p, 1e-3)
        for phi, v in zip(PHI[:20], VEL[:20], strict=True):
            f0 = plain.step(v, position=phi)
            assert extended.step(v, position=phi) == pytest.approx(
                f0 + 1e-3 * v * abs(v) - 2e-3 * math.sin(4.0 * phi), abs=1e-15)


@pytest.mark.parametrize(('field', 'value'), [
    ('bump_amplitude', -1.0), ('bump_width', 0.0), ('drag_nm_s2', -1e-3), ('ripple_nm', -1e-3),
    ('ripple_harmonic', -2.0)])
def test_extension_parameters_are_refused_by_name(field: str, value: float) -> None:
    """A value the estimator cannot use is refused, naming the field."""
    with pytest.raises(FrictionParameterError, match=field):
        FrictionParams(**{field: value})


def _through_drive(u: np.ndarray, *, comp: DriveCompensation | None, lag_s: float, gain: float,
                   T: float) -> np.ndarray:
    lag = FirstOrderLowPass(1 / (2 * math.pi * lag_s), T) if lag_s else None
    out = []
    for x in u:
        c = comp.step(x) if comp else x
        out.append(gain * (lag.step(c) if lag else c))
    return np.array(out)


@pytest.mark.parametrize(('lag_s', 'gain'), [(0.01, 1.0), (0.02, 1.0), (0.0, 1.15), (0.01, 0.8)])
def test_drive_compensation_inverts_the_drive_below_its_lead(lag_s: float, gain: float) -> None:
    """Correction then drive: a 1-3 Hz command comes out of the drive as it went in.

    The lead inverts (1 + τs) up to N/(2πτ) (64 Hz at 10 ms): at 3 Hz the uncorrected drive is
    off by |1 − g/(1 + jωτ)| (up to 20 %); corrected, by under 2 % of the amplitude.
    """
    T = 1e-3
    t = np.arange(0, 4.0, T)
    u = 0.1 * np.sin(2 * math.pi * 1.0 * t) + 0.05 * np.sin(2 * math.pi * 3.0 * t + 1.0)
    after = _through_drive(u, comp=DriveCompensation(gain, lag_s, T), lag_s=lag_s, gain=gain, T=T)
    before = _through_drive(u, comp=None, lag_s=lag_s, gain=gain, T=T)
    tail = t > 1.0
    assert np.max(np.abs(after - u)[tail]) < 0.02 * 0.15
    assert np.max(np.abs(before - u)[tail]) > 5 * np.max(np.abs(after - u)[tail])


@pytest.mark.parametrize(('band_nm', 'lag_s', 'gain'),
                         [(3e-3, 0.0, 1.0), (1e-3, 0.0, 0.9), (4e-3, 0.01, 1.0)])
def test_drive_compensation_undoes_a_dead_band(band_nm: float, lag_s: float, gain: float) -> None:
    """A drive that loses ``band_nm`` of every torque: corrected, a small command comes through.

    A 5 mNm command at 1 Hz (the size of a balancing torque) through a drive with a dead band of
    1-4 mNm loses 20-80 % of its amplitude and all of it near zero; corrected by the dead-zone
    inverse (with the gain and lag corrections where the drive has those), it comes out as it
    went in: to 1e-12 Nm without a lag; with one, its error a tenth of the uncorrected one's (the
    inverse's jumps at the sign changes come through the lag rounded).
    """
    from furuta_plant_sim.kernels import dead_band

    T = 1e-3
    t = np.arange(0, 3.0, T)
    u = 5e-3 * np.sin(2 * math.pi * t)
    lag = FirstOrderLowPass(1 / (2 * math.pi * lag_s), T) if lag_s else None

    def drive(c: float) -> float:
        return dead_band(gain * (lag.step(c) if lag else c), band_nm)
    comp = DriveCompensation(gain, lag_s, T, dead_band_nm=band_nm)
    after = np.array([drive(comp.step(x)) for x in u])
    lag = FirstOrderLowPass(1 / (2 * math.pi * lag_s), T) if lag_s else None
    before = np.array([drive(x) for x in u])
    tail = t > 1.0
    assert np.max(np.abs(before - u)[tail]) >= 0.8 * band_nm
    if lag_s:  # the correction's jumps at the sign changes pass the lag rounded
        assert np.sqrt(np.mean((after - u)[tail] ** 2)) < 0.1 * np.sqrt(np.mean((before - u)[tail] ** 2))
    else:
        np.testing.assert_allclose(after, u, atol=1e-12)
    with pytest.raises(FrictionParameterError, match='drive_dead_band_nm'):
        DriveCompensation(1.0, 0.0, T, dead_band_nm=-1e-3)


def test_drive_compensation_passes_through_by_default_and_refuses_bad_values() -> None:
    """Gain 1 and no lag change nothing; a gain <= 0, a negative lag or NaN are refused."""
    d = DriveCompensation(1.0, 0.0, 1e-3)
    assert [d.step(x) for x in (0.3, -0.2, 0.0)] == [0.3, -0.2, 0.0]
    for gain, lag in ((0.0, 0.0), (1.0, -0.01), (math.nan, 0.0)):
        with pytest.raises(FrictionParameterError):
            DriveCompensation(gain, lag, 1e-3)


def _added(name: str, physical: dict) -> dict:
    return {'effect': name, 'physical': physical}


@pytest.mark.parametrize(('effect', 'part', 'values'), [
    (_added('torque_ripple', {'ripple_nm': 3e-3, 'ripple_per_rev': 12, 'ripple_phase_rad': 1.0}),
     ESTIMATOR, {'ripple_nm': 3e-3, 'ripple_harmonic': 12.0, 'ripple_phase': 1.0}),
    (_added('position_friction', {'friction_harmonic': -0.3, 'friction_per_rev': 2,
                                  'friction_phase_rad': 0.5}),
     ESTIMATOR, {'pos_amplitude': 0.3, 'pos_harmonic': 2.0, 'pos_phase': 0.5 + math.pi}),
    (_added('friction_bump', {'bump_amplitude': 0.8, 'bump_centre_rad': 0.3, 'bump_width_rad': 0.4}),
     ESTIMATOR, {'bump_amplitude': 0.8, 'bump_centre': 0.3, 'bump_width': 0.4}),
    (_added('quadratic_drag', {'drag_nm_s2_per_rad2': 2e-3}), ESTIMATOR, {'drag_nm_s2': 2e-3}),
    (_added('friction_level_per_direction', {'dF_c_pos': 2e-3, 'dF_c_neg': -1e-3, 'dF_v_pos': 0.0,
                                             'dF_v_neg': 1e-4}),
     ESTIMATOR, {'F_c_pos': 0.016, 'F_s_pos': 0.021, 'F_c_neg': 0.011, 'F_s_neg': 0.016,
                 'F_v_neg': 0.00032}),
    # one factor 1.5 on Table C.2's levels: stiction scaled too, not moved by the Coulomb step
    (_added('friction_level', {'level_factor': 1.5, 'dF_c_pos': 7e-3, 'dF_c_neg': 6e-3, 'dF_s_pos': 9.5e-3,
                               'dF_s_neg': 8.5e-3, 'dF_v_pos': 1.15e-4, 'dF_v_neg': 1.1e-4}),
     ESTIMATOR, {'F_c_pos': 0.021, 'F_s_pos': 0.0285, 'F_c_neg': 0.018, 'F_s_neg': 0.0255,
                 'F_v_pos': 0.000345, 'F_v_neg': 0.00033}),
    (_added('viscous_friction', {'viscous_nm_s_per_rad': 2e-3}), ESTIMATOR,
     {'F_v_pos': 0.00223, 'F_v_neg': 0.00222}),
    (_added('motor_gain_error', {'gain_error': 0.15}), CONTROLLER, {'drive_gain': 1.15}),
    (_added('drive_dead_band', {'dead_band_nm': 3e-3}), CONTROLLER, {'drive_dead_band_nm': 3e-3}),
    (_added('input_lag', {'lag_s': 0.01, 'coefficient': 1.0}), CONTROLLER, {'drive_lag_s': 0.01}),
    (_added('input_delay', {'delay_samples': 20, 'delay_s': 0.02, 'coefficient': 1.0}),
     CONTROLLER, {'drive_lag_s': 0.02}),
    (_added('pendulum_joint_friction', {'viscous_nm_s_per_rad': 1e-3, 'coulomb_nm': 0.0}),
     NOT_COMPENSATED, {}),
    (_added('friction_drift', {'drift_per_s': 0.02}), NOT_COMPENSATED, {}),
])
def test_each_family_goes_to_its_loop_part(effect: dict, part: str, values: dict,
                                           tmp_path: pathlib.Path) -> None:
    """The extended model sets the part's parameters, and reads back from its file as written."""
    doc = extended_model({'added': [effect]}, None)
    assert [c['part'] for c in doc['compensation']] == [part]
    path = tmp_path / 'extended.yaml'
    path.write_text(parameters_file_text(doc))
    back = yaml.safe_load(path.read_text())
    assert set(back) <= {ESTIMATOR, CONTROLLER}  # node sections only: --params-file takes it
    friction, model, controller = loop_parameters(back)
    assert model == 'lugre_freidovich'
    for key, value in values.items():
        got = controller[key] if part == CONTROLLER else getattr(friction, key)
        assert got == pytest.approx(value, rel=1e-12), key
    if part != ESTIMATOR:
        assert friction == FrictionParams()
    if part == NOT_COMPENSATED:
        assert controller == {} and doc['compensation'][0]['why']


def test_a_voltage_driven_motor_brakes_the_arm_by_its_back_emf() -> None:
    """V = R_m u/k_t, M = k_t (V − k_m φ̇)/R_m: u less k_t k_m/R_m φ̇ (QUBE-Servo 2: 2.1e-4 Nm s/rad)."""
    from furuta_plant_sim.model import PlantParameterError
    qube = PlantEffects(motor_resistance_ohm=8.4, motor_torque_constant=0.042, motor_emf_constant=0.042)
    assert qube.back_emf_damping == pytest.approx(2.1e-4)
    for phi, v in zip(PHI[:20], VEL[:20], strict=True):
        u = 0.05
        voltage = 8.4 * u / 0.042
        motor = 0.042 * (voltage - 0.042 * v) / 8.4
        assert u + pk.arm_extra_torque(phi, v, qube.vector) == pytest.approx(motor, abs=1e-15)
    assert PlantEffects().back_emf_damping == 0.0
    with pytest.raises(PlantParameterError, match='motor_emf_constant'):
        PlantEffects(motor_resistance_ohm=8.4, motor_torque_constant=0.042)
