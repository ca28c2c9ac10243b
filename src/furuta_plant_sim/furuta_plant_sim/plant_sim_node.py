"""plant_sim node: the simulated pendulum (FurutaPlant, as in the fast runner) on the graph.

With ``pendulum:=detached`` it is the arm alone (ArmPlant, chapter 4's identification setup).

Subscribes /furuta/arm_torque; clamps it to ±u_max/k_u and holds it over the period (a command
older than ``watchdog_periods`` periods is replaced by zero); publishes /furuta/measured_state and
/furuta/applied_torque. Clock modes:

* ``realtime``: a timer at ``rate_hz`` (default 1 kHz) sets the graph rate; each tick applies the
  latest command, advances the plant by one period (sub-stepped inside) and publishes the new
  state stamped with the node clock. Until the first command arrives the plant holds its initial
  state and republishes it, so the pendulum does not fall while the graph discovers itself. A
  period whose command had not arrived by the next tick is counted missed; the state->command
  latency is measured per stamp, and the tick interval (the timer's own jitter: a late tick
  followed by an early one misses even a prompt command) is recorded too.
* ``lockstep``: publishes /clock and advances one period only once the command carrying the
  current state's stamp has arrived; the other nodes run with use_sim_time.

Statistics (missed periods, latency p50/p99, tick interval p1/p99, steps per second) go to
/furuta/status.
"""

from __future__ import annotations

import pathlib
import time

import numpy as np
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from furuta_friction.config import read_yaml_section
from furuta_friction.params import FrictionParams
from furuta_friction.ros_support import (
    CONTRACT_QOS,
    REALTIME_PRIORITY,
    ParameterSnapshot,
    ParamSpec,
    StatePublisher,
    StatusPublisher,
    TorquePublisher,
    spin,
    subscribe_raw,
)

from . import kernels
from .arm import ArmEffects, ArmPlant
from .arm import load_kernels as load_arm_kernels
from .model import FurutaParams
from .plant import FurutaPlant, PlantEffects
from .plant import load_kernels as load_plant_kernels
from .timing import LatencyHistogram

SPECS = [
    ParamSpec('rate_hz', 1000.0, 'graph rate: control periods per second', 1.0, 20000.0),
    ParamSpec('clock_mode', 'realtime', 'realtime timer or lockstep over /clock',
              choices=('realtime', 'lockstep')),
    ParamSpec('initial_state', [0.0, 0.0, 0.1, 0.0], 'initial (φ, φ̇, θ, θ̇) [rad, rad/s]'),
    ParamSpec('params_file', '', 'YAML with plant:, plant_friction:, effects: sections '
              '(empty: Table C.2, no effects)'),
    ParamSpec('watchdog_periods', 50, 'periods a command is held before the plant zeroes it',
              1, 100000),
    ParamSpec('quantization', 0.0, 'angle resolution of φ and θ [rad], 0 = off', 0.0, 1.0),
    ParamSpec('pendulum', 'attached', 'attached: the Furuta pendulum; detached: the arm alone '
              '(identification, section 4.1), θ reported as 0', choices=('attached', 'detached')),
    REALTIME_PRIORITY,
]


def build_settings(v: dict) -> dict:
    """Validate and load the plant (the snapshot; a change restarts the simulation)."""
    path = v['params_file']
    sections = {k: read_yaml_section(pathlib.Path(path), k) if path else {}
                for k in ('plant', 'plant_friction', 'effects', 'arm_effects')}
    if len(v['initial_state']) != 4:
        raise ValueError(f"initial_state = {list(v['initial_state'])!r}: needs 4 entries")
    return {**v, 'plant': FurutaParams.from_mapping(sections['plant']),
            'friction': FrictionParams.from_mapping(sections['plant_friction']),
            'effects': PlantEffects.from_mapping(sections['effects']),
            'arm_effects': ArmEffects(**sections['arm_effects'])}


