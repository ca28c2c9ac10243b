"""Block on a surface with LuGre friction: hunting and stick-slip (Figs. 1.3, 1.4)."""

import numpy as np

from furuta_friction.block import BlockController, simulate_block, stick_intervals


def test_pi_control_to_a_constant_reference_hunts() -> None:
    """PI (kp = 10 N/m, ki = 3 N/(m s); stable with the viscous term alone: F_v kp > m ki).

    The block sticks short of the reference, the integrator winds up until breakaway, the block
    overshoots and sticks on the other side, and so on: it never settles.
    """
    tape = simulate_block(controller=BlockController(kp=10.0, ki=3.0, x_ref0=1.0), t_final=60.0)
    sticks = stick_intervals(tape.t, tape.v, v_stick=1e-4, min_duration=0.2)
    errors = np.array([tape.x_ref[i0] - tape.x[i0] for i0, _ in sticks])
    assert len(errors) >= 4
    assert np.all(np.abs(errors) > 0.02)                    # sticks away from the reference
    assert np.all(np.sign(errors[1:]) == -np.sign(errors[:-1]))  # on alternating sides
    assert np.abs(tape.v[tape.t > 50]).max() > 0.01 or len(errors) >= 5  # still hunting late


def test_p_control_along_a_ramp_shows_stick_slip() -> None:
    """P control (kp = 2 N/m) along a 0.1 m/s ramp: alternating sticking and fast slips."""
    tape = simulate_block(controller=BlockController(kp=2.0, ramp_rate=0.1), t_final=20.0)
    sticks = stick_intervals(tape.t, tape.v, v_stick=1e-4, min_duration=0.1)
    assert len(sticks) >= 3
    assert tape.v.max() > 2.5 * 0.1  # slips faster than the reference moves
    late = tape.t > 5
    assert np.ptp(tape.x_ref[late] - tape.x[late]) > 0.1  # the error keeps oscillating
