"""Parameter storms on a running loop: the calls, and how the answers and the estimates are judged.

A storm is ``n`` parameter sets on the friction estimator, one per call, sent at a fixed rate by
one client: model switches over every model of :data:`~furuta_friction.estimators.MODEL_NAMES`,
valid changes of friction parameters, and bad values of each kind a user types (an unknown
model, a number for the model, a string for a number, NaN, out of range, stiction below
Coulomb). :func:`storm_plan` draws them and knows which must be refused; it keeps track of the
values in force so that a pair rule (``F_s >= F_c``, eq. 3.14) is judged against the values of
the moment. Judged (:class:`StormJudge`):

* every bad value is refused, with a reason that names the parameter and the value, and every
  valid one is accepted;
* at every model switch, the new model's first estimate is within its stiction bounds
  (:func:`switch_bound_nm`): the switch adds no transient of its own (the estimator hands the
  old model's state, or a static map's estimate, over clipped to the stiction levels:
  :func:`~furuta_friction.estimators.handover_state`).

No rclpy here: ``furuta_bench.faults.storm_node`` sends the calls and feeds the judge.
"""

from __future__ import annotations

import bisect
import dataclasses
import math
import random
from typing import Any

from furuta_friction.estimators import MODEL_NAMES, make_estimator
from furuta_friction.params import FrictionParams

#: models whose state z carries over a switch (the others are static maps)
DYNAMIC_MODELS = frozenset(m for m in MODEL_NAMES if make_estimator(m, FrictionParams(), 1e-3).dynamic)

#: the friction parameters a storm changes, with the span of valid values it draws [unit of each]
VALID_SPANS = {'sigma_0': (150.0, 600.0), 'sigma_1': (0.2, 2.0), 'v_s': (0.01, 0.1)}


@dataclasses.dataclass(frozen=True)
class StormCall:
    """One parameter set: ``name = value``; ``bad`` says what is wrong with it ('' when valid)."""

    name: str
    value: Any
    bad: str = ''


def storm_plan(n: int, *, seed: int, bad_share: float = 0.3,
               start: FrictionParams | None = None) -> list[StormCall]:
    """``n`` calls: about ``bad_share`` of them bad, the rest model switches and valid changes.

    ``start``: the estimator's parameters when the storm begins (Table C.2 by default).
    """
    if n < 0 or not 0.0 <= bad_share <= 1.0:
        raise ValueError(f'n = {n!r}, bad_share = {bad_share!r}: need n >= 0 and 0 <= bad_share <= 1')
    rng = random.Random(seed)
    now = dataclasses.asdict(start or FrictionParams())
    calls = []
    for _ in range(n):
        if rng.random() < bad_share:
            calls.append(_bad_call(rng, now))
            continue
        if rng.random() < 0.5:
            calls.append(StormCall('model', rng.choice(MODEL_NAMES)))
            continue
        side = rng.choice(('pos', 'neg'))
        kind = rng.choice((*VALID_SPANS, 'F_c', 'F_s'))
        if kind == 'F_c':  # a Coulomb level below the stiction level of the moment
            name, value = f'F_c_{side}', now[f'F_s_{side}'] * rng.uniform(0.4, 1.0)
        elif kind == 'F_s':  # a stiction level above the Coulomb level of the moment
            name, value = f'F_s_{side}', now[f'F_c_{side}'] * rng.uniform(1.0, 1.6)
        else:
            name, value = kind, rng.uniform(*VALID_SPANS[kind])
        now[name] = value
        calls.append(StormCall(name, value))
    return calls


def _bad_call(rng: random.Random, now: dict[str, float]) -> StormCall:
    kind = rng.choice(('unknown model', 'number for the model', 'string for a number', 'nan',
                       'negative', 'too large', 'stiction below Coulomb'))
    side = rng.choice(('pos', 'neg'))
    name = rng.choice(tuple(VALID_SPANS))
    value: Any = {'unknown model': 'lugre_turbo', 'number for the model': 3,
                  'string for a number': 'fast', 'nan': math.nan, 'negative': -1.0,
                  'too large': 1e99}.get(kind)
    if kind in ('unknown model', 'number for the model'):
        name = 'model'
    elif kind == 'stiction below Coulomb':
        name, value = f'F_s_{side}', now[f'F_c_{side}'] * 0.5
    return StormCall(name, value, kind)


def refusal_names_call(call: StormCall, reason: str) -> bool:
    """True when ``reason`` names the call's parameter and its value (as repr or str)."""
    return call.name in reason and (repr(call.value) in reason or str(call.value) in reason)


def envelope(sets: list[FrictionParams]) -> dict[str, tuple[float, float]]:
    """(smallest, largest) of each friction parameter over ``sets``."""
    rows = [dataclasses.asdict(p) for p in sets]
    return {k: (min(r[k] for r in rows), max(r[k] for r in rows)) for k in rows[0]}