class PlantSimNode(Node):
    """Thin adapter over FurutaPlant."""

    def __init__(self) -> None:
        super().__init__('plant_sim')
        self.settings = ParameterSnapshot(self, SPECS, build_settings)
        s = self.settings.current
        self.period = 1.0 / s['rate_hz']
        # each loads its numba kernel at start (0.3 s on the first call in a process), not on the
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
        self.lockstep = s['clock_mode'] == 'lockstep'
        self._command = (0.0, -1)      # (torque, stamp of the state it answers)
        self._command_age = 0
        self._state_ns = 0
        self._sent: dict[int, float] = {}
        self.latencies = LatencyHistogram()
        self.tick_intervals = LatencyHistogram()
        self._last_tick: float | None = None
        self.periods = self.missed = 0
        self._started = time.monotonic()
        self._state_pub = StatePublisher(self, '/furuta/measured_state')
        self._applied_pub = TorquePublisher(self, '/furuta/applied_torque')
        self._clock_pub = self.create_publisher(Clock, '/clock', 10) if self.lockstep else None
        self._status = StatusPublisher(self, 'plant_sim', 'furuta_sim')
        subscribe_raw(self, 'torque', '/furuta/arm_torque', self._on_command, CONTRACT_QOS)
        self.create_timer(1.0, self._publish_status)
        if self.lockstep:
            self.create_timer(0.2, self._republish_if_idle)  # the first states may be lost
        else:
            self.create_timer(self.period, self._tick)
            if s['realtime_priority'] == 0:
                self.get_logger().info('normal scheduling: under load some periods will be missed; '
                                       'realtime_priority:=50 on the loop nodes for a real-time run')
        self._publish_state()

    def _now_ns(self) -> int:
        return round(self.plant.t * 1e9) if self.lockstep else self.get_clock().now().nanoseconds

    def _publish_state(self) -> None:
        if self.lockstep:
            clock = Clock()
            clock.clock.sec, clock.clock.nanosec = divmod(self._state_ns, 1_000_000_000)
            self._clock_pub.publish(clock)
        x = self.plant.state
        q = self.settings.current['quantization']
        x[0], x[2] = kernels.quantize(x[0], q), kernels.quantize(x[2], q)  # as the fast runner
        self._sent[self._state_ns] = time.perf_counter()
        self._state_pub.publish(self._state_ns, x)

    def _republish_if_idle(self) -> None:
        """Lockstep start: resend the state until the graph (after discovery) answers it."""
        if self.periods == getattr(self, '_periods_seen', -1):
            self._publish_state()
        self._periods_seen = self.periods

    def _on_command(self, ns: int, torque: float) -> None:
        sent = self._sent.pop(ns, None)
        if sent is not None:
            self.latencies.record(time.perf_counter() - sent)
        self._command = (torque, ns)
        self._command_age = 0
        if self.lockstep and ns == self._state_ns:
            self._advance()

    def _tick(self) -> None:
        now = time.perf_counter()
        if self._last_tick is not None:
            self.tick_intervals.record(now - self._last_tick)
        self._last_tick = now
        if self._command[1] < 0:  # loop not closed yet: hold the initial state
            self._state_ns = self._now_ns()
            self._publish_state()
            return
        self.periods += 1
        if self._command[1] != self._state_ns:
            self.missed += 1
        self._advance()

    def _advance(self) -> None:
        torque, _ = self._command
        self._command_age += 1
        if self._command_age > self.settings.current['watchdog_periods'] or not np.isfinite(torque):
            torque = 0.0  # commands stopped (or are garbage): the plant sees no torque
        torque = max(-self.limit, min(self.limit, torque))
        self._applied_pub.publish(self._state_ns, torque)
        self.plant.advance(torque, self.period)
        if self.lockstep:
            self.periods += 1
        if len(self._sent) > 64:  # unanswered stamps: keep the table small
            self._sent = {k: v for k, v in self._sent.items() if k >= self._state_ns}
        self._state_ns = self._now_ns()
        self._publish_state()

    def statistics(self) -> dict[str, float]:
        """Missed-period share, latency percentiles [ms], steps per second."""
        elapsed = time.monotonic() - self._started
        return {'periods': self.periods, 'missed': self.missed,
                'missed_percent': 100.0 * self.missed / max(1, self.periods),
                'latency_p50_ms': 1e3 * self.latencies.percentile(50),
                'latency_p99_ms': 1e3 * self.latencies.percentile(99),
                'tick_interval_p1_ms': 1e3 * self.tick_intervals.percentile(1),
                'tick_interval_p99_ms': 1e3 * self.tick_intervals.percentile(99),
                'steps_per_second': self.periods / elapsed if elapsed > 0 else 0.0}

    def _publish_status(self) -> None:
        values = {**self.statistics(), 'theta': self.plant.state[2]}
        self._status.publish([], {k: f'{v:.6g}' for k, v in values.items()}, ok_message='running')


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run furuta_plant_sim plant_sim``."""
    spin(PlantSimNode, args)
