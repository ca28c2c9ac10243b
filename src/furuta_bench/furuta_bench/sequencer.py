"""The bench's test-cycle sequence (sections 3.2.1-3.2.2, 6.2) as a pure state machine.

A plan is a list of runs (cycle, scheme, repeat). Fed with the stamps of the measured states (the
bench's clock, so it works the same in real time and in lockstep), the sequencer says per state:
which reference to publish, which cycle markers to emit and when to switch the friction model.
Per run: switch the model if it differs from the last run's (wait for the parameter service's
answer, at most ``switch_timeout_s`` of state time: a friction node that died or hangs does not
stop the plan, its scheme's runs are skipped as refused), hold a zero reference for ``settle_s``
so the switch and the previous cycle's tail die out, emit START, play the cycle's reference for
``duration_s``, emit END at the first state at or after the window's end (the window is
[START, END), as the scorer reads it).
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np

from furuta_controller.references import CYCLES, Reference
from furuta_friction.estimators import MODEL_NAMES
from furuta_ros_support.parameter_spec import ParamSpec

START, END = 0, 1


@dataclasses.dataclass(frozen=True)
class Run:
    """One evaluation window of the plan."""

    cycle: str
    scheme: str
    repeat: int


def bench_plan(cycles: list[str], schemes: list[str], repeats: int) -> list[Run]:
    """Repeat-major plan: every scheme's cycles once, then again; refuses bad names by field."""
    for c in cycles:
        if c not in CYCLES:
            raise ValueError(f'cycles: {c!r} is not one of {", ".join(CYCLES)}')
    for s in schemes:
        if s not in MODEL_NAMES:
            raise ValueError(f'schemes: {s!r} is not one of {", ".join(MODEL_NAMES)}')
    if not cycles or not schemes:
        raise ValueError(f'cycles = {cycles!r}, schemes = {schemes!r}: both must be non-empty')
    if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
        raise ValueError(f'repeats = {repeats!r}: must be a whole number >= 1')
    return [Run(c, s, r) for r, s, c in itertools.product(range(repeats), schemes, cycles)]


@dataclasses.dataclass(frozen=True)
class Action:
    """What to do at one state: publish ``reference``; emit ``markers``; request ``switch_to``.

    ``unanswered``: the scheme whose switch went unanswered for ``switch_timeout_s`` at this
    state, and the reason its runs were skipped.
    """

    reference: np.ndarray
    markers: tuple[tuple[int, Run], ...] = ()
    switch_to: str | None = None
    done: bool = False
    unanswered: tuple[str, str] | None = None


