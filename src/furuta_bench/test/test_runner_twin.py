"""The runner's twin of a graph bag's windows: the first replayed exactly, later ones from the bag's state."""

from __future__ import annotations

import dataclasses
import pathlib

import numpy as np
import pytest

from furuta_bench.analysis.score import score_bag
from furuta_bench.bags.bagio import write_tape
from furuta_bench.sim import runner_twin
from furuta_bench.sim.lockstep import simulate
from furuta_bench.sim.scenario import Scenario

T = 1e-3


def recorded(tmp_path: pathlib.Path, *, kind: str, model: str, start: float, duration: float):
    """A runner bag standing in for a graph bag: one window of ``kind``/``model`` at ``start``."""
    s = Scenario(sample_time=T, duration=start + duration).with_changes(**{
        'cycle.kind': kind, 'cycle.start': start, 'cycle.duration': duration, 'estimator.model': model})
    (window,) = score_bag(write_tape(simulate(scenario=s), tmp_path / f'{kind}_{model}'))
    return window


@pytest.mark.parametrize('kind, model', [('step', 'none'), ('chirp', 'lugre_freidovich')])
def test_the_first_window_is_replayed_step_for_step(tmp_path: pathlib.Path, kind: str, model: str) -> None:
    """A window opened 2.3 s after the plant's start: the twin runs the same scenario, same Q11."""
    window = recorded(tmp_path, kind=kind, model=model, start=2.3, duration=3.0)
    (twin,) = runner_twin.twin_scores([window], tmp_path / 'twin', settle_s=1.5)
    np.testing.assert_allclose(twin.Q11, window.Q11, rtol=1e-12)


def test_a_later_window_starts_from_the_recorded_state_inside_the_limit_cycle(tmp_path: pathlib.Path) -> None:
    """Without compensation the limit cycle runs through any settle: the twin takes the bag's state.

    The window [8, 12] s of a run in its limit cycle, scored as if a later graph window: its twin
    from the recorded state at 6.5 s (1.5 s settle, bristle state z restarted at 0) gives the
    same Q11 within 1 % (6e-6 here).
    """
    s = Scenario(sample_time=T, duration=12.0).with_changes(**{
        'cycle.kind': 'zero', 'cycle.start': 8.0, 'cycle.duration': 4.0})
    (window,) = score_bag(write_tape(simulate(scenario=s), tmp_path / 'long'))
    earlier = dataclasses.replace(window, start_s=0.0, end_s=1.0)  # makes [8, 12] a later window
    twins = runner_twin.twin_scores([earlier, window], tmp_path / 'twin', settle_s=1.5)
    print(f'limit cycle window: graph {window.Q11:.6e}, twin {twins[1].Q11:.6e}')
    np.testing.assert_allclose(twins[1].Q11, window.Q11, rtol=0.01)


def test_agreement_compares_all_but_the_compensated_zero_window() -> None:
    """The verdicts: within 5 % agrees; the zero window with compensation is not compared."""
    rows = [runner_twin.Agreement('step', 'none', 1.04, 1.0, True),
            runner_twin.Agreement('chirp', 'lugre_freidovich', 1.06, 1.0, True),
            runner_twin.Agreement('zero', 'lugre_freidovich', 2.0, 1.0, False)]
    assert [r.agrees for r in rows] == [True, False, True]
    table = runner_twin.format_agreement(rows)
    assert 'DIFFER' in table and 'not compared' in table and '+6.00%' in table


def test_a_later_window_without_the_settle_state_is_refused_by_name(tmp_path: pathlib.Path) -> None:
    """twin_scenario for a window after the first needs the graph's state: refused naming the window."""
    window = recorded(tmp_path, kind='step', model='none', start=0.5, duration=0.5)
    with pytest.raises(ValueError, match='step/none: a window after the first'):
        runner_twin.twin_scenario(window, first=False, settle_s=0.5, sample_time=T)
