"""The plant as the graph steps it: held commands, the command watchdog, clamping, accounting."""

from __future__ import annotations

import math

import numpy as np
import pytest

from furuta_plant_sim.graph_plant import GraphPlant, build_settings

VALUES = {'rate_hz': 1000.0, 'clock_mode': 'lockstep', 'initial_state': [0.0, 0.0, 0.1, 0.0],
          'params_file': '', 'watchdog_periods': 3, 'quantization': 0.0, 'pendulum': 'attached',
          'realtime_priority': 0, 'missed_share_tolerance': 0.10}


def test_a_stale_or_non_finite_command_is_zeroed_and_a_large_one_clamped() -> None:
    """Held for watchdog_periods, then zero; NaN is zero; the limit is ±u_max/k_u."""
    core = GraphPlant(build_settings(VALUES))
    assert not core.loop_closed
    assert core.on_command(0, 1e3)  # answers the current state (stamp 0)
    assert core.loop_closed
    np.testing.assert_allclose(core.applied_torque(3), core.limit)
    assert [core.applied_torque(3) for _ in range(3)] == [core.limit, core.limit, 0.0]
    core.on_command(1, math.nan)
    assert core.applied_torque(3) == 0.0


def test_lockstep_stamps_are_simulated_time_and_periods_are_counted() -> None:
    """Each advance moves the stamp by one period of simulated time."""
    core = GraphPlant(build_settings(VALUES))
    for k in range(1, 4):
        core.advance(0.0, clock_ns=123)  # the node clock is ignored in lockstep
        assert core.state_ns == k * 1_000_000
    assert core.periods == 3


def test_measured_state_is_quantised() -> None:
    """Both angles on the grid of the quantum, velocities untouched."""
    core = GraphPlant(build_settings({**VALUES, 'initial_state': [0.0123, 0.5, 0.1004, -0.2]}))
    x = core.measured_state(1e-3)
    np.testing.assert_allclose([x[0] / 1e-3, x[2] / 1e-3], np.round([x[0] / 1e-3, x[2] / 1e-3]))
    np.testing.assert_allclose([x[1], x[3]], [0.5, -0.2])


def test_a_short_initial_state_is_refused_naming_it() -> None:
    """Three entries for four states."""
    with pytest.raises(ValueError, match=r'initial_state = \[0.0, 0.0, 0.1\]'):
        build_settings({**VALUES, 'initial_state': [0.0, 0.0, 0.1]})


def test_the_drive_delays_lags_and_scales_the_command_as_the_fast_runner(tmp_path) -> None:
    """A dead time of 2 periods, a 5 ms lag, a +20 % gain and a dead band act between command and plant."""
    from furuta_friction.params import FrictionParams
    from furuta_plant_sim.model import FurutaParams
    from furuta_plant_sim.plant import FurutaPlant, PlantEffects
    effects = {'actuator_delay': 2, 'actuator_lag': 0.005, 'motor_gain_error': 0.2,
               'drive_dead_band_nm': 0.01}
    path = tmp_path / 'plant.yaml'
    path.write_text('effects:\n' + ''.join(f'  {k}: {v}\n' for k, v in effects.items()))
    core = GraphPlant(build_settings({**VALUES, 'params_file': str(path)}))
    reference = FurutaPlant(FurutaParams(), FrictionParams(), PlantEffects(**effects),
                            x0=(0.0, 0.0, 0.1, 0.0))
    commands = 0.05 * np.sin(np.arange(200) * 0.05)
    alpha, lagged = math.exp(-1e-3 / 0.005), 0.0
    for k, u in enumerate(commands):
        core.advance(float(u), clock_ns=0)
        delayed = commands[k - 2] if k >= 2 else 0.0
        lagged = alpha * lagged + (1 - alpha) * delayed
        reference.advance(1.2 * lagged - np.clip(1.2 * lagged, -0.01, 0.01), 1e-3)
    np.testing.assert_allclose(core.plant.state, reference.state, rtol=0, atol=1e-12)
    moved = GraphPlant(build_settings(VALUES))
    for u in commands:
        moved.advance(float(u), clock_ns=0)
    assert np.max(np.abs(moved.plant.state - core.plant.state)) > 1e-4  # the drive mattered


