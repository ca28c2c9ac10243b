"""Parameter storms: the plan, the judge, and the switch bound against the real estimators."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from furuta_bench.faults.param_storm import (
    DYNAMIC_MODELS,
    StormCall,
    StormJudge,
    applied,
    envelope,
    refusal_names_call,
    storm_plan,
    switch_bound_nm,
)
from furuta_friction.estimators import MODEL_NAMES, handover_state, make_estimator
from furuta_friction.params import FrictionParameterError, FrictionParams


def test_the_plan_is_drawn_from_its_seed_and_covers_every_model_and_bad_kind() -> None:
    """Same seed, same storm; 1000 calls switch to every model and send every kind of bad value."""
    plan = storm_plan(1000, seed=7)
    assert plan == storm_plan(1000, seed=7) and plan != storm_plan(1000, seed=8)
    bad = [c for c in plan if c.bad]
    assert 0.25 < len(bad) / len(plan) < 0.35
    assert {c.bad for c in bad} == {'unknown model', 'number for the model', 'string for a number',
                                    'nan', 'negative', 'too large', 'stiction below Coulomb'}
    assert {c.value for c in plan if c.name == 'model' and not c.bad} == set(MODEL_NAMES)


def _apply(now: FrictionParams, call: StormCall) -> FrictionParams:
    """The estimator's own checks of a friction parameter, without a node (the core's refusal)."""
    if not isinstance(call.value, (int, float)) or isinstance(call.value, bool):
        raise FrictionParameterError(call.name, call.value, 'must be a number')
    lo, hi = FrictionParams.value_range(call.name)
    if not (math.isfinite(call.value) and lo <= call.value <= hi):
        raise FrictionParameterError(call.name, call.value, f'must be in [{lo}, {hi}]')
    return now.replace(**{call.name: call.value})


def test_the_plan_knows_which_calls_the_core_refuses() -> None:
    """Applied in order to FrictionParams, exactly the calls marked bad are refused (pair rules too)."""
    now = FrictionParams()
    for call in storm_plan(1000, seed=3):
        if call.name == 'model':
            assert (call.value in MODEL_NAMES) == (not call.bad), call
            continue
        try:
            now = _apply(now, call)
        except FrictionParameterError as exc:
            assert call.bad, (call, exc)
            assert refusal_names_call(call, str(exc)), (call, exc)
        else:
            assert not call.bad, call


def test_the_judge_fails_a_bad_value_accepted_or_refused_without_its_name() -> None:
    """Accepted bad value, a refusal that names neither, and a refused valid value: three failures."""
    judge = StormJudge()
    bad = StormCall('model', 3, 'number for the model')
    judge.on_answer(0, bad, False, 'model = 3: must be a string')
    assert judge.failures == []
    judge.on_answer(1, bad, True, '')
    judge.on_answer(2, bad, False, "Wrong parameter type, expected 'Type.STRING' got 'Type.INTEGER'")
    judge.on_answer(3, StormCall('sigma_1', 0.5), False, 'busy')
    assert len(judge.failures) == 3 and judge.answers == {'accepted': 1, 'refused': 3}


def _velocity(k: int) -> float:
    """An arm that slides, reverses and sticks (rad/s): a slow sine with flat stretches at zero."""
    v = 0.3 * math.sin(2 * math.pi * k / 700)
    return 0.0 if abs(v) < 0.05 else v


def _offline_storm(seed: int, handover) -> StormJudge:
    """The estimator node's switching, without a node: every 5th sample the next call applies."""
    plan = storm_plan(600, seed=seed)
    judge = StormJudge()
    params, model, k = FrictionParams(), 'none', 0
    estimator, last = make_estimator(model, params, 1e-3), 0.0
    for i, call in enumerate(plan):
        judge.on_sent(call)
        judge.on_answer(i, call, not call.bad, f'{call.name} = {call.value!r}: refused')
        if not call.bad:
            model = call.value if call.name == 'model' else model
            params = params if call.name == 'model' else params.replace(**{call.name: call.value})
            new = make_estimator(model, params, 1e-3)
            handover(estimator, last, new)
            estimator = new
        for _ in range(5):
            v, phi = _velocity(k), 0.01 * math.sin(k / 300)
            judge.on_state(k, (phi, v, 0.0, 0.0))
            last = estimator.step(v, control=0.01 * math.cos(k / 50), position_error=phi,
                                  velocity_error=v)
            judge.on_estimate(k, model, last, estimator.z, v)
            k += 1
    return judge


@pytest.mark.parametrize('seed', [1, 2, 3])
def test_every_switch_of_the_real_estimators_stays_within_its_bound(seed: int) -> None:
    """The estimators and the node's handover: every first estimate after a switch is in bounds."""
    judge = _offline_storm(seed, handover_state)
    assert judge.switches > 150 and judge.failures == [], judge.failures[:5]
    assert 0.05 < judge.largest_share <= 1.0  # the bound is reached in part, not vacuous


