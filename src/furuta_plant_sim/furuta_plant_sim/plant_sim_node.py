"""plant_sim node: the simulated pendulum (FurutaPlant, as in the fast runner) on the graph.

With ``pendulum:=detached`` it is the arm alone (ArmPlant, chapter 4's identification setup).

Subscribes /furuta/arm_torque; clamps it to ±u_max/k_u and holds it over the period (a command
older than ``watchdog_periods`` periods is replaced by zero); publishes /furuta/measured_state and
/furuta/applied_torque. Clock modes:

* ``realtime``: a timer at ``rate_hz`` (default 1 kHz) applies the latest command, advances the
  plant one period and publishes the new state; until the first command it republishes the
  initial state (the pendulum does not fall while the graph discovers itself). A period whose
  command had not come by the next tick is missed; latency and tick interval are measured. A
  command older than ``watchdog_periods`` is zeroed (an error on /furuta/status); a missed share
  over the last 5 s above ``missed_share_tolerance`` is a warning naming the remedies.
* ``lockstep``: publishes /clock and advances one period only once the command carrying the
  current state's stamp has arrived; the other nodes run with use_sim_time.

``~/reset`` (std_srvs/Trigger) puts the plant back to ``initial_state``, to restart a loop
whose pendulum fell. The plant, the held command and the accounting are
:class:`~furuta_plant_sim.graph_plant.GraphPlant`'s. Statistics (missed periods, latency
p50/p99, tick interval p1/p99, steps per second) go to /furuta/status.
"""

from __future__ import annotations

import time

from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

from furuta_ros_support import cdr
from furuta_ros_support.ros_plumbing import (
    CONTRACT_QOS,
    REALTIME_PRIORITY,
    NodeClock,
    ParameterSnapshot,
    ParamSpec,
    StatePublisher,
    StatusPublisher,
    TorquePublisher,
    spin,
    status_text,
    subscribe_raw,
)

from .graph_plant import GraphPlant, build_settings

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
    ParamSpec('missed_share_tolerance', 0.10, 'real time: the share of missed periods over the last '
              '5 s above which the status warns (and the log, once) that the loop does not keep its '
              'rate', 0.001, 1.0, read_only=True),
    ParamSpec('pendulum', 'attached', 'attached: the Furuta pendulum; detached: the arm alone '
              '(identification, section 4.1), θ reported as 0', choices=('attached', 'detached')),
    REALTIME_PRIORITY,
]


class PlantSimNode(Node):
    """Thin adapter over GraphPlant: commands in, states, applied torques and /clock out."""

    def __init__(self, **node_options: object) -> None:
        super().__init__('plant_sim', **node_options)
        self.settings = ParameterSnapshot(self, SPECS, build_settings)
        s = self.settings.current
        self.core = GraphPlant(s)
        self.plant = self.core.plant
        self.lockstep = self.core.lockstep
        self._clock_ns = NodeClock(self).now_ns  # a read per period
        self._state_pub = StatePublisher(self, '/furuta/measured_state')
        self._applied_pub = TorquePublisher(self, '/furuta/applied_torque')
        self._clock_pub = self.create_publisher(Clock, '/clock', 10) if self.lockstep else None
        self._status = StatusPublisher(self, 'plant_sim', 'furuta_sim')
        subscribe_raw(self, 'torque', '/furuta/arm_torque', self._on_command, CONTRACT_QOS)
        self.create_timer(1.0, self._publish_status)
        self.create_service(Trigger, '~/reset', self._on_reset)
        if self.lockstep:
            self.create_timer(0.2, self._republish_if_idle)  # the first states may be lost
        else:
            self.create_timer(self.core.period, self._tick)
            if s['realtime_priority'] == 0:
                self.get_logger().info('normal scheduling: under load some periods will be missed; '
                                       'realtime_priority:=50 on the loop nodes for a real-time run')
        self._publish_state()

    def _publish_state(self) -> None:
        if self.lockstep:
            self._clock_pub.publish(cdr.encode_clock(self.core.state_ns))  # raw: no message object
        x = self.core.measured_state(self.settings.current['quantization'])
        self._state_pub.publish(self.core.state_ns, x)

    def _republish_if_idle(self) -> None:
        """Lockstep start: resend the state until the graph (after discovery) answers it."""
        if self.core.periods == getattr(self, '_periods_seen', -1):
            self._publish_state()
        self._periods_seen = self.core.periods

    def _on_command(self, ns: int, torque: float) -> None:
        if self.core.on_command(ns, torque) and self.lockstep:
            self._advance()

    def _tick(self) -> None:
        self.core.tick()
        if not self.core.loop_closed:  # hold the initial state until the first command
            self.core.state_ns = self.core.stamp_ns(self._clock_ns())
            self._publish_state()
            return
        self._advance()

    def _advance(self) -> None:
        stopped = self.core.commands_stopped
        torque = self.core.applied_torque(self.settings.current['watchdog_periods'])
        applied_ns = self.core.state_ns  # the stamp of the state the torque acts on
        self.core.advance(torque, self._clock_ns())
        self._publish_state()  # first: the loop waits for it, a recorder for the torque
        self._applied_pub.publish(applied_ns, torque)
        if self.core.commands_stopped and not stopped:
            # at once, not at the next 1 Hz status; after the state, whose period it counts
            self._publish_status()

    def _publish_status(self) -> None:
        values = {**self.core.statistics(), 'theta': self.plant.state[2]}
        warnings, first = self.core.missed_share_warnings(time.monotonic())
        if first:
            self.get_logger().warning(warnings[0])
        self._status.publish(self.core.faults(), {k: status_text(v) for k, v in values.items()},
                             ok_message='running', warnings=warnings)

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        x0 = tuple(self.settings.current['initial_state'])
        self.core.reset(x0)
        self.core.state_ns = self.core.stamp_ns(self._clock_ns())  # lockstep: simulated time runs on
        self._publish_state()
        response.success, response.message = True, f'reset to (φ, φ̇, θ, θ̇) = {x0}; the loop is open'
        return response


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run furuta_plant_sim plant_sim``."""
    spin(PlantSimNode, args)