def test_a_command_older_than_the_held_one_is_not_applied() -> None:
    """Commands arriving out of order: the one for the newer state is kept, the old one counted."""
    core = GraphPlant(build_settings({**VALUES, 'clock_mode': 'realtime'}))
    core.on_command(5, 0.01)
    assert not core.on_command(3, -0.02)
    assert core.command == (0.01, 5) and core.statistics()['stale_commands'] == 1


def test_stopped_commands_are_counted_and_reported_until_a_command_comes() -> None:
    """Past the watchdog: zero torque, each such period counted, a fault naming it; a command ends it."""
    core = GraphPlant(build_settings({**VALUES, 'clock_mode': 'realtime'}))
    assert core.faults() == [] and not core.commands_stopped  # before the loop closes: nothing
    core.on_command(0, 0.01)
    torques = [core.applied_torque(3) for _ in range(5)]
    assert torques == [0.01, 0.01, 0.01, 0.0, 0.0] and core.zeroed_periods == 2
    (fault,) = core.faults()
    assert fault == 'no command for 5 periods (watchdog 3): torque zero'
    core.on_command(0, 0.02)
    assert core.applied_torque(3) == 0.02 and core.faults() == [] and core.zeroed_periods == 2
    assert core.statistics()['zeroed_periods'] == 2


@pytest.mark.parametrize('pendulum', ['attached', 'detached'])
def test_reset_puts_the_plant_back_and_opens_the_loop_with_time_running_on(pendulum: str) -> None:
    """After a fall: the initial state, no command held, the drive at rest; the clock keeps going."""
    core = GraphPlant(build_settings({**VALUES, 'pendulum': pendulum}))
    core.on_command(0, 0.05)
    for _ in range(300):
        core.advance(core.applied_torque(1000), clock_ns=0)
    moved = core.plant.state
    assert abs(moved[0]) > 1e-3
    core.reset((0.0, 0.0, 0.1, 0.0))
    expected = [0.0, 0.0, 0.1, 0.0] if pendulum == 'attached' else [0.0, 0.0, 0.0, 0.0]
    np.testing.assert_allclose(core.plant.state, expected)
    assert not core.loop_closed and core.resets == 1 and core.applied_torque(1000) == 0.0
    np.testing.assert_allclose(core.plant.t, 0.3)
    assert core.state_ns == 300_000_000  # lockstep stamps do not go back


def test_a_command_in_flight_at_a_reset_is_ignored() -> None:
    """One answering a state from before the reset is stale; one answering a later state closes the loop."""
    core = GraphPlant(build_settings({**VALUES, 'clock_mode': 'realtime'}))
    core.state_ns = 5_000_000
    assert core.on_command(5_000_000, 0.05)
    core.reset((0.0, 0.0, 0.1, 0.0))
    core.state_ns = 6_000_000  # the reset state, stamped anew
    assert not core.on_command(5_000_000, -0.9) and not core.loop_closed and core.stale_commands == 1
    assert core.on_command(6_000_000, 0.01) and core.loop_closed and core.command == (0.01, 6_000_000)


def test_real_time_warns_while_the_missed_share_exceeds_the_tolerance_and_lockstep_never() -> None:
    """The warning names the rate and the remedies; it is 'first' once (to be logged once)."""
    core = GraphPlant(build_settings({**VALUES, 'clock_mode': 'realtime'}))
    assert core.missed_share_warnings(0.0) == ([], False)
    core.periods, core.missed = 5000, 1000  # 20 % of the last 5 s
    warnings, first = core.missed_share_warnings(5.0)
    assert first and len(warnings) == 1 and '1000 Hz' in warnings[0] and 'composed:=true' in warnings[0]
    core.periods, core.missed = 6000, 1200
    assert core.missed_share_warnings(6.0) == (warnings, False)
    lockstep = GraphPlant(build_settings(VALUES))
    lockstep.periods, lockstep.missed = 5000, 1000
    assert lockstep.missed_share_warnings(5.0) == ([], False)
