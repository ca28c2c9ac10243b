"""The controller's per-sample core: stamps matched in any order, the fault latch, friction sync."""

from __future__ import annotations

import math

import numpy as np
import pytest

from furuta_controller.control_loop import StampedControlLoop, build_settings
from furuta_controller.lq import design_lq
from furuta_plant_sim.model import FurutaParams

VALUES = {'kind': 'discrete', 'sample_time': 1e-3, 'Q_diag': [100.0, 1.0, 1 / 0.09, 0.25],
          'R': 5000.0, 'observed': [False, False, False, False], 'use_friction': True,
          'friction_sync': 'same_stamp', 'filter_hz': 0.0, 'swing_up': False,
          'stale_periods': 200, 'k_u': 10.96, 'u_max': 10.0}
X = (0.01, 0.0, 0.02, 0.0)


def lq_torque(settings, x) -> float:
    """What the law alone asks for x (no friction, no reference)."""
    return float(settings.lq.torque(np.array(x), np.zeros(4)))


@pytest.mark.parametrize('friction_first', [True, False])
def test_a_sample_is_computed_once_its_state_and_friction_are_in(friction_first: bool) -> None:
    """Same-stamp sync: nothing until both messages of stamp 5 arrived, in either order."""
    s = build_settings(VALUES)
    loop = StampedControlLoop()
    first = loop.on_friction(s, 5, 0.003) if friction_first else loop.on_state(s, 5, X, 'measured')
    assert first is None
    torque = loop.on_state(s, 5, X, 'measured') if friction_first else loop.on_friction(s, 5, 0.003)
    np.testing.assert_allclose(torque, lq_torque(s, X) + 0.003, rtol=1e-12)


def test_latest_friction_sync_does_not_wait() -> None:
    """friction_sync: latest computes on the state with the newest estimate seen."""
    s = build_settings({**VALUES, 'friction_sync': 'latest'})
    loop = StampedControlLoop()
    assert loop.on_friction(s, 1, 0.002) is None
    np.testing.assert_allclose(loop.on_state(s, 2, X, 'measured'), lq_torque(s, X) + 0.002)


def test_a_non_finite_state_latches_zero_until_cleared() -> None:
    """NaN in → zero out, and zero stays until the latch is cleared."""
    s = build_settings({**VALUES, 'use_friction': False})
    loop = StampedControlLoop()
    assert loop.on_state(s, 1, (math.nan, 0.0, 0.0, 0.0), 'measured') == 0.0
    assert loop.latch.active
    assert loop.on_state(s, 2, X, 'measured') == 0.0
    loop.latch.clear()
    np.testing.assert_allclose(loop.on_state(s, 3, X, 'measured'), lq_torque(s, X))


def test_a_bad_q_diag_is_refused_naming_it() -> None:
    """Three weights for four states: the error names Q_diag and its value."""
    with pytest.raises(ValueError, match=r'Q_diag = \[1.0, 2.0, 3.0\]'):
        build_settings({**VALUES, 'Q_diag': [1.0, 2.0, 3.0]})


def test_the_phase_follows_the_swing_up_law() -> None:
    """Hanging at rest: excite (with the excitation level as torque); near upright: balance."""
    s = build_settings({**VALUES, 'swing_up': True, 'use_friction': False})
    loop = StampedControlLoop()
    torque = loop.on_state(s, 1, (0.0, 0.0, math.pi, 0.0), 'measured')
    assert loop.phase == 'excite' and torque == pytest.approx(0.025)
    loop.on_state(s, 2, (0.0, 0.0, 0.05, 0.0), 'measured')
    assert loop.phase == 'balance'
    plain = StampedControlLoop()
    plain.on_state(build_settings({**VALUES, 'use_friction': False}), 1, X, 'measured')
    assert plain.phase == 'balance'


def test_the_arm_limit_parameter_brakes_an_arm_heading_past_it() -> None:
    """arm_limit 0.5 rad: an arm at 0.45 rad moving out at 3 rad/s gets the brake's torque, against it.

    The stopping distance at 60 rad/s² is 0.075 rad: 0.45 + 0.075 ≥ 0.5. Without the limit the
    same state gets the excitation (+0.025 Nm plus the dead-zone P law, outward).
    """
    x = (0.45, 3.0, math.pi - 0.2, 0.0)
    limited = StampedControlLoop().on_state(
        build_settings({**VALUES, 'swing_up': True, 'use_friction': False, 'arm_limit': 0.5}),
        1, x, 'measured')
    free = StampedControlLoop().on_state(
        build_settings({**VALUES, 'swing_up': True, 'use_friction': False}), 1, x, 'measured')
    assert limited < -0.05 and free > 0.0, (limited, free)