class BenchSequencer:
    """Step through a plan on state stamps [ns].

    ``lead_s``: the bench steps this on the stamp of the state it answers plus ``lead_s``, so each
    reference reaches the controller ahead of the state of its stamp (the controller keeps them
    by stamp). A model switch after END is requested once that lead has passed too, i.e. when
    the states themselves reach END: the window's last samples keep their scheme.

    ``switch_timeout_s``: state time a switch waits for its answer. Without one the scheme's runs
    are skipped, and the model in force is then unknown (a late answer may yet have switched it),
    so the next run asks for its scheme whatever the last one was.
    """

    def __init__(self, plan: list[Run], *, duration_s: float, settle_s: float,
                 references: dict[str, Reference] | None = None, lead_s: float = 0.0,
                 switch_timeout_s: float = 10.0) -> None:
        if not duration_s > 0 or not settle_s >= 0 or not lead_s >= 0 or not switch_timeout_s > 0:
            raise ValueError(f'duration_s = {duration_s!r}, settle_s = {settle_s!r}, lead_s = '
                             f'{lead_s!r}, switch_timeout_s = {switch_timeout_s!r}: need > 0, >= 0, '
                             '>= 0, > 0')
        self.lead_ns = int(round(lead_s * 1e9))
        self.switch_timeout_ns = int(round(switch_timeout_s * 1e9))
        self.plan = list(plan)
        self.duration_ns = int(round(duration_s * 1e9))
        self.settle_ns = int(round(settle_s * 1e9))
        self.references = {c: Reference(kind=c) for c in CYCLES}
        self.references.update(references or {})
        self.index = 0
        self.active_scheme: str | None = None
        self.phase = 'switch'
        self.phase_since = 0
        self.skipped: list[tuple[Run, str]] = []
        self._zero = np.zeros(4)

    @property
    def current(self) -> Run | None:
        """The run in progress, None when done."""
        return self.plan[self.index] if self.index < len(self.plan) else None

    def switch_result(self, ok: bool, reason: str, t_ns: int, scheme: str | None = None) -> None:
        """The parameter service answered; a refused scheme's runs are skipped with the reason.

        ``scheme``: what the answered request asked for; an answer to an earlier request (one
        that timed out) is ignored.
        """
        if self.phase != 'switching' or scheme not in (None, self.current.scheme):
            return
        if ok:
            self.active_scheme = self.current.scheme
            self.phase, self.phase_since = 'settle', t_ns
            return
        self._skip_scheme(reason)

    def _skip_scheme(self, reason: str) -> None:
        refused = self.current.scheme
        while self.current is not None and self.current.scheme == refused:
            self.skipped.append((self.current, reason))
            self.index += 1
        self.phase = 'switch'

    def step_state(self, t_ns: int, x: tuple[float, float, float, float]) -> Action:
        """:meth:`step` for the state ``x`` stamped ``t_ns`` (the bench node's call)."""
        return self.step(t_ns)

    def step(self, t_ns: int) -> Action:
        """Action for the state stamped t_ns."""
        run = self.current
        if run is None:
            return Action(self._zero, done=True)
        if self.phase == 'switch':
            if run.scheme == self.active_scheme:
                self.phase, self.phase_since = 'settle', t_ns
            elif t_ns - self.phase_since < self.lead_ns:  # the states have not reached END yet
                return Action(self._zero)
            else:
                self.phase, self.phase_since = 'switching', t_ns
                return Action(self._zero, switch_to=run.scheme)
        if self.phase == 'switching':
            if t_ns - self.phase_since < self.switch_timeout_ns:
                return Action(self._zero)
            reason = f'no answer to the switch within switch_timeout_s = {self.switch_timeout_ns * 1e-9:g} s'
            self._skip_scheme(reason)
            self.active_scheme, self.phase_since = None, t_ns  # unknown: a late answer may switch it
            return dataclasses.replace(self.step(t_ns), unanswered=(run.scheme, reason))
        if self.phase == 'settle':
            if t_ns - self.phase_since < self.settle_ns:
                return Action(self._zero)
            self.phase, self.phase_since = 'run', t_ns
            return Action(self._reference(run, 0), markers=((START, run),))
        elapsed = t_ns - self.phase_since
        if elapsed < self.duration_ns:
            return Action(self._reference(run, elapsed))
        self.index += 1
        self.phase, self.phase_since = 'switch', t_ns
        follow = self.step(t_ns)
        return dataclasses.replace(follow, markers=((END, run),) + follow.markers)

    def _reference(self, run: Run, elapsed_ns: int) -> np.ndarray:
        return self.references[run.cycle].state(elapsed_ns * 1e-9)


# -- identification experiments on the graph (chapter 4, pendulum detached) ------------------------

#: kind -> what ``level`` is: ramp amplitude [Nm] (one triangle 0 → +A → −A → 0 per window),
#: constant moment [Nm], presliding ramp top [Nm], P gain K_p [V/rad] (a step of the reference),
#: velocity reference [rad/s] (PI control)
ID_EXPERIMENTS = ('ramp', 'constant', 'presliding', 'p_oscillation', 'velocity')


@dataclasses.dataclass(frozen=True)
class IdAction:
    """What to do at one state: apply ``torque`` [Nm]; emit ``markers``."""

    torque: float
    markers: tuple[tuple[int, Run], ...] = ()
    done: bool = False


