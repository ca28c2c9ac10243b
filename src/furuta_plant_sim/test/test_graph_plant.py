"""The plant as the graph steps it: held commands, the command watchdog, clamping, accounting."""

from __future__ import annotations

import math

import numpy as np
import pytest

from furuta_plant_sim.graph_plant import GraphPlant, build_settings

VALUES = {'rate_hz': 1000.0, 'clock_mode': 'lockstep', 'initial_state': [0.0, 0.0, 0.1, 0.0],
          'params_file': '', 'watchdog_periods': 3, 'quantization': 0.0, 'pendulum': 'attached',
          'realtime_priority': 0}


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