def applied(params: FrictionParams, call: StormCall) -> FrictionParams:
    """``params`` after ``call`` if it is a valid friction parameter change, else ``params``."""
    return params.replace(**{call.name: call.value}) if not call.bad and call.name != 'model' else params


def _damping_decay(span: dict[str, tuple[float, float]], v: float) -> float:
    """Largest σ1(v)/σ1 = exp(-|v/v_d|^δ_d) (eq. 5.4) over the span's corners of v_d and δ_d."""
    return max(math.exp(-(v / v_d) ** d) for v_d in span['v_d'] for d in span['delta_d'])


def switch_bound_nm(model: str, span: dict[str, tuple[float, float]], *, velocity: float, z_in_nm: float,
                    position_error: float = 0.0, velocity_error: float = 0.0) -> float:
    """Largest |F| [Nm] the first estimate of ``model`` may take after a switch.

    ``span`` is :func:`envelope`'s over the parameter sets that may be in force. ``z_in_nm`` is
    the state handed over (the old model's z if it was dynamic, else its last estimate; clipped
    to the stiction levels either way). With ``F_s = max F_s±``, ``F_v = max F_v±``,
    ``g >= min F_c±`` (eq. 3.14) and σ1(v) of eq. 5.4 at its largest over the span:

    * none: 0; the static maps (Fig. 3.4-3.6): ``F_s + F_v |v|``;
    * Dahl (3.1.6): ``max(F_c,Dahl, |z|) + F_v,Dahl |v|``;
    * LuGre, continuous or Freidovich (eq. 3.12-3.17), ``F = z + σ1(v)(v - |v|/g z) + F_v v``:
      ``z_b + σ1(v) |v| (1 + z_b/g) + F_v |v|`` with ``z_b = max(F_s, |z|)``;
    * the observers add σ1(v) |K| to that, K of eq. 5.2 / 5.3 from the tracking errors (with σ1
      itself in K's scale, as the kernel has it);
    * forward-Euler LuGre: ``2 F_s``, where it holds its estimate;
    * lugre_adaptive: LuGre's bound with g down to adapt_min_factor × min F_c± (its forces may
      have been adapted down to that; the handed-over z is clipped to the nominal F_s).

    The position terms (pos_*, bump_*, ripple_*, drag) are taken as off: a storm leaves them.
    """
    hi = {k: v[1] for k, v in span.items()}
    v = abs(velocity)
    F_s, F_v = max(hi['F_s_pos'], hi['F_s_neg']), max(hi['F_v_pos'], hi['F_v_neg'])
    g = max(min(span['F_c_pos'][0], span['F_c_neg'][0]), 1e-12)
    if model == 'none':
        return 0.0
    if model not in DYNAMIC_MODELS:
        return F_s + F_v * v
    if model == 'dahl':
        return max(hi['dahl_F_c'], abs(z_in_nm)) + hi['dahl_F_v'] * v
    if model == 'lugre_euler':
        return 2.0 * F_s
    if model == 'lugre_adaptive':
        g *= span['adapt_min_factor'][0]
    z_b, sigma_1_v = max(F_s, abs(z_in_nm)), hi['sigma_1'] * _damping_decay(span, v)
    bound = z_b + sigma_1_v * v * (1.0 + z_b / g) + F_v * v
    gain = hi['sigma_0'] * (1.0 + hi['sigma_1'] * v / g)  # K's scale takes σ1 itself (eq. 5.2, 5.3)
    if model == 'lugre_observer_shiriaev':
        bound += sigma_1_v * gain / span['rho_obs1'][0] * abs(position_error)
    elif model == 'lugre_observer_freidovich':
        bound += sigma_1_v * gain / span['rho_obs2'][0] * (abs(position_error)
                                                           + hi['rho2_obs2'] * abs(velocity_error))
    return bound


#: answers the judge allows an estimate to lag, where stamps are not clock times (an estimate
#: computed before the answer of a call went out may arrive after it: a topic and a service are
#: separate channels)
ANSWER_SLACK = 16


