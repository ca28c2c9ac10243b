"""controller node: LQ (or swing-up with switch) plus the friction estimate -> /furuta/arm_torque.

Per sample (:class:`~furuta_controller.control_loop.StampedControlLoop`) it waits for the state it
feeds back (measured, or the observer's per ``observed``), the estimate of that stamp with
``use_friction`` (``friction_sync: latest``: the newest), its reference with ``reference_sync:
same_stamp``, until the next state comes (then that one: ``late_samples``); then ``M =
controller(x - x_ref) + F_F`` (section 3.1.3), low-pass (``filter_hz``), drive correction
(``drive_gain``, ``drive_lag_s``, ``drive_dead_band_nm``), clamp to ±u_max/k_u, published with the
state's stamp. A NaN or infinite input, or an input waited for (measured state, observer's if
fed back, estimate with same_stamp) silent for ``stale_periods`` periods or never received once
its publisher matched, latches a fault naming it (:class:`~furuta_controller.safety.InputWatchdog`):
zero output until ``~/clear_fault``; ``~/emergency_stop`` latches a stop alike. /furuta/status at
10 Hz: ``phase``, ``references_received``. Parameters: :mod:`furuta_controller.ros_parameters`.
"""

from __future__ import annotations

from rclpy.node import Node
from std_srvs.srv import Trigger

from furuta_ros_support.ros_plumbing import (
    CONTRACT_QOS,
    NodeClock,
    ParameterSnapshot,
    StatusPublisher,
    TorquePublisher,
    spin,
    subscribe_raw,
)

from .control_loop import StampedControlLoop, build_settings, load_kernels
from .ros_parameters import SPECS
from .safety import InputWatchdog, latch_stale

#: states before the staleness watchdog arms; its timer's interval [s] (one at the loop rate competes)
ARM_AFTER_STATES, WATCHDOG_S = 100, 0.01
FRICTION_TOPIC = '/furuta/friction_estimate'  # watched when the law waits for it (same_stamp)
ESTIMATED_TOPIC = '/furuta/estimated_state'  # watched when subscribed (some state observed)


class ControllerNode(Node):
    """Thin adapter over StampedControlLoop (the law, the filter, the fault latch) and the watchdog."""

    def __init__(self) -> None:
        super().__init__('controller')
        self.settings = ParameterSnapshot(self, SPECS, build_settings)
        self.loop = StampedControlLoop()
        self.latch = self.loop.latch
        load_kernels()  # numba's first call (0.45 s) before the first state, not on it
        self._inputs = InputWatchdog(WATCHDOG_S, ARM_AFTER_STATES)  # each named when it stops
        self._pub = TorquePublisher(self, '/furuta/arm_torque')
        self._status = StatusPublisher(self, 'controller', 'furuta')
        self._clock_ns = NodeClock(self).now_ns  # a read per state and per estimate
        subscribe_raw(self, 'state', '/furuta/measured_state',
                      lambda ns, x: self._on_state(ns, x, 'measured'), CONTRACT_QOS)
        self._estimated = (ESTIMATED_TOPIC,) if any(self.settings.current.observed) else ()
        for topic in self._estimated:  # only when some state is fed back from it (saves a message)
            subscribe_raw(self, 'state', topic, lambda t, x: self._on_state(t, x, 'estimated'), CONTRACT_QOS)
        subscribe_raw(self, 'friction', FRICTION_TOPIC, self._on_friction, CONTRACT_QOS)
        subscribe_raw(self, 'state', '/furuta/reference', self._on_reference, CONTRACT_QOS)
        self.create_service(Trigger, '~/clear_fault', self._on_clear)
        self.create_service(Trigger, '~/emergency_stop', self._on_stop)
        self.create_timer(WATCHDOG_S, self._watchdog)
        self.create_timer(0.1, self._publish_status)

    def _on_reference(self, ns: int, x: tuple[float, float, float, float]) -> None:
        self._publish(self.loop.on_reference(self.settings.current, ns, x))

    def _on_state(self, ns: int, x: tuple[float, float, float, float], key: str) -> None:
        s, now, name = self.settings.current, self._clock_ns(), f'/furuta/{key}_state'
        self._inputs.seen(name, now)  # fresh, whether or not a command follows
        if key == 'measured':  # every period: an input stopping beside it is named at once
            self._latch_stale(self._inputs.missing_beside(name, now, s.sample_time, s.stale_periods), now)
        self._publish((ns, self.loop.on_state(s, ns, x, key)))

    def _on_friction(self, ns: int, model: str, torque: float, z: float, velocity: float) -> None:
        self._inputs.seen(FRICTION_TOPIC, self._clock_ns())
        self._publish((ns, self.loop.on_friction(self.settings.current, ns, torque)))

    def _publish(self, sample: tuple[int, float | None] | None) -> None:
        if sample is not None and sample[1] is not None:
            self._pub.publish(*sample)

    def _latch_stale(self, names: list[str], now: int) -> None:
        s = self.settings.current
        ignored = () if s.awaits_friction else (FRICTION_TOPIC,)
        for reason in latch_stale(self.latch, self._inputs, names, now, s.stale_periods, ignored):
            self.get_logger().error(f'fault latched, torque zero until ~/clear_fault: {reason}')
            self._pub.publish(now, 0.0)

    def _watchdog(self) -> None:
        s, now = self.settings.current, self._clock_ns()
        awaited = (*self._estimated, *((FRICTION_TOPIC,) if s.awaits_friction else ()))
        matched = [name for name in self._inputs.pending(awaited) if self.count_publishers(name)]
        self._latch_stale(self._inputs.missing(now, s.sample_time, s.stale_periods, awaited, matched), now)
        if self.latch.active:
            self._pub.publish(now, 0.0)
        self._publish(self.loop.poll(s))  # a sample whose references stopped coming

    def _on_clear(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        cleared = self.latch.clear()
        self._inputs.disarm()
        response.success, response.message = True, 'cleared: ' + (', '.join(cleared) or 'nothing')
        return response

    def _on_stop(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.latch.stop()
        self._pub.publish(self._clock_ns(), 0.0)
        response.success, response.message = True, 'emergency stop latched; torque zero'
        return response

    def _publish_status(self) -> None:
        loop, dog = self.loop, self._inputs
        self._status.publish(self.latch.listed, {
            'fault_latched': str(self.latch.active).lower(), 'phase': loop.phase, 'own_stalls':
            str(dog.check.own_stalls), 'late_samples': str(loop.late_samples), 'references_received':
            str(loop.references_received),
            'longest_state_gap_ms': f'{dog.longest_gap_ns.get("/furuta/measured_state", 0) * 1e-6:.1f}'})


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run furuta_controller controller``."""
    spin(ControllerNode, args)
