"""The lockstep runner: backends agree, pure Python equals compiled, chapter 5 reproduced."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from furuta_bench.sim.lockstep import replay_commands, simulate
from furuta_bench.sim.scenario import Scenario, scenario_from_mapping, scenario_to_mapping
from furuta_controller.lq import design_lq
from furuta_controller.metrics import error_matrix
from furuta_friction.params import FrictionParams
from furuta_plant_sim.model import FurutaParams

FIELDS = ('true_state', 'measured_state', 'estimated_state', 'friction_estimate', 'friction_z',
          'arm_torque', 'applied_torque', 'plant_friction', 'estimator_forces')


def q11(tape) -> float:
    """Q11 of eq. 3.20 over the cycle window, on the true state."""
    w = tape.window()
    return float(error_matrix(tape.true_state[w], tape.reference[w])[0, 0])


def last_seconds(tape, seconds: float) -> np.ndarray:
    """φ over the last ``seconds`` of the run."""
    return tape.true_state[-int(round(seconds / tape.scenario.sample_time)):, 0]


@pytest.mark.parametrize(('changes'), [
    {'estimator.model': 'lugre_freidovich'},
    {'estimator.model': 'lugre', 'controller.feedback': 'observer'},
    {'estimator.model': 'dahl', 'sensor.velocity': 'analog_filter', 'sensor.quantization': 1e-4},
    {'estimator.model': 'coulomb_viscous', 'sensor.noise_std': (1e-4, 1e-3, 1e-4, 1e-3)},
    {'estimator.model': 'lugre_observer_freidovich', 'cycle.kind': 'step',
     'controller.filter_hz': 250.0},
    {'estimator.model': 'lugre_observer_shiriaev', 'effects.actuator_delay': 3,
     'effects.actuator_lag': 2e-3, 'effects.motor_gain_error': 0.1},
    {'estimator.model': 'coulomb', 'effects.position_friction_amplitude': 0.3,
     'effects.friction_drift_rate': 0.05, 'effects.pendulum_viscous': 1e-4},
    {'estimator.model': 'lugre_euler', 'effects.resonance_gain': 50.0,
     'estimator.velocity_source': 'measured', 'controller.kind': 'continuous'},
    {'estimator.model': 'lugre_adaptive', 'controller.feedback': 'observer',
     'sensor.quantization': 1e-4, 'plant_friction': FrictionParams().scaled_forces(1.3),
     'effects.friction_step_time': 0.2000347, 'effects.friction_step_factor': 0.8,
     'estimator.params': FrictionParams(adapt_gain=200.0, adapt_leakage=0.5)},
    {'estimator.model': 'lugre_freidovich', 'effects.actuator_lag': 0.01,
     'effects.motor_gain_error': 0.2, 'controller.drive_lag_s': 0.01, 'controller.drive_gain': 1.2,
     'effects.ripple_amplitude': 3e-3, 'effects.ripple_harmonic': 12.0,
     'estimator.params': FrictionParams(ripple_nm=3e-3, ripple_harmonic=12.0, bump_amplitude=0.5,
                                        bump_centre=0.05, bump_width=0.2, drag_nm_s2=1e-3)},
    {'estimator.model': 'lugre', 'controller.feedback': 'observer',
     'observer.initial_error': (0.0, 0.0, 1.5, 0.0)},  # restarted at the first period
    # a rig's drive: dead time 3.5 periods (split inside one), offset, arm spring
    {'estimator.model': 'lugre_freidovich', 'effects.drive_dead_time_s': 3.5e-4,
     'effects.motor_resistance_ohm': 8.4, 'effects.motor_torque_constant': 0.042,
     'effects.motor_emf_constant': 0.042, 'effects.motor_voltage_offset_v': 0.05,
     'effects.arm_spring_nm_per_rad': 2e-3},
    {'estimator.model': 'coulomb', 'effects.drive_dead_time_s': 2e-4},  # two whole periods
    # a drive's dead band after its gain; the same with the controller's inverse of it
    {'estimator.model': 'lugre', 'effects.drive_dead_band_nm': 2e-3, 'effects.motor_gain_error': 0.1},
    {'estimator.model': 'lugre', 'effects.drive_dead_band_nm': 2e-3, 'controller.drive_dead_band_nm': 2e-3,
     'controller.drive_lag_s': 0.005},
    # an arm friction that changes with the pendulum's tilt
    {'estimator.model': 'lugre_freidovich', 'effects.theta_friction_slope': 5.0},
    # the tanh Coulomb friction of an identified rig's plant file
    {'estimator.model': 'coulomb', 'effects.arm_friction_model': 'coulomb_tanh'},
    # the loop designed for another plant than the one that runs (observer model, LQ, limit)
    {'estimator.model': 'lugre', 'controller.feedback': 'observer',
     'controller_plant': FurutaParams(J=0.0021, m2=0.04, k_u=12.0)},
])
def test_compiled_loop_equals_the_object_loop(changes: dict) -> None:
    """The numba loop and the loop over the node cores give the same tape (to rounding)."""
    s = Scenario(duration=0.5).with_changes(**changes)
    a = simulate(scenario=s, backend='compiled')
    b = simulate(scenario=s, backend='python')
    for field in FIELDS:
        np.testing.assert_allclose(getattr(a, field), getattr(b, field), rtol=0, atol=1e-12,
                                   err_msg=field)
    np.testing.assert_array_equal(a.substeps, b.substeps)
    assert a.observer_restarts == b.observer_restarts


@pytest.mark.parametrize('backend', ['compiled', 'python'])
@pytest.mark.parametrize(('initial_error', 'restarts'), [((0.0, 0.0, -0.1, 0.0), 0),
                                                         ((0.0, 0.0, 1.5, 0.0), 1),
                                                         ((-1.2, 3.0, 0.0, 0.0), 1)])
def test_observer_restarts_where_the_measured_angles_jumped_away(
        backend: str, initial_error: tuple, restarts: int) -> None:
    """An estimate more than 1 rad off the measured angles restarts there, velocities zero.

    As the observer node does (HighGainObserver.restart_on_jump), so both runners start a loop
    from a far-off estimate (a plant reset, a glitch) alike; 0.1 rad off is tracked, not restarted.
    """
    s = Scenario(duration=0.2).with_changes(**{'observer.initial_error': initial_error,
                                               'controller.feedback': 'observer'})
    tape = simulate(scenario=s, backend=backend)
    assert tape.observer_restarts == restarts
    x0 = np.asarray(s.initial_state)
    expected = (np.array([x0[0], 0.0, x0[2], 0.0]) if restarts  # noise-free, unquantised sensors
                else x0 + np.asarray(initial_error))
    np.testing.assert_allclose(tape.estimated_state[0], expected, rtol=0, atol=1e-15)
    assert abs(tape.true_state[-1, 2]) < 0.2  # and the loop fed back from it holds


def test_pure_python_kernels_equal_compiled_kernels() -> None:
    """NUMBA_DISABLE_JIT=1 (plain Python) reproduces the compiled run."""
    changes = {'estimator.model': 'lugre', 'controller.feedback': 'observer',
               'effects.position_friction_amplitude': 0.2, 'duration': 0.2}
    code = ('import json, sys; from furuta_bench.sim.lockstep import simulate; '
            'from furuta_bench.sim.scenario import Scenario; '
            f'tape = simulate(scenario=Scenario().with_changes(**{changes!r}), backend="compiled"); '
            'print(json.dumps({f: getattr(tape, f).tolist() for f in %r}))' % (FIELDS,))
    env = dict(os.environ, NUMBA_DISABLE_JIT='1')
    out = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr
    plain = json.loads(out.stdout)
    compiled = simulate(scenario=Scenario().with_changes(**changes), backend='compiled')
    for field in FIELDS:
        np.testing.assert_allclose(getattr(compiled, field), plain[field], rtol=0, atol=1e-12,
                                   err_msg=field)


def chapter5(**changes) -> Scenario:
    """Zero reference, θ0 = 0.1 rad, 40 s, plant and estimator with the Table C.2 set."""
    return Scenario(duration=40.0).with_changes(**{'cycle.duration': 40.0, **changes})


def test_friction_limit_cycle_without_compensation() -> None:
    """Section 5.1.2, Fig. 5.1: a limit cycle in φ that persists over the last 10 s."""
    tape = simulate(scenario=chapter5())
    tail = last_seconds(tape, 10.0)
    first, second = tail[:len(tail) // 2], tail[len(tail) // 2:]
    assert np.ptp(first) > 0.1 and np.ptp(second) > 0.1  # measured: 0.21 rad
    v = tape.true_state[-100_000:, 1]
    reversals = np.sum(np.diff(np.sign(v[np.abs(v) > 1e-3])) != 0)
    assert reversals >= 4  # at least two periods in 10 s (measured 0.25 Hz)


@pytest.mark.parametrize('feedback', ['state', 'observer'])
def test_open_loop_lugre_compensation_removes_the_limit_cycle(feedback: str) -> None:
    """Sections 5.1.2 (state feedback) and 5.1.2 'Observer Feedback' (high-gain observer)."""
    uncompensated = simulate(scenario=chapter5(**{'controller.feedback': feedback}))
    compensated = simulate(scenario=chapter5(**{'controller.feedback': feedback,
                                                'estimator.model': 'lugre_freidovich'}))
    assert np.ptp(last_seconds(compensated, 10.0)) < 1e-3
    assert np.ptp(last_seconds(uncompensated, 10.0)) > 0.1
    assert q11(compensated) < 0.2 * q11(uncompensated)


def test_observer_feedback_enlarges_the_uncompensated_limit_cycle() -> None:
    """Section 5.1.2: velocity estimates increase the limit cycle without compensation."""
    state = simulate(scenario=chapter5())
    observer = simulate(scenario=chapter5(**{'controller.feedback': 'observer'}))
    assert np.ptp(last_seconds(observer, 10.0)) > np.ptp(last_seconds(state, 10.0))


def test_closed_loop_observer_one_is_worse_than_open_loop_on_the_step_cycle() -> None:
    """Sections 5.1.3 and 6.2.2: observer 1 slows the transient; Q11 above open-loop LuGre."""
    step = Scenario(duration=20.0).with_changes(**{'cycle.kind': 'step'})
    open_loop = simulate(scenario=step.with_changes(**{'estimator.model': 'lugre_freidovich'}))
    observer1 = simulate(scenario=step.with_changes(**{'estimator.model':
                                                       'lugre_observer_shiriaev'}))
    none = simulate(scenario=step)
    assert q11(open_loop) < q11(observer1) < q11(none)


@pytest.mark.parametrize('effect', [
    {'effects.position_friction_amplitude': 0.3}, {'effects.friction_drift_rate': 0.05},
    {'effects.motor_gain_error': 0.2}, {'effects.actuator_delay': 5},
    {'effects.actuator_lag': 5e-3}, {'effects.pendulum_viscous': 2e-4},
    {'effects.pendulum_coulomb': 2e-4}, {'effects.resonance_gain': 100.0},
])
def test_each_plant_effect_is_off_by_default_and_changes_the_run(effect: dict) -> None:
    """Every unmodelled effect is a scenario parameter with a visible effect on the loop."""
    base = Scenario(duration=3.0)
    plain = simulate(scenario=base)
    changed = simulate(scenario=base.with_changes(**effect))
    assert np.abs(changed.true_state[:, 0] - plain.true_state[:, 0]).max() > 1e-5


def test_sensor_quantization_and_seeded_noise() -> None:
    """Quantised angles are multiples of the resolution; noise is reproducible from the seed."""
    s = Scenario(duration=0.2).with_changes(**{'sensor.quantization': 1e-4,
                                               'sensor.noise_std': (0.0, 1e-3, 0.0, 1e-3)})
    a, b = simulate(scenario=s), simulate(scenario=s)
    np.testing.assert_array_equal(a.measured_state, b.measured_state)
    ratio = a.measured_state[:, [0, 2]] / 1e-4
    np.testing.assert_allclose(ratio, np.round(ratio), atol=1e-6)
    c = simulate(scenario=s.with_changes(seed=1))
    assert not np.array_equal(a.measured_state[:, 1], c.measured_state[:, 1])


@pytest.mark.parametrize(('model', 'arm_limit', 'design'), [
    ('none', 0.0, None), ('lugre_observer_freidovich', 0.0, None), ('none', 0.8, None),
    ('none', 0.0, FurutaParams(J=0.00147, m2=0.0194))])  # the swing-up's energy from another plant
def test_swing_up_compiled_equals_the_object_loop(model: str, arm_limit: float,
                                                  design: FurutaParams | None) -> None:
    """The swing-up from rest (excitation, energy law, brake, catch, LQ) steps alike in both backends."""
    s = Scenario(duration=7.0, initial_state=(0.0, 0.0, np.pi, 0.0), controller_plant=design).with_changes(
        **{'controller.swing_up': True, 'estimator.model': model, 'controller.arm_limit': arm_limit,
           'sensor.noise_std': (1e-4, 5e-3, 1e-4, 5e-3), 'sensor.quantization': 1e-3})
    a, b = simulate(scenario=s, backend='compiled'), simulate(scenario=s, backend='python')
    for field in FIELDS:
        np.testing.assert_allclose(getattr(a, field), getattr(b, field), rtol=0, atol=1e-9,
                                   err_msg=field)
    assert abs(np.arctan2(np.sin(a.true_state[-1, 2]), np.cos(a.true_state[-1, 2]))) < 0.1


def test_the_loop_is_designed_for_the_controller_plant_and_replays_its_own_commands() -> None:
    """controller_plant: the LQ of that plant acts on the plant that runs; the replay is exact.

    Left out or equal to the plant, nothing changes. The first command is −K (x_0 − r_0) with K
    the LQ of the design plant; replayed on the recorded measured states, the loop gives the
    recorded commands (an estimator, the observer, a filter and a dither in the chain).
    """
    base = Scenario(duration=1.0).with_changes(**{'cycle.kind': 'step', 'sensor.quantization': 1e-3,
                                                  'controller.dither_amplitude': 2e-3})
    same = simulate(scenario=base.with_changes(controller_plant=base.plant))
    np.testing.assert_array_equal(same.arm_torque, simulate(scenario=base).arm_torque)
    design = FurutaParams(J=1.6 * base.plant.J, m2=0.8 * base.plant.m2)
    tape = simulate(scenario=base.with_changes(controller_plant=design))
    K = design_lq(design, Q=np.diag(base.controller.Q_diag), R=base.controller.R,
                  sample_time=base.sample_time).K
    assert abs(1 - np.linalg.norm(K) / np.linalg.norm(design_lq(
        base.plant, Q=np.diag(base.controller.Q_diag), R=base.controller.R,
        sample_time=base.sample_time).K)) > 0.05
    np.testing.assert_allclose(tape.control_torque[0],
                               -K @ (tape.measured_state[0] - tape.reference[0]), rtol=1e-12)
    for changes in ({}, {'estimator.model': 'lugre_observer_freidovich', 'controller.feedback': 'observer',
                         'controller.filter_hz': 250.0}):
        s = base.with_changes(controller_plant=design, **changes)
        run = simulate(scenario=s)
        replayed = replay_commands(scenario=s, measured=run.measured_state, reference=run.reference)
        np.testing.assert_allclose(replayed, run.arm_torque, rtol=0, atol=1e-12)
    # the design plant goes through a scenario file and back
    assert scenario_from_mapping(scenario_to_mapping(tape.scenario)) == tape.scenario


def test_a_dead_band_of_the_drive_loses_what_is_within_it() -> None:
    """The applied torque is a − clip(a, −b, b) of the command a, and the plant runs on it."""
    s = Scenario(duration=0.5).with_changes(**{'effects.drive_dead_band_nm': 3e-3, 'cycle.kind': 'step'})
    tape = simulate(scenario=s)
    a = tape.arm_torque
    np.testing.assert_allclose(tape.applied_torque, a - np.clip(a, -3e-3, 3e-3), rtol=0, atol=1e-15)
    assert np.any(np.abs(a) < 3e-3) and np.any(np.abs(a) > 3e-3)
    assert not np.allclose(tape.true_state, simulate(scenario=Scenario(duration=0.5).with_changes(
        **{'cycle.kind': 'step'})).true_state)