def test_a_handover_that_kicks_the_state_is_caught() -> None:
    """Starting each new model from ten times its stiction level, or carrying z unclipped, fails."""
    def kick(old, last, new) -> None:
        new.reset(10 * new.params.F_s_pos)
    judge = _offline_storm(1, kick)
    assert len(judge.failures) >= 50 and all('outside' in f for f in judge.failures)


def test_a_diverged_euler_state_is_not_handed_on() -> None:
    """Forward-Euler LuGre diverges at speed; the next model starts within its stiction levels."""
    p = FrictionParams()
    euler = make_estimator('lugre_euler', p, 1e-3)
    for _ in range(200):
        euler.step(0.5)  # σ0 |v| / g T = 12 > 2: unstable
    assert not abs(euler.z) < 1e3
    for model in ('dahl', 'lugre_freidovich', 'lugre_observer_freidovich'):
        new = make_estimator(model, p, 1e-3)
        handover_state(euler, 0.0, new)
        assert -p.F_s_neg <= new.z <= p.F_s_pos
        assert abs(new.step(0.5)) <= switch_bound_nm(model, envelope([p]), velocity=0.5,
                                                     z_in_nm=p.F_s_pos)


@pytest.mark.parametrize('model', MODEL_NAMES)
def test_the_bound_of_each_model_at_rest_is_its_stiction_level(model: str) -> None:
    """At v = 0 with z within the stiction level: 0 for none, 2 F_s for Euler, F_s otherwise."""
    span = envelope([FrictionParams()])
    F_s = max(FrictionParams().F_s_pos, FrictionParams().F_s_neg)
    expected = {'none': 0.0, 'lugre_euler': 2 * F_s,
                'dahl': max(FrictionParams().dahl_F_c, 0.001)}.get(model, F_s)
    np.testing.assert_allclose(switch_bound_nm(model, span, velocity=0.0, z_in_nm=0.001), expected)
    assert (model in DYNAMIC_MODELS) == make_estimator(model, FrictionParams(), 1e-3).dynamic


def test_the_envelope_spans_the_sets_after_the_valid_calls_only() -> None:
    """Bad values leave the set in force as it was; valid ones change it; the envelope spans them."""
    sets = [FrictionParams()]
    for call in [StormCall('sigma_0', 900.0), StormCall('sigma_0', 1e99, 'too large'),
                 StormCall('F_s_pos', 0.001, 'stiction below Coulomb'), StormCall('model', 'dahl')]:
        sets.append(applied(sets[-1], call))
    span = envelope(sets)
    assert span['sigma_0'] == (FrictionParams().sigma_0, 900.0)
    assert span['F_s_pos'] == (FrictionParams().F_s_pos,) * 2
    assert dataclasses.asdict(FrictionParams()).keys() == span.keys()


def test_the_damping_decay_makes_the_lugre_bound_tight_at_speed() -> None:
    """σ1(v) of eq. 5.4 is all but gone at 0.3 rad/s: the bound is F_s + F_v |v| plus a sliver."""
    p = FrictionParams()
    bound = switch_bound_nm('lugre_freidovich', envelope([p]), velocity=0.3, z_in_nm=p.F_s_pos)
    np.testing.assert_allclose(bound, p.F_s_pos + 0.3 * p.F_v_pos, rtol=1e-6)


def test_the_sets_in_force_run_from_before_the_newest_answer_to_the_newest_call() -> None:
    """Sent calls widen the window; answers move its start, less the slack."""
    from furuta_bench.faults.param_storm import ANSWER_SLACK
    judge = StormJudge()
    plan = [StormCall('sigma_0', 150.0 + i) for i in range(3 * ANSWER_SLACK)]
    for call in plan:
        judge.on_sent(call)
    assert len(judge.in_force(0)) == len(plan) + 1  # nothing answered: the start set too
    judge.on_answer(2 * ANSWER_SLACK, plan[2 * ANSWER_SLACK], True, '')
    assert [p.sigma_0 for p in judge.in_force(0)] == [150.0 + i for i in range(ANSWER_SLACK, len(plan))]


def test_with_clock_stamps_the_sets_in_force_start_after_the_newest_answer_before_the_stamp() -> None:
    """An answer received before a state's stamp was applied before it; later ones tell nothing."""
    judge = StormJudge(clock_stamps=True)
    plan = [StormCall('sigma_0', 150.0 + i) for i in range(5)]
    for call in plan:
        judge.on_sent(call)
    for i in range(5):
        judge.on_answer(i, plan[i], True, '', received_ns=1000 * (i + 1))
    assert [p.sigma_0 for p in judge.in_force(2500)] == [151.0, 152.0, 153.0, 154.0]
    assert len(judge.in_force(999)) == 6  # before every answer: the start set too
    with pytest.raises(ValueError, match='received_ns'):
        judge.on_answer(0, plan[0], True, '')