def test_a_state_whose_friction_is_late_is_superseded_by_the_next_one() -> None:
    """same_stamp: state 1 waits; state 2 arrives first: 2 is answered now with the newest estimate.

    The late estimate of 1 then computes nothing (no command for a state older than the newest),
    and the next complete sample goes back to waiting for its own estimate.
    """
    s = build_settings(VALUES)
    loop = StampedControlLoop()
    assert loop.on_friction(s, 0, 0.002) is None  # an estimate whose state never came
    assert loop.on_state(s, 1, X, 'measured') is None
    x2 = (0.02, 0.0, 0.01, 0.0)
    np.testing.assert_allclose(loop.on_state(s, 2, x2, 'measured'), lq_torque(s, x2) + 0.002,
                               rtol=1e-12)
    assert loop.late_samples == 1
    assert loop.on_friction(s, 1, 0.004) is None
    assert loop.on_state(s, 3, X, 'measured') is None
    np.testing.assert_allclose(loop.on_friction(s, 3, 0.001), lq_torque(s, X) + 0.001, rtol=1e-12)
    assert loop.late_samples == 1


def test_in_order_samples_are_never_late() -> None:
    """The lockstep order (state, estimate, command, next state) supersedes nothing."""
    s = build_settings(VALUES)
    loop = StampedControlLoop()
    for k in range(1, 50):
        assert loop.on_state(s, k, X, 'measured') is None
        assert loop.on_friction(s, k, 0.001) is not None
    assert loop.late_samples == 0


def _torque_with_reference(s, x_ref) -> float:
    return float(s.lq.torque(np.array(X), np.asarray(x_ref, dtype=float)))


def test_a_reference_stamped_ahead_waits_for_the_state_of_its_stamp() -> None:
    """The bench leads by a period: its reference for stamp 2 must not act on the state of stamp 1."""
    s = build_settings({**VALUES, 'use_friction': False})
    loop = StampedControlLoop()
    r1, r2 = (0.1, 0.0, 0.0, 0.0), (0.3, 0.0, 0.0, 0.0)
    loop.on_reference(s, 1, r1)
    loop.on_reference(s, 2, r2)  # in before the state of stamp 1 is computed
    np.testing.assert_allclose(loop.on_state(s, 1, X, 'measured'), _torque_with_reference(s, r1))
    np.testing.assert_allclose(loop.on_state(s, 2, X, 'measured'), _torque_with_reference(s, r2))
    # none newer came: the last one stays in force (zero-order hold, as the scorer reads the bag)
    np.testing.assert_allclose(loop.on_state(s, 3, X, 'measured'), _torque_with_reference(s, r2))


def test_a_late_reference_leaves_the_previous_one_in_force_until_its_stamp() -> None:
    """State 2 before any reference of stamp <= 2: the one of stamp 1 applies; a later 3 applies at 3."""
    s = build_settings({**VALUES, 'use_friction': False})
    loop = StampedControlLoop()
    r1, r3 = (0.1, 0.0, 0.0, 0.0), (-0.2, 0.0, 0.0, 0.0)
    loop.on_reference(s, 1, r1)
    np.testing.assert_allclose(loop.on_state(s, 2, X, 'measured'), _torque_with_reference(s, r1))
    loop.on_reference(s, 3, r3)
    np.testing.assert_allclose(loop.on_state(s, 3, X, 'measured'), _torque_with_reference(s, r3))


def test_a_reference_clock_that_goes_back_clears_what_waited() -> None:
    """A restarted bench (its stamps start again) must not leave references from the old clock waiting."""
    s = build_settings({**VALUES, 'use_friction': False})
    loop = StampedControlLoop()
    loop.on_reference(s, 5_000, (0.5, 0.0, 0.0, 0.0))  # never reached: the clock restarts
    r_new = (0.05, 0.0, 0.0, 0.0)
    loop.on_reference(s, 10, r_new)
    np.testing.assert_allclose(loop.on_state(s, 20, X, 'measured'), _torque_with_reference(s, r_new))


def test_references_waiting_beyond_the_bound_come_into_force_oldest_first() -> None:
    """A reference clock far ahead of the states cannot grow the buffer: the oldest then applies."""
    from furuta_ros_support.references_by_stamp import MAX_PENDING_REFERENCES
    s = build_settings({**VALUES, 'use_friction': False})
    loop = StampedControlLoop()
    for k in range(MAX_PENDING_REFERENCES + 1):
        loop.on_reference(s, 1_000 + k, (0.001 * k, 0.0, 0.0, 0.0))
    np.testing.assert_allclose(loop.on_state(s, 1, X, 'measured'),
                               _torque_with_reference(s, (0.0, 0.0, 0.0, 0.0)))


class FakeClock:
    """Wall time [ns] the test moves."""

    def __init__(self) -> None:
        self.ns = 0

    def __call__(self) -> int:
        """Now [ns]."""
        return self.ns


