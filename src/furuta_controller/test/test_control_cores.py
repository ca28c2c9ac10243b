"""Controller cores: LQ, swing-up, filters, high-gain observer, references, metrics."""

import math

import numpy as np
import pytest

from furuta_controller.filters import FirstOrderLowPass
from furuta_controller.lq import TABLE_C2_Q, design_lq
from furuta_controller.metrics import error_matrix, repeat_statistics
from furuta_controller.observer import HighGainObserver, high_gain_matrix
from furuta_controller.references import Reference
from furuta_controller.swingup import SwingUpController, wrap_angle
from furuta_plant_sim.model import FurutaParams, rk4_step

P = FurutaParams()
T = 1e-4


@pytest.mark.parametrize('kind', ['discrete', 'continuous'])
def test_lq_closes_the_linear_loop(kind: str) -> None:
    """Issue test 7: discrete poles inside the unit circle, continuous ones in the left half."""
    design = design_lq(P, kind=kind, sample_time=T)
    if kind == 'discrete':
        assert np.abs(design.closed_loop_poles).max() < 1.0
    else:
        assert design.closed_loop_poles.real.max() < 0.0
    assert design.K.shape == (4,)


def test_discrete_and_continuous_gains_agree_at_short_sample_time() -> None:
    """Section 3.1.3: with T = 0.1 ms both designs perform alike (gains within 2 %)."""
    np.testing.assert_allclose(design_lq(P, kind='discrete', sample_time=T).K,
                               design_lq(P, kind='continuous').K, rtol=0.02)


def test_lq_refuses_bad_weights() -> None:
    """Errors name the argument."""
    with pytest.raises(ValueError, match='R = -1'):
        design_lq(P, R=-1.0)
    with pytest.raises(ValueError, match='kind'):
        design_lq(P, kind='hinf')
    with pytest.raises(ValueError, match='Q'):
        design_lq(P, Q=TABLE_C2_Q[:3, :3])


def test_swing_up_from_hanging_then_lq_holds() -> None:
    """Issue test 7: frictionless plant from θ = π to |θ| < 0.1 rad held by LQ within 10 s."""
    lq = design_lq(P, kind='discrete', sample_time=T)
    ctl = SwingUpController(P, lq)
    x = np.array([0.0, 0.0, math.pi, 0.0])
    theta = np.empty(100_000)
    for k in range(theta.size):
        u = min(P.torque_limit, max(-P.torque_limit, ctl.torque(x, np.zeros(4))))
        x = rk4_step(x, T, u, 0.0, 0.0, P)
        theta[k] = wrap_angle(x[2])
    outside = np.flatnonzero(np.abs(theta) >= 0.1)
    settled_at = (outside[-1] + 1) * T  # from here on |θ| < 0.1 rad
    assert 0.5 < settled_at < 8.0
    assert ctl.balancing and np.abs(theta[-10_000:]).max() < 1e-6


def test_low_pass_has_unit_static_gain_and_3db_at_cutoff() -> None:
    """First-order filter: step settles to 1, a sine at f_c is attenuated to 1/√2."""
    f = FirstOrderLowPass(250.0, T)
    y = [f.step(1.0) for _ in range(2000)]
    np.testing.assert_allclose(y[-1], 1.0, rtol=1e-12)
    f.reset()
    t = np.arange(40000) * T
    out = np.array([f.step(u) for u in np.sin(2 * math.pi * 250.0 * t)])
    np.testing.assert_allclose(np.abs(out[20000:]).max(), 1 / math.sqrt(2), rtol=0.02)
    with pytest.raises(ValueError, match='cutoff_hz'):
        FirstOrderLowPass(0.0, T)


def test_high_gain_matrix_from_roots_and_eps() -> None:
    """Table C.2 roots [-1, -1], ε = 1e-2: α = (2, 1) -> H = (200, 1e4) per chain."""
    H = high_gain_matrix()
    np.testing.assert_allclose(H, [[200, 0], [1e4, 0], [0, 200], [0, 1e4]])


