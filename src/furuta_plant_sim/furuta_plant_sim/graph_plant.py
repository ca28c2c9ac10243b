"""The simulated plant as the node graph steps it, without rclpy: one period per command.

:class:`GraphPlant` holds the plant (the Furuta pendulum, or the arm alone with the pendulum
detached), the command it was last given and the period's accounting:

* a command is held over the period, clamped to ±u_max/k_u; one older than
  ``watchdog_periods`` periods, or not finite, is replaced by zero (counted, and reported as a
  fault while it lasts);
* :meth:`GraphPlant.reset` puts the plant back to its initial state (simulation only); a command
  answering a state from before it (one in flight at the reset) is ignored as stale;
* the drive's effects (``effects.actuator_delay`` [periods], ``actuator_lag``,
  ``motor_gain_error``, ``drive_dead_band_nm``) act on the held command, as the fast runner's;
  the torque reported as applied is the command the drive was given, which is all a bridge knows;
* the state it reports is quantised as the fast runner's (``quantization`` [rad]);
* per stamp it measures the state→command latency, the tick interval and the missed periods.

The plant_sim node turns these into messages and timers.
"""

from __future__ import annotations

import collections
import math
import pathlib
import time

from furuta_friction.config import read_yaml_section
from furuta_friction.params import FrictionParams

from . import kernels
from .arm import ArmEffects, ArmPlant
from .arm import load_kernels as load_arm_kernels
from .model import FurutaParams
from .plant import FurutaPlant, PlantEffects
from .plant import load_kernels as load_plant_kernels
from .timing import LatencyHistogram, MissedShareWatch


def build_settings(v: dict) -> dict:
    """Validate the parameter values ``v`` and load the plant's YAML (the snapshot)."""
    path = v['params_file']
    sections = {k: read_yaml_section(pathlib.Path(path), k) if path else {}
                for k in ('plant', 'plant_friction', 'effects', 'arm_effects')}
    if len(v['initial_state']) != 4:
        raise ValueError(f"initial_state = {list(v['initial_state'])!r}: needs 4 entries")
    return {**v, 'plant': FurutaParams.from_mapping(sections['plant']),
            'friction': FrictionParams.from_mapping(sections['plant_friction']),
            'effects': PlantEffects.from_mapping(sections['effects']),
            'arm_effects': ArmEffects(**sections['arm_effects'])}