@dataclasses.dataclass
class StormJudge:
    """Judges a storm's answers and the estimates around its switches; lists what failed.

    Told each call as it goes out (``on_sent``) and each answer (``on_answer``), the judge knows
    which parameter sets may be in force for an estimate: from the set after some answered call
    to the set after the newest call sent. Which answered call:

    * with ``clock_stamps`` (real time: states are stamped with the system clock, and each answer
      comes with the system time it was received), the newest answered before the estimate's
      stamp: it was applied before that state existed. Arrival order says nothing here: a
      client that falls behind takes its 100 Hz answers long before its 2 kHz backlog of
      states and estimates (0.7 s behind: an estimate of F_s 0.019 Nm judged against sets of
      F_s 0.012 Nm);
    * else (lockstep: stamps are simulated time), :data:`ANSWER_SLACK` before the newest answered.
    """

    start: FrictionParams = dataclasses.field(default_factory=FrictionParams)
    clock_stamps: bool = False
    failures: list[str] = dataclasses.field(default_factory=list)
    answers: dict[str, int] = dataclasses.field(default_factory=lambda: {'accepted': 0, 'refused': 0})
    switches: int = 0
    unseen_switches: int = 0
    largest_share: float = 0.0  # the largest |F| / bound at a switch
    states_seen: int = 0
    estimates_seen: int = 0
    largest_theta: float = 0.0  # the largest |θ| [rad] of the states seen: did the loop hold
    _last: tuple[str, float, float, int] | None = None  # (model, torque, z, stamp) of the last estimate
    _states: dict[int, tuple[float, ...]] = dataclasses.field(default_factory=dict)
    _largest_errors: tuple[float, float] = (0.0, 0.0)  # of φ [rad] and φ̇ [rad/s] seen
    _sets: list[FrictionParams] = dataclasses.field(default_factory=list)  # after call i: [i + 1]
    _newest_answered: int = -1
    _answered_at: list[tuple[int, int]] = dataclasses.field(default_factory=list)  # (received, index)

    def __post_init__(self) -> None:
        self._sets.append(self.start)

    def on_sent(self, call: StormCall) -> None:
        """``call`` goes out: the set after it may be in force from now on."""
        self._sets.append(applied(self._sets[-1], call))

    def in_force(self, stamp_ns: int) -> list[FrictionParams]:
        """The parameter sets that may be in force for an estimate stamped ``stamp_ns``."""
        if not self.clock_stamps:
            return self._sets[max(0, self._newest_answered + 1 - ANSWER_SLACK):]
        before = bisect.bisect_right(self._answered_at, (stamp_ns, math.inf))
        return self._sets[max((i for _, i in self._answered_at[:before]), default=-1) + 1:]

    def on_answer(self, index: int, call: StormCall, ok: bool, reason: str,
                  received_ns: int | None = None) -> None:
        """The estimator's verdict on ``call``, the ``index``-th sent (from 0), received at ``received_ns``.

        ``received_ns``: the system time [ns] it was received, needed with ``clock_stamps``.
        """
        if self.clock_stamps:
            if received_ns is None:
                raise ValueError(f'{call.name} = {call.value!r}: clock_stamps needs received_ns')
            self._answered_at.append((int(received_ns), index))
        self._newest_answered = max(self._newest_answered, index)
        self.answers['accepted' if ok else 'refused'] += 1
        if call.bad and ok:
            self.failures.append(f'{call.name} = {call.value!r} ({call.bad}) was accepted')
        elif call.bad and not refusal_names_call(call, reason):
            self.failures.append(f'{call.name} = {call.value!r} ({call.bad}) refused with a reason '
                                 f'that does not name it: {reason!r}')
        elif not call.bad and not ok:
            self.failures.append(f'{call.name} = {call.value!r} (valid) was refused: {reason!r}')

    def on_state(self, ns: int, x: tuple[float, ...]) -> None:
        """A measured state (the tracking error of the observers is φ, φ̇: no reference runs)."""
        self._states[ns] = x
        self._largest_errors = (max(self._largest_errors[0], abs(x[0])),
                                max(self._largest_errors[1], abs(x[1])))
        self.states_seen += 1
        self.largest_theta = max(self.largest_theta, abs(x[2]))
        if len(self._states) > 256:
            for old in sorted(self._states)[:128]:
                del self._states[old]

    def on_estimate(self, ns: int, model: str, torque: float, z: float, velocity: float) -> None:
        """A friction estimate; the first of a new model is held to :func:`switch_bound_nm`.

        Only where no state seen here lies between this one and the one before: a switch whose
        first estimate (or the last of the old model) did not reach the judge is counted in
        ``unseen_switches``, not judged (an observer's z moves on from the handover at rest).
        """
        self.estimates_seen += 1
        last, self._last = self._last, (model, torque, z, ns)
        if last is None or last[0] == model:
            return
        old_model, old_torque, old_z, old_ns = last
        # a state seen between the two whose estimate did not come here: the switch is not seen
        # whole (states may also arrive after their estimates: those cannot be told)
        if any(old_ns < k < ns for k in self._states):
            self.unseen_switches += 1
            return
        self.switches += 1
        span = envelope(self.in_force(ns))
        F_s = max(span['F_s_pos'][1], span['F_s_neg'][1])
        z_in = min(abs(old_z if old_model in DYNAMIC_MODELS else old_torque), F_s)  # the handover's clip
        # the tracking error of that stamp; the largest seen if its state did not come here
        errors = self._states[ns][:2] if ns in self._states else self._largest_errors
        bound = switch_bound_nm(model, span, velocity=velocity, z_in_nm=z_in,
                                position_error=errors[0], velocity_error=errors[1])
        self.largest_share = max(self.largest_share, abs(torque) / bound if bound else
                                 (0.0 if torque == 0.0 else math.inf))
        if not (math.isfinite(torque) and abs(torque) <= bound * (1 + 1e-9)):
            self.failures.append(f'{old_model} -> {model} at {ns * 1e-9:.3f} s: estimate {torque:.6g} Nm '
                                 f'outside ±{bound:.6g} Nm')