def test_same_stamp_reference_sync_waits_for_the_reference_of_the_state() -> None:
    """reference_sync: same_stamp: the state of stamp 2 waits until the reference of stamp 2 is in."""
    s = build_settings({**VALUES, 'use_friction': False, 'reference_sync': 'same_stamp'})
    assert s.wait_for_reference
    loop = StampedControlLoop(clock_ns=FakeClock())
    r1, r2 = (0.1, 0.0, 0.0, 0.0), (0.2, 0.0, 0.0, 0.0)
    assert loop.on_reference(s, 1, r1) is None
    np.testing.assert_allclose(loop.on_state(s, 1, X, 'measured'), _torque_with_reference(s, r1))
    assert loop.on_state(s, 2, X, 'measured') is None  # the bench is late: wait
    stamp, torque = loop.on_reference(s, 2, r2)
    assert stamp == 2
    np.testing.assert_allclose(torque, _torque_with_reference(s, r2))
    assert loop.references_received == 2  # on the status: the bench opens no window before one


def test_same_stamp_reference_sync_stops_waiting_when_references_stop() -> None:
    """No reference for longer than REFERENCE_SOURCE_S (the bench's plan ended): the previous one holds."""
    from furuta_controller.control_loop import REFERENCE_SOURCE_S
    s = build_settings({**VALUES, 'use_friction': False, 'reference_sync': 'same_stamp'})
    clock = FakeClock()
    loop = StampedControlLoop(clock_ns=clock)
    r1 = (0.1, 0.0, 0.0, 0.0)
    loop.on_reference(s, 1, r1)
    assert loop.on_state(s, 2, X, 'measured') is None
    clock.ns += int(0.5 * REFERENCE_SOURCE_S * 1e9)
    assert loop.poll(s) is None  # still within the window: references may come yet
    clock.ns += int(REFERENCE_SOURCE_S * 1e9)
    stamp, torque = loop.poll(s)  # the node's watchdog tick
    assert stamp == 2
    np.testing.assert_allclose(torque, _torque_with_reference(s, r1))
    # and from now on nothing waits (no fresh references)
    np.testing.assert_allclose(loop.on_state(s, 3, X, 'measured'), _torque_with_reference(s, r1))


@pytest.mark.parametrize('sync', ['same_stamp', 'latest'])
def test_without_any_reference_nothing_waits(sync: str) -> None:
    """A graph without a bench: states are answered at once against the zero reference."""
    s = build_settings({**VALUES, 'use_friction': False, 'reference_sync': sync})
    loop = StampedControlLoop(clock_ns=FakeClock())
    np.testing.assert_allclose(loop.on_state(s, 1, X, 'measured'), lq_torque(s, X))
    assert loop.references_received == 0


def test_latest_reference_sync_never_waits_for_a_late_reference() -> None:
    """reference_sync: latest answers the state at once with the reference in force."""
    s = build_settings({**VALUES, 'use_friction': False, 'reference_sync': 'latest'})
    loop = StampedControlLoop(clock_ns=FakeClock())
    r1 = (0.1, 0.0, 0.0, 0.0)
    loop.on_reference(s, 1, r1)
    np.testing.assert_allclose(loop.on_state(s, 2, X, 'measured'), _torque_with_reference(s, r1))


def test_the_law_is_designed_for_the_plant_of_params_file(tmp_path) -> None:
    """params_file: LQ and swing-up for its plant: section; k_u, u_max the file's where it names them."""
    path = tmp_path / 'plant.yaml'
    path.write_text('plant: {J: 0.0021, m2: 0.0338, k_u: 141.08}\neffects: {pendulum_viscous: 1e-5}\n')
    s = build_settings({**VALUES, 'params_file': str(path)})
    plant = FurutaParams(J=0.0021, m2=0.0338, k_u=141.08, u_max=10.0)
    assert s.plant == plant
    np.testing.assert_allclose(s.lq.K, design_lq(plant, sample_time=1e-3, Q=np.diag(VALUES['Q_diag']),
                                                 R=VALUES['R']).K)
    table_c2 = build_settings(VALUES)
    assert table_c2.plant == FurutaParams() and not np.allclose(s.lq.K, table_c2.lq.K, rtol=0.05)
    assert build_settings({**VALUES, 'params_file': '', 'u_max': 6.0}).plant.u_max == 6.0


@pytest.mark.parametrize('text, named', [(None, 'cannot read'), ('plant: {J: -1.0}\n', 'J'),
                                         ('plant: {Jx: 1.0}\n', 'Jx'), ('[1, 2]\n', 'mapping')])
def test_a_params_file_that_cannot_be_used_is_refused_naming_it(tmp_path, text, named) -> None:
    """Missing, a refused value, an unknown key, not a mapping: the error names params_file and why."""
    path = tmp_path / 'plant.yaml'
    if text is not None:
        path.write_text(text)
    with pytest.raises(ValueError, match=f"params_file = '{path}'.*{named}"):
        build_settings({**VALUES, 'params_file': str(path)})
