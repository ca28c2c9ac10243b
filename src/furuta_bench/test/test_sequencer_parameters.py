"""The bench's sequencer built from its parameters, and the stamps of its cycle markers."""

from __future__ import annotations

import math

import pytest

from furuta_bench.sequencer import (
    END,
    START,
    BenchSequencer,
    ExperimentSequencer,
    MarkerStamps,
    Run,
    describe_marker,
    sequencer_from_parameters,
)

VALUES = {'cycles': ['zero', 'step'], 'schemes': ['none', 'dahl'], 'repeats': 2, 'duration_s': 1.0,
          'settle_s': 0.5, 'step_amplitude_rad': math.pi / 4, 'step_period_s': 10.0,
          'chirp_c1': 0.0075, 'experiment': 'cycles', 'levels': [0.02], 'k_u': 10.96,
          'reference_lead_s': 0.005, 'switch_timeout_s': 2.5}


def test_cycles_give_the_repeat_major_plan() -> None:
    """2 cycles × 2 schemes × 2 repeats, repeat-major."""
    s = sequencer_from_parameters(VALUES)
    assert isinstance(s, BenchSequencer)
    assert len(s.plan) == 8 and s.plan[0] == Run('zero', 'none', 0) and s.plan[4].repeat == 1
    assert s.switch_timeout_ns == 2_500_000_000


def test_an_experiment_gives_the_experiment_sequencer_and_a_bad_scheme_is_named() -> None:
    """Experiment = ramp: one run per level and repeat; a scheme not known: refused by name."""
    s = sequencer_from_parameters({**VALUES, 'experiment': 'ramp', 'levels': [0.01, 0.02]})
    assert isinstance(s, ExperimentSequencer) and len(s.plan) == 4
    with pytest.raises(ValueError, match="schemes: 'lugre_x'"):
        sequencer_from_parameters({**VALUES, 'schemes': ['lugre_x']})


def test_end_is_stamped_start_plus_duration_however_late_it_is_seen() -> None:
    """START at the state's stamp; END at START + duration even if seen 3 ms late."""
    stamps = MarkerStamps(1_000_000_000)
    assert stamps.stamp(START, 2_000_000_000) == 2_000_000_000
    assert stamps.stamp(END, 3_003_000_000) == 3_000_000_000
    assert describe_marker(END, Run('step', 'dahl', 1), 3_000_000_000) == 'END step/dahl repeat 1 at 3.000 s'


def test_with_a_lead_the_switch_after_end_waits_until_the_states_reach_end() -> None:
    """Stepped 5 ms ahead of the states: END is emitted 5 ms early, the model switch only at END.

    A switch requested with END would put the next scheme on the window's last 5 samples.
    """
    ms = 1_000_000
    seq = BenchSequencer([Run('zero', 'none', 0), Run('zero', 'dahl', 0)], duration_s=0.01,
                         settle_s=0.0, lead_s=0.005)
    seq.active_scheme = 'none'
    actions = {t: seq.step(t) for t in range(0, 30 * ms, ms)}  # t: the led stamp
    end_at = [t for t, a in actions.items() if END in [e for e, _ in a.markers]]
    switch_at = [t for t, a in actions.items() if a.switch_to == 'dahl']
    assert end_at == [10 * ms] and switch_at == [15 * ms]  # END stamp + lead: the states' END


def test_a_negative_lead_or_no_switch_timeout_is_refused_naming_it() -> None:
    """lead_s < 0 would answer states late, switch_timeout_s 0 skip every switch: refused by value."""
    with pytest.raises(ValueError, match='lead_s = -0.001'):
        BenchSequencer([Run('zero', 'none', 0)], duration_s=1.0, settle_s=0.0, lead_s=-0.001)
    with pytest.raises(ValueError, match='switch_timeout_s = 0'):
        BenchSequencer([Run('zero', 'none', 0)], duration_s=1.0, settle_s=0.0, switch_timeout_s=0)
