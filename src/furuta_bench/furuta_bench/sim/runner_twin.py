"""The lockstep runner's twin of a graph run: the same windows, simulated in-process, side by side.

The node graph in lockstep and the runner step the same cores (plant kernels, LQ, friction
models), so on the same scenario at the same control rate they must give the same Q (eq. 3.20).
:func:`twin_scores` re-runs every window a graph bag holds on the runner: the window's cycle and
scheme, the runner's default scenario (Table C.2 plant and friction, state feedback), no sensor
noise, at ``sample_time``. The graph's first window comes after the plant's start from its
initial state (θ0 = 0.1 rad, at rest), so its twin starts there too and opens the window at
the same stamp: the same run, step for step. A later window comes after the previous one, and
without compensation the friction limit cycle carries through any settle, so its twin starts
from the state the bag recorded ``settle_s`` before the window, with the settle before it. What
the bag does not hold starts at zero there: the plant's and the estimator's bristle states z,
which re-converge within milliseconds once the arm slides.

:func:`agreement` says where the two must agree: on the step and chirp windows, and on the zero
window without compensation (the friction limit cycle). The zero window with compensation is
printed but not judged: its Q11 is the decay of the start transient to numerical zero (1e-6 rad²
at 1 kHz against 1e-10 at 10 kHz), which says more about where the window starts than about the
loop.
"""

from __future__ import annotations

import dataclasses
import pathlib

import numpy as np

from furuta_bench.analysis.score import STATE_TOPIC, WindowScore, score_bag
from furuta_bench.bags.bagio import write_tape
from furuta_bench.bags.bagread import furuta_states, read_bag
from furuta_bench.sim.lockstep import simulate
from furuta_bench.sim.scenario import Scenario

#: relative difference of Q11 within which graph and runner agree
TOLERANCE = 0.05


@dataclasses.dataclass(frozen=True)
class Agreement:
    """One window's Q11 on the graph and on the runner."""

    cycle: str
    scheme: str
    graph_Q11: float
    runner_Q11: float
    compared: bool

    @property
    def relative_difference(self) -> float:
        """(graph − runner) / runner."""
        return (self.graph_Q11 - self.runner_Q11) / self.runner_Q11

    @property
    def agrees(self) -> bool:
        """Within :data:`TOLERANCE`, or not compared."""
        return not self.compared or abs(self.relative_difference) <= TOLERANCE


def twin_scenario(window: WindowScore, *, first: bool, settle_s: float, sample_time: float,
                  settle_state: tuple[float, float, float, float] | None = None,
                  base: Scenario | None = None) -> Scenario:
    """The runner scenario of one graph window (module docstring).

    ``settle_state``: the graph's state ``settle_s`` before the window, for a window not first.
    """
    base = base or Scenario()
    if first:
        start, x0 = window.start_s, base.initial_state
    elif settle_state is None:
        raise ValueError(f'{window.cycle}/{window.scheme}: a window after the first needs the state '
                         'the graph had settle_s before it')
    else:
        start, x0 = settle_s, tuple(float(v) for v in settle_state)
    duration = window.end_s - window.start_s
    return base.with_changes(**{
        'sample_time': sample_time, 'duration': start + duration, 'initial_state': x0,
        'cycle.kind': window.cycle, 'cycle.start': start, 'cycle.duration': duration,
        'estimator.model': window.scheme})


def state_before(states: tuple[np.ndarray, np.ndarray], t_s: float,
                 where: str) -> tuple[float, float, float, float]:
    """The state stamped last at or before ``t_s`` [s] among ``states`` (stamps [ns], values)."""
    t_ns, x = states
    i = int(np.searchsorted(np.asarray(t_ns), int(round(t_s * 1e9)), side='right')) - 1
    if i < 0:
        raise ValueError(f'{where}: no {STATE_TOPIC} at or before {t_s:.3f} s')
    return tuple(float(v) for v in x[i])


def twin_scores(windows: list[WindowScore], out: str | pathlib.Path, *, settle_s: float,
                sample_time: float = 1e-3, base: Scenario | None = None) -> list[WindowScore]:
    """Run each window's twin, record it as a bag under ``out``, score the bag; in ``windows``' order.

    The windows are one graph bag's (``score_bag``); the first is the earliest. ``base``: the
    scenario the twins start from (default ``Scenario()``; a graph given a ``params_file`` has
    its plant, plant friction and effects).
    """
    out = pathlib.Path(out)
    first_start = min(w.start_s for w in windows)
    states: dict[str, tuple[np.ndarray, np.ndarray]] = {}  # each bag read once
    scores = []
    for i, w in enumerate(windows):
        first = w.start_s == first_start
        if not first and w.bag not in states:
            states[w.bag] = furuta_states(read_bag(w.bag, topics=[STATE_TOPIC]).topics[STATE_TOPIC])
        scenario = twin_scenario(w, first=first, settle_s=settle_s, sample_time=sample_time, base=base,
                                 settle_state=None if first else
                                 state_before(states[w.bag], w.start_s - settle_s, w.bag))
        bag = write_tape(simulate(scenario=scenario), out / f'{i:02d}_{w.cycle}_{w.scheme}_r{w.repeat}',
                         repeat=w.repeat)
        problems: list[str] = []
        (score,) = score_bag(bag, problems=problems) or [None]
        if score is None:
            raise RuntimeError(f'{bag}: the runner twin scored no window ({"; ".join(problems)})')
        scores.append(score)
    return scores


def agreement(graph: list[WindowScore], runner: list[WindowScore]) -> list[Agreement]:
    """Pair each graph window with its twin; mark the ones that must agree (module docstring)."""
    return [Agreement(g.cycle, g.scheme, g.Q11, r.Q11,
                      compared=g.cycle != 'zero' or g.scheme == 'none')
            for g, r in zip(graph, runner, strict=True)]


def format_agreement(rows: list[Agreement]) -> str:
    """The side-by-side table."""
    lines = [f'  {"cycle":<6} {"scheme":<18} {"graph Q11":>10} {"runner Q11":>11} {"diff":>8}  verdict']
    for a in rows:
        verdict = ('agree' if a.agrees else f'DIFFER (over {TOLERANCE:.0%})') if a.compared else \
            'not compared (start transient)'
        lines.append(f'  {a.cycle:<6} {a.scheme:<18} {a.graph_Q11:>10.4e} {a.runner_Q11:>11.4e} '
                     f'{a.relative_difference:>+8.2%}  {verdict}')
    return '\n'.join(lines)