class GraphPlant:
    """The plant of snapshot ``s`` (see :func:`build_settings`), advanced one period a command."""

    def __init__(self, s: dict) -> None:
        self.period = 1.0 / s['rate_hz']
        # each loads its numba kernel here (0.3 s on the first call in a process), not on the
        # first period of the loop
        if s['pendulum'] == 'detached':
            load_arm_kernels()
            self.plant = ArmPlant(s['friction'], J_arm=s['plant'].J, effects=s['arm_effects'],
                                  x0=tuple(s['initial_state'][:2]))
        else:
            load_plant_kernels()
            self.plant = FurutaPlant(s['plant'], s['friction'], s['effects'],
                                     x0=tuple(s['initial_state']))
        self.limit = s['plant'].torque_limit
        e = s['effects']
        self._delay_line = collections.deque([0.0] * (e.actuator_delay + 1), maxlen=e.actuator_delay + 1)
        self._lag_alpha = math.exp(-self.period / e.actuator_lag) if e.actuator_lag > 0 else 0.0
        self._lagged = 0.0
        self._drive_gain = 1.0 + e.motor_gain_error
        self._dead_band = e.drive_dead_band_nm
        self.lockstep = s['clock_mode'] == 'lockstep'
        self.command = (0.0, -1)      # (torque, stamp of the state it answers)
        self.command_age = 0
        self.state_ns = 0
        self._sent: dict[int, float] = {}
        self.latencies = LatencyHistogram()
        self.tick_intervals = LatencyHistogram()
        self._last_tick: float | None = None
        self.periods = self.missed = self.stale_commands = self.zeroed_periods = self.resets = 0
        self._watchdog_periods: int | None = None
        self._reset_ns = -1  # stamp of the last state before the last reset
        self._started = time.monotonic()
        # lockstep never misses a period: nothing to watch there
        self._rate_hz = s['rate_hz']
        self._missed_watch = None if self.lockstep else MissedShareWatch(s['missed_share_tolerance'])

    def missed_share_warnings(self, now_s: float) -> tuple[list[str], bool]:
        """The warning while the missed share of the last seconds exceeds the tolerance.

        Real time only; the flag is True the first time there is one (the log says it once).
        """
        if self._missed_watch is None:
            return [], False
        return self._missed_watch.check(now_s, self.periods, self.missed, self._rate_hz)

    @property
    def loop_closed(self) -> bool:
        """True once a first command has arrived."""
        return self.command[1] >= 0

    def measured_state(self, quantization_rad: float) -> list[float]:
        """(φ, φ̇, θ, θ̇) with both angles quantised as the fast runner's; marks the send time."""
        x = self.plant.state
        x[0], x[2] = kernels.quantize(x[0], quantization_rad), kernels.quantize(x[2], quantization_rad)
        self._sent[self.state_ns] = time.perf_counter()
        return x

    def on_command(self, ns: int, torque_nm: float) -> bool:
        """Take a command answering stamp ``ns``; True if it answers the current state."""
        sent = self._sent.pop(ns, None)
        if sent is not None:
            self.latencies.record(time.perf_counter() - sent)
        # answers a state older than the held command's, or one from before a reset: stale
        if ns < self.command[1] or ns <= self._reset_ns:
            self.stale_commands += 1
            return False
        self.command = (torque_nm, ns)
        self.command_age = 0
        return ns == self.state_ns

    def tick(self) -> None:
        """A real-time tick: the tick interval, and whether the command came in time."""
        now = time.perf_counter()
        if self._last_tick is not None:
            self.tick_intervals.record(now - self._last_tick)
        self._last_tick = now
        if self.loop_closed:
            self.periods += 1
            if self.command[1] != self.state_ns:
                self.missed += 1

    def applied_torque(self, watchdog_periods: int) -> float:
        """The torque of this period [Nm]: the held command, zeroed when stale or not finite."""
        torque, _ = self.command
        self.command_age += 1
        self._watchdog_periods = watchdog_periods
        if self.commands_stopped:
            self.zeroed_periods += 1
        if self.commands_stopped or not math.isfinite(torque):
            torque = 0.0  # commands stopped (or are garbage): the plant sees no torque
        return max(-self.limit, min(self.limit, torque))

    @property
    def commands_stopped(self) -> bool:
        """True while the loop has run and no command came for more than ``watchdog_periods``."""
        return (self.loop_closed and self._watchdog_periods is not None
                and self.command_age > self._watchdog_periods)

    def faults(self) -> list[str]:
        """What /furuta/status reports as an error now."""
        return [f'no command for {self.command_age} periods (watchdog {self._watchdog_periods}): '
                'torque zero'] if self.commands_stopped else []

    def reset(self, initial_state: tuple[float, ...]) -> None:
        """Back to ``initial_state`` (simulation only), the drive at rest, no command held.

        The loop is open again until the next command answering a state stamped after
        :attr:`state_ns` now (the node stamps the reset state anew): in real time the plant
        holds the state and republishes it, as at start. Simulated time runs on (a lockstep clock never
        goes back); the accounting is kept.
        """
        self.plant.reset_state(tuple(initial_state))
        # lockstep: the reset state keeps the stamp (simulated time), so nothing tells them apart
        self._reset_ns = -1 if self.lockstep else self.state_ns
        self._delay_line.extend([0.0] * self._delay_line.maxlen)
        self._lagged = 0.0
        self.command, self.command_age = (0.0, -1), 0
        self.resets += 1

    def stamp_ns(self, clock_ns: int) -> int:
        """The stamp of the state now: simulated time in lockstep, else the node clock ``clock_ns``."""
        return round(self.plant.t * 1e9) if self.lockstep else clock_ns

    def advance(self, torque_nm: float, clock_ns: int) -> None:
        """One period under ``torque_nm`` through the drive; the new state is stamped per :meth:`stamp_ns`."""
        self._delay_line.appendleft(torque_nm)
        self._lagged = self._lag_alpha * self._lagged + (1.0 - self._lag_alpha) * self._delay_line[-1]
        self.plant.advance(kernels.dead_band(self._drive_gain * self._lagged, self._dead_band),
                           self.period)
        if self.lockstep:
            self.periods += 1
        if len(self._sent) > 64:  # unanswered stamps: keep the table small
            self._sent = {k: v for k, v in self._sent.items() if k >= self.state_ns}
        self.state_ns = self.stamp_ns(clock_ns)

    def statistics(self) -> dict[str, float]:
        """Missed-period share, latency percentiles [ms], steps per second."""
        elapsed = time.monotonic() - self._started
        return {'periods': self.periods, 'missed': self.missed, 'stale_commands': self.stale_commands,
                'zeroed_periods': self.zeroed_periods, 'resets': self.resets,
                'missed_percent': 100.0 * self.missed / max(1, self.periods),
                'latency_p50_ms': 1e3 * self.latencies.percentile(50),
                'latency_p99_ms': 1e3 * self.latencies.percentile(99),
                'tick_interval_p1_ms': 1e3 * self.tick_intervals.percentile(1),
                'tick_interval_p99_ms': 1e3 * self.tick_intervals.percentile(99),
                'steps_per_second': self.periods / elapsed if elapsed > 0 else 0.0}