class ExperimentSequencer:
    """Identification runs one after another on state stamps.

    Per run: zero moment for ``settle_s``, START, the experiment's moment for ``duration_s``,
    END. Markers carry the kind as ``cycle`` and the level as ``scheme`` (``furuta identify``
    reads them back).
    """

    def __init__(self, kind: str, levels: list[float], repeats: int, *, duration_s: float,
                 settle_s: float, k_u: float = 10.96, pi_gains: tuple[float, float] = (0.05, 0.5),
                 step_rad: float = 1.0) -> None:
        if kind not in ID_EXPERIMENTS:
            raise ValueError(f'experiment = {kind!r}: must be one of {", ".join(ID_EXPERIMENTS)}')
        if not levels or not all(math.isfinite(x) for x in levels):
            raise ValueError(f'levels = {levels!r}: need at least one finite value')
        if not duration_s > 0 or not settle_s >= 0 or not k_u > 0:
            raise ValueError(f'duration_s = {duration_s!r}, settle_s = {settle_s!r}, '
                             f'k_u = {k_u!r}: need > 0, >= 0, > 0')
        self.kind = kind
        self.plan = [Run(kind, f'{x:g}', r) for r in range(repeats) for x in levels]
        self.levels = [float(x) for _ in range(repeats) for x in levels]
        self.duration_ns = int(round(duration_s * 1e9))
        self.settle_ns = int(round(settle_s * 1e9))
        self.k_u, self.gains, self.step_rad = k_u, pi_gains, step_rad
        self.index = 0
        self.phase, self.since = 'settle', None
        self._phi0 = 0.0
        self._integral = 0.0
        self._last_t: int | None = None
        self.skipped: list[tuple[Run, str]] = []  # the bench's report; nothing is ever skipped here
        self.lead_ns = 0  # the moment answers the state it was computed on

    def step_state(self, t_ns: int, x: tuple[float, float, float, float]) -> IdAction:
        """:meth:`step` for the state ``x`` = (φ, φ̇, θ, θ̇) stamped ``t_ns``."""
        return self.step(t_ns, x[0], x[1])

    def step(self, t_ns: int, phi: float, phi_dot: float) -> IdAction:
        """Moment and markers for the state (t_ns, φ, φ̇)."""
        dt = 0.0 if self._last_t is None else (t_ns - self._last_t) * 1e-9
        self._last_t = t_ns
        if self.index >= len(self.plan):
            return IdAction(0.0, done=True)
        if self.since is None:
            self.since = t_ns
        run, level = self.plan[self.index], self.levels[self.index]
        if self.phase == 'settle':
            if t_ns - self.since < self.settle_ns:
                return IdAction(0.0)
            self.phase, self.since = 'run', t_ns
            self._phi0, self._integral = phi, 0.0
            return IdAction(self._moment(0.0, level, phi, phi_dot, 0.0), markers=((START, run),))
        elapsed = t_ns - self.since
        if elapsed < self.duration_ns:
            return IdAction(self._moment(elapsed * 1e-9, level, phi, phi_dot, dt))
        self.index += 1
        self.phase, self.since = 'settle', t_ns
        return IdAction(0.0, markers=((END, run),), done=self.index >= len(self.plan))

    def _moment(self, tc: float, level: float, phi: float, phi_dot: float, dt: float) -> float:
        T = self.duration_ns * 1e-9
        if self.kind == 'constant':
            return level
        if self.kind == 'presliding':
            return level * tc / T
        if self.kind == 'ramp':
            x = tc / T
            return level * (4 * x if x < 0.25 else 2 - 4 * x if x < 0.75 else 4 * x - 4)
        if self.kind == 'p_oscillation':
            return level * (self._phi0 + self.step_rad - phi) / self.k_u
        err = level - phi_dot
        self._integral += err * dt
        return self.gains[0] * err + self.gains[1] * self._integral


def describe_run(run: Run) -> str:
    """``cycle/scheme repeat r``, as the bench logs a run."""
    return f'{run.cycle}/{run.scheme} repeat {run.repeat}'


def describe_marker(event: int, run: Run, stamp_ns: int) -> str:
    """One log line of a cycle marker."""
    return f'{"START" if event == START else "END"} {describe_run(run)} at {stamp_ns * 1e-9:.3f} s'


