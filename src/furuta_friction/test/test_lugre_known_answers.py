"""Known-answer tests of the LuGre and Dahl models (issue: Cores, tests 1-4, 8)."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from furuta_friction import lugre
from furuta_friction.estimators import Dahl, LugreContinuous, LugreFreidovich, make_estimator
from furuta_friction.params import FrictionParams, symmetric

T = 1e-4  # thesis sample time [s]


def velocity_trace(n: int) -> np.ndarray:
    """Velocity samples through zero with a dwell at zero (sticking) and an abrupt restart."""
    t = np.arange(n) * T
    v = 0.3 * np.sin(2 * math.pi * 7.5 * t) + 0.02 * np.sin(2 * math.pi * 40 * t)
    v[(t >= 0.0667) & (t < 0.09)] = 0.0
    return v


def radau_lugre_zoh(p: FrictionParams, v: np.ndarray) -> np.ndarray:
    """Continuous LuGre (1.1-1.4) on the held velocity, F at every sample, by scipy Radau."""
    z = 0.0
    forces = np.empty(len(v))
    for k, vk in enumerate(v):
        forces[k] = lugre.lugre_force_original(z, vk, p)
        sol = solve_ivp(lambda t, s, vk=vk: [lugre.lugre_rhs_original(s[0], vk, p)], (0.0, T), [z],
                        method='Radau', rtol=1e-10, atol=1e-12)
        z = sol.y[0, -1]
    return forces


def test_freidovich_matches_radau_on_the_same_velocity_trace() -> None:
    """Eq. 3.16/3.17 at T = 0.1 ms against Radau (rtol 1e-10, atol 1e-12): |ΔF| <= 1e-6 Nm."""
    p = FrictionParams()  # Table C.2
    v = velocity_trace(2000)
    reference = radau_lugre_zoh(p, v)
    est = LugreFreidovich(p, T)
    estimate = np.array([est.step(vk) for vk in v])
    assert np.abs(estimate - reference).max() <= 1e-6
    # the trace really exercises sticking and slipping
    assert np.abs(reference).max() > 0.9 * p.F_c_pos
    assert np.any(v == 0.0) and np.any(v > 0.1) and np.any(v < -0.1)


def test_continuous_lugre_matches_radau_on_the_interpolated_trace() -> None:
    """The ``lugre`` estimator integrates 1.1 on the first-order-hold velocity to <= 1e-6 Nm."""
    p = FrictionParams()
    v = velocity_trace(1500)
    est = LugreContinuous(p, T)
    estimate = np.array([est.step(vk) for vk in v])
    z = 0.0
    reference = np.empty(len(v))
    reference[0] = lugre.lugre_force_original(0.0, v[0], p)
    for k in range(1, len(v)):
        v0, v1 = v[k - 1], v[k]
        sol = solve_ivp(lambda t, s, v0=v0, v1=v1: [lugre.lugre_rhs_original(
                            s[0], v0 + (v1 - v0) * t / T, p)],
                        (0.0, T), [z], method='Radau', rtol=1e-10, atol=1e-12)
        z = sol.y[0, -1]
        reference[k] = lugre.lugre_force_original(z, v1, p)
    assert np.abs(estimate - reference).max() <= 1e-6


@pytest.mark.filterwarnings('ignore::RuntimeWarning')  # the overflow is the point
def test_forward_euler_goes_unstable_where_exact_scheme_stays_bounded() -> None:
    """Table 5.1 stiffness σ0 = 1e5 with an abrupt velocity at T = 0.1 ms (section 3.1.4)."""
    p = FrictionParams(sigma_0=1e5, sigma_1=2 * math.sqrt(1e5))
    g_max = max(p.F_s_pos, p.F_s_neg)
    v = np.concatenate([np.zeros(200), np.full(300, 0.5), np.full(300, -0.5)])
    euler, exact = make_estimator('lugre_euler', p, T), make_estimator('lugre_freidovich', p, T)
    euler_z, exact_z = [], []
    for vk in v:
        euler.step(vk)
        exact.step(vk)
        euler_z.append(euler.z)
        exact_z.append(exact.z)
    assert not np.all(np.abs(euler_z) < 1e3 * g_max)  # left any bound near g (or overflowed)
    assert np.abs(exact_z).max() <= g_max * (1 + 1e-12)


def ramp_force(v_d: float) -> tuple[np.ndarray, np.ndarray]:
    """Table 5.1 ramp: v from -0.5 at 0.25 1/s², continuous LuGre (1.1-1.4) by Radau."""
    p = symmetric(F_c=0.2, F_s=0.4, v_s=0.01, sigma_0=1e5, sigma_1=2 * math.sqrt(1e5), F_v=0.0,
                  v_d=v_d)
    sol = solve_ivp(lambda t, s: [lugre.lugre_rhs_original(s[0], -0.5 + 0.25 * t, p)],
                    (0.0, 2.2), [-p.F_c_pos / p.sigma_0], method='Radau', rtol=1e-10,
                    atol=1e-14, dense_output=True, max_step=1e-3)
    t = np.linspace(1.9, 2.2, 300001)  # v from -0.025 to +0.05
    v = -0.5 + 0.25 * t
    z = sol.sol(t)[0]
    force = np.array([lugre.lugre_force_original(zi, vi, p) for zi, vi in zip(z, v, strict=True)])
    return v, force


def local_maxima(force: np.ndarray, tol: float = 1e-7) -> int:
    """Number of strict local maxima (rise then fall by more than tol) of a sampled curve."""
    d = np.diff(force)
    d = d[np.abs(d) > tol]
    return int(np.sum((d[:-1] > 0) & (d[1:] < 0)))


def test_table_5_1_ramp_overshoot_and_non_monotone_decline() -> None:
    """Figs. 5.9-5.12: large v_d overshoots F_s; small v_d trades it for a non-monotone decline.

    Measured with Table 5.1 as published: v_d = 2000 peaks at 0.76 N (F_s = 0.4 N); v_d =
    0.15 v_s peaks at 0.408 N (within 2.5 % of F_s, the damping hump of Fig. 5.12) and rises again
    after it; below about 0.145 v_s the peak stays at or under F_s and the curve keeps two humps.
    """
    F_s = 0.4
    v, force = ramp_force(2000.0)
    assert force.max() > 1.5 * F_s
    assert local_maxima(force[v > 0]) == 1
    v, force = ramp_force(0.15 * 0.01)
    assert F_s < force.max() <= 1.025 * F_s
    assert local_maxima(force[v > 0]) >= 2
    v, force = ramp_force(0.14 * 0.01)
    assert force.max() <= F_s
    assert local_maxima(force[v > 0]) >= 2


@pytest.mark.parametrize('model', ['lugre', 'lugre_freidovich'])
@pytest.mark.parametrize('velocity', [-1.0, -0.05, -0.002, 0.002, 0.05, 1.0])
def test_constant_velocity_settles_to_steady_state_map(model: str, velocity: float) -> None:
    """Eqs. 4.6-4.8: at constant v the estimate settles to g(v) sgn(v) + F_v v."""
    p = FrictionParams()
    est = make_estimator(model, p, T)
    for _ in range(20000):  # 2 s >> g/(σ0 |v|) = 21 ms at the slowest velocity
        force = est.step(velocity)
    np.testing.assert_allclose(force, lugre.steady_state_force(velocity, p), rtol=1e-9)


def test_dahl_with_exponent_one_equals_lugre_with_constant_level_and_no_damping() -> None:
    """Section 3.1.6: Dahl (i = 1) is LuGre with g = F_c and σ1 = 0."""
    p = FrictionParams(F_c_pos=0.014, F_s_pos=0.014, F_c_neg=0.014, F_s_neg=0.014, sigma_1=0.0,
                       F_v_pos=0.0, F_v_neg=0.0, dahl_F_c=0.014, dahl_sigma_0=340.0)
    v = velocity_trace(3000)
    dahl, lug = Dahl(p, T), LugreFreidovich(p, T)
    np.testing.assert_allclose([dahl.step(x) for x in v], [lug.step(x) for x in v],
                               rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize('exponent', [0.5, 2.0, 3.0])
def test_dahl_exponent_step_is_exact_for_held_velocity(exponent: float) -> None:
    """The closed-form Dahl step for i != 1 matches Radau on the held velocity."""
    p = FrictionParams(dahl_exponent=exponent)
    v = velocity_trace(400)
    dahl = Dahl(p, T)
    z = 0.0
    for vk in v:
        dahl.step(vk)
        sol = solve_ivp(lambda t, s, vk=vk: [vk * max(0.0, 1 - p.dahl_sigma_0 / p.dahl_F_c
                                               * math.copysign(1, vk) * s[0]) ** exponent],
                        (0.0, T), [z], method='Radau', rtol=1e-11, atol=1e-15)
        z = sol.y[0, -1]
        np.testing.assert_allclose(dahl.z, p.dahl_sigma_0 * z, rtol=1e-6, atol=1e-10)


def test_table_c2_violates_passivity_at_small_velocities() -> None:
    """Section 4.2.5: Table C.2 violates eq. 1.5 at small |v|; it holds once σ1(v) has decayed."""
    p = FrictionParams()
    v = np.array([-0.02, -1e-3, 0.0, 1e-3, 0.02, 0.05])
    report = lugre.passivity_report(p, v)
    np.testing.assert_allclose(lugre.passivity_bound(p, 'pos'), 0.00023 * 0.014 / 0.005)
    assert not report['passive'][1:4].any()
    assert report['passive'][[0, 4, 5]].all()
    # constant damping (v_d -> infinity) violates it everywhere
    assert not lugre.passivity_report(p.replace(v_d=1e9), v)['passive'].any()


def test_dissipativity_report_bounds_the_damping() -> None:
    """Section 5.2: 0 <= σ1(v) <= 4 σ0 g(v)/|v|; a constant σ1 fails at high speed."""
    p = FrictionParams(v_d=1e9)  # σ1 constant = 1 Nm s/rad
    v = np.array([0.0, 0.1, 10.0, 100.0])
    report = lugre.dissipativity_report(p, v)
    np.testing.assert_array_equal(report['dissipative'], [True, True, True, False])
    assert lugre.dissipativity_report(FrictionParams(), v)['dissipative'].all()