def test_the_observer_restarts_at_a_measured_jump_instead_of_diverging() -> None:
    """A plant put back from θ = -4.5 to 0.1 rad: restarted there, finite, then converged."""
    x = np.array([0.0, 0.0, 0.1, 0.0])
    obs = HighGainObserver(P, T, x0=np.array([0.3, 50.0, -4.5, 80.0]))
    assert not obs.restart_on_jump(0.3, -4.4) and obs.restarts == 0  # within JUMP_RAD: no
    assert obs.restart_on_jump(x[0], x[2]) and obs.restarts == 1
    np.testing.assert_allclose(obs.estimate, [0.0, 0.0, 0.1, 0.0])
    for _ in range(2000):
        obs.update(x[0], x[2], 0.0)
        x = rk4_step(x, T, 0.0, 0.0, 0.0, P)
        assert not obs.restart_on_jump(x[0], x[2])
    assert np.all(np.abs(obs.estimate - x) < 1e-3)
    obs.x_hat[1] = float('nan')
    assert obs.restart_on_jump(x[0], x[2]) and np.all(np.isfinite(obs.estimate))


def test_high_gain_observer_recovers_velocities() -> None:
    """From φ, θ alone, with -0.1 rad initial θ error (section 5.1.1), the estimate converges."""
    lq = design_lq(P, sample_time=T)
    x = np.array([0.0, 0.0, 0.1, 0.0])
    obs = HighGainObserver(P, T, x0=x - np.array([0, 0, -0.1, 0]))
    errors = []
    for _ in range(20000):
        u = lq.torque(x, np.zeros(4))
        errors.append(np.abs(obs.estimate - x))
        obs.update(x[0], x[2], u)
        x = rk4_step(x, T, u, 0.0, 0.0, P)
    errors = np.array(errors)
    assert errors[0, 2] == pytest.approx(0.1)
    # model = plant, so only the O(T) forward-Euler error of the observer remains
    assert errors[-5000:].max() < 1e-5
    # peaking (Khalil 14.5): a double pole at -1/ε turns 0.1 rad into a θ̇ error of ~10 rad/s
    assert errors[:500, 3].max() > 1.0
    assert errors[1500:].max() < 1e-3    # converged after 150 ms = 15 ε


def test_references_of_the_test_cycles() -> None:
    """Zero; step 0 <-> 45° with a 10 s period; chirp 3.18 with its derivative 3.19."""
    t = np.linspace(0, 20, 200001)
    phi, phi_dot = Reference('zero').evaluate(t)
    assert not phi.any() and not phi_dot.any()
    phi, _ = Reference('step').evaluate(np.array([0.0, 4.99, 5.0, 9.99, 10.0, 15.0]))
    np.testing.assert_allclose(phi, [math.pi / 4, math.pi / 4, 0, 0, math.pi / 4, 0])
    phi, phi_dot = Reference('chirp').evaluate(t)
    np.testing.assert_allclose(np.gradient(phi, t)[1:-1], phi_dot[1:-1], atol=2e-6)
    np.testing.assert_allclose(phi[0], 0.0)
    ramp, ramp_dot = Reference('zero', ramp_rate=0.1).evaluate(np.array([2.0]))
    np.testing.assert_allclose([ramp[0], ramp_dot[0]], [0.2, 0.1])
    with pytest.raises(ValueError, match='kind'):
        Reference('square')


def test_error_matrix_and_repeat_statistics() -> None:
    """Eq. 3.20 as the outer-product mean; eq. 3.21 with 1/(m-1)."""
    dx = np.array([[1.0, 0, 0, 0], [-1.0, 2.0, 0, 0], [0.0, 0.0, 3.0, 0]])
    Q = error_matrix(dx + 5.0, np.full((3, 4), 5.0))
    np.testing.assert_allclose(Q[0, 0], 2 / 3)
    np.testing.assert_allclose(Q[0, 1], -2 / 3)
    np.testing.assert_allclose(Q[2, 2], 3.0)
    np.testing.assert_allclose(Q, Q.T)
    mean, std = repeat_statistics([Q, 2 * Q, 3 * Q])
    np.testing.assert_allclose(mean, 2 * Q)
    np.testing.assert_allclose(std, np.abs(Q))  # std of (1, 2, 3) x Q_ij with ddof 1 is |Q_ij|
    with pytest.raises(ValueError, match='no samples'):
        error_matrix(np.zeros((0, 4)), np.zeros((0, 4)))