def sequencer_from_parameters(v: dict) -> BenchSequencer | ExperimentSequencer:
    """The bench's sequencer for its parameter values ``v`` (the bench node's SPECS)."""
    if v['experiment'] != 'cycles':
        return ExperimentSequencer(v['experiment'], list(v['levels']), v['repeats'],
                                   duration_s=v['duration_s'], settle_s=v['settle_s'], k_u=v['k_u'])
    a = v['step_amplitude_rad']
    references = {'step': Reference('step', amplitude=a, period=v['step_period_s']),
                  'chirp': Reference('chirp', amplitude=a, c1=v['chirp_c1'])}
    return BenchSequencer(bench_plan(list(v['cycles']), list(v['schemes']), v['repeats']),
                          duration_s=v['duration_s'], settle_s=v['settle_s'], references=references,
                          lead_s=v['reference_lead_s'], switch_timeout_s=v['switch_timeout_s'])


class MarkerStamps:
    """Stamps of the cycle markers: the window is exactly [START, START + duration).

    START is stamped with the state that opened the window; END comes at the first state at or
    after the window's end but is stamped START + duration, however many states were not seen.
    """

    def __init__(self, duration_ns: int) -> None:
        self.duration_ns = duration_ns
        self._start_ns = 0

    def stamp(self, event: int, t_ns: int) -> int:
        """Stamp [ns] of a marker ``event`` emitted at the state stamped ``t_ns``."""
        if event == START:
            self._start_ns = t_ns
            return t_ns
        return self._start_ns + self.duration_ns


#: the bench node's parameters (read-only: the plan is fixed at start)
BENCH_SPECS = [
    ParamSpec('cycles', ['zero', 'step', 'chirp'], 'test cycles of each scheme, in order'),
    ParamSpec('schemes', ['none', 'coulomb', 'dahl', 'lugre_freidovich', 'lugre_observer_freidovich'],
              'friction models compared (furuta_friction.MODEL_NAMES)'),
    ParamSpec('repeats', 3, 'repeats of every cycle and scheme (eq. 3.21)', 1, 1000),
    ParamSpec('duration_s', 20.0, 'length of each evaluation window [s]', 0.01, 3600.0),
    ParamSpec('settle_s', 2.0, 'zero reference before each window [s]', 0.0, 600.0),
    ParamSpec('reference_lead_s', 0.005, 'the reference and markers answering a state are stamped '
              'this much after it, so the controller has each reference before the state of its '
              'stamp, as the lockstep runner (a bench late by a few periods changes nothing); 0 = '
              'the state\'s own stamp', 0.0, 0.1),
    ParamSpec('step_amplitude_rad', math.pi / 4, 'step height and chirp amplitude [rad]', 0.0, 3.2),
    ParamSpec('step_period_s', 10.0, 'step period [s]', 0.01, 3600.0),
    ParamSpec('chirp_c1', 0.0075, 'chirp coefficient c1 of eq. 3.18 [1/s²]', 0.0, 100.0),
    ParamSpec('friction_node', '/friction_estimator', 'node whose `model` parameter is switched'),
    ParamSpec('switch_timeout_s', 10.0, 'state time a model switch waits for the friction node\'s '
              'answer [s]; unanswered, that scheme\'s runs are skipped and logged', 0.01, 3600.0),
    ParamSpec('experiment', 'cycles', 'cycles: the test cycles through the controller; or an '
              'identification experiment driving /furuta/arm_torque itself (pendulum detached, '
              'no controller)', choices=('cycles', *ID_EXPERIMENTS)),
    ParamSpec('levels', [0.02], 'identification: moment [Nm], ramp amplitude [Nm], K_p [V/rad] or '
              'velocity reference [rad/s] per run'),
    ParamSpec('k_u', 10.96, 'identification: voltage constant for P control [V/Nm]', 0.01, 1000.0),
    ParamSpec('record_bag', '', 'bag directory to record the run into ("" = do not record)'),
    ParamSpec('shutdown_when_done', True, 'exit after the last window'),
    ParamSpec('score_bags', '', 'bags to score instead of running the plan, separated by ":" '
              '("": run it; the bag it records is scored at its end, score.json and the Q11 plot '
              'beside the bag)'),
    ParamSpec('wait_for_catch', False, 'start the plan once the controller reports the balance '
              'phase on /furuta/status (a swing-up stays out of the windows)'),
    ParamSpec('nice', 5, 'nice value of the bench and the recorder it starts, 0-19: when the machine '
              'is short of CPU the loop nodes (at 0) come first (docs/graph_cost.md)', 0, 19),
]
