"""Node plumbing shared by the furuta_ws nodes (rclpy side; the cores never import this).

* :class:`ParamSpec` and :class:`ParameterSnapshot`: every parameter declared once with a
  description and a range (ParameterDescriptor); the on-set callback ignores names it does not
  own, validates the whole candidate set with the core's own constructor and, only if that
  succeeds, swaps one immutable snapshot that the loop reads once per tick
  (generate_parameter_library's pattern). A refusal names the parameter and keeps the old value.
* message conversions and publishers for the topic contract and /furuta/status;
* :func:`spin`: the EventsExecutor driven by ``spin_once`` (its ``spin()`` is broken in the
  Jazzy wheels, docs/ros2_from_pip.md), with the shutdown handling of ros2/examples.
"""

from __future__ import annotations

import signal
import time
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import (
    Parameter,
    ParameterType,
    ParameterValue,
    SetParametersResult,
)
from rcl_interfaces.srv import SetParameters
from rclpy.clock import ClockChange, JumpThreshold, TimeJump
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from furuta_interfaces.msg import CycleMarker, FrictionEstimate, FurutaState

from . import cdr, realtime
from .parameter_spec import ParamSpec

#: readers: reliable, depth 10: what the measured rates of the notes were taken with
CONTRACT_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
#: writers: depth 3000 (3 s at 1 kHz), so a recorder falling behind for a while loses nothing (a
#: reliable KEEP_LAST writer drops what a slow reader has not acknowledged once its history is
#: full; depth 100 lost 80 consecutive periods of every topic to a recorder stalled on a loaded
#: 2-core machine, and the soak's recorder, on a machine short of CPU, received states up to
#: 1.4 s after their stamps); the loop's readers keep their own short queues
PUBLISHER_QOS = QoSProfile(depth=3000, reliability=ReliabilityPolicy.RELIABLE)
#: readers for which every state is one integration step (friction estimator, observer): 1 s at
#: 1 kHz, so a stall (a busy machine, a new process starting beside it) is caught up in order
#: instead of skipping samples; depth 10 lost 30 and 255 states of a played bag on a CI machine
SAMPLE_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
#: the bench's /furuta/cycle markers: reliable and transient local, so a reader that matches
#: late still gets every marker. The writer sees a reader before the reader has matched the
#: writer, and a volatile START published in that gap is lost: its window is never scored
MARKER_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: the contract's topics published transient local (MARKER_QOS): the recorder and player use it
TRANSIENT_LOCAL_TOPICS = frozenset({'/furuta/cycle'})


class NodeClock:
    """The node clock's time [ns], read as cheaply as it can be.

    rclpy's ``Clock.now()`` builds a Time object per read: 3 µs in a loop, 18-21 µs a read in
    the running graph, where a loop node reads it once or twice a period
    (benchmarks/callback_cpu.py). The node clock is ROS time, which is the system clock
    (``time.time_ns``, CLOCK_REALTIME as rcutils reads it) unless ROS time is active
    (``use_sim_time``: the time of /clock). A jump callback on the clock, called when ROS time is
    activated or deactivated, keeps track of which, so only a node on /clock pays rclpy's read.
    """

    def __init__(self, node: Node) -> None:
        self._clock = node.get_clock()
        self._ros_time_active = self._clock.ros_time_is_active
        self._jump_handle = self._clock.create_jump_callback(  # kept: the callback lives with it
            JumpThreshold(min_forward=None, min_backward=None, on_clock_change=True),
            post_callback=self._on_jump)

    def _on_jump(self, jump: TimeJump) -> None:
        if jump.clock_change in (ClockChange.ROS_TIME_ACTIVATED, ClockChange.ROS_TIME_DEACTIVATED):
            self._ros_time_active = jump.clock_change == ClockChange.ROS_TIME_ACTIVATED

    def now_ns(self) -> int:
        """The node clock's now [ns]: what ``node.get_clock().now().nanoseconds`` gives."""
        return self._clock.now().nanoseconds if self._ros_time_active else time.time_ns()


class ParameterSnapshot:
    """Declare ``specs`` on ``node``; keep a validated, immutable snapshot built by ``build``.

    ``build(values: dict) -> snapshot`` is the core's constructor (it raises ValueError naming the
    parameter for anything the core refuses). The loop reads :attr:`current` once per tick.
    """

    def __init__(self, node: Node, specs: Sequence[ParamSpec],
                 build: Callable[[dict[str, Any]], Any]) -> None:
        self._specs = {s.name: s for s in specs}
        self._build = build
        for spec in specs:
            node.declare_parameter(spec.name, spec.default, spec.descriptor())
        self._values = {name: node.get_parameter(name).value for name in self._specs}
        for name, value in self._values.items():
            reason = self._specs[name].check(value)
            if reason:
                raise ValueError(reason)
        self.current = build(dict(self._values))
        node.add_on_set_parameters_callback(self._on_set)

    def _on_set(self, parameters: list) -> SetParametersResult:
        candidate = dict(self._values)
        for p in parameters:
            if p.name not in self._specs:
                continue  # not ours (use_sim_time and the like)
            reason = self._specs[p.name].check(p.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
            candidate[p.name] = p.value
        if candidate == self._values:
            return SetParametersResult(successful=True)
        try:
            snapshot = self._build(candidate)
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self._values, self.current = candidate, snapshot
        return SetParametersResult(successful=True)

    @property
    def values(self) -> dict[str, Any]:
        """The parameter values behind the current snapshot."""
        return dict(self._values)


def declare_read_only(node: Node, specs: Sequence[ParamSpec]) -> dict[str, Any]:
    """Declare every spec read-only (read at start, ``param set`` refused); returns the values."""
    values = {}
    for spec in specs:
        descriptor = spec.descriptor()
        descriptor.read_only = True
        values[spec.name] = node.declare_parameter(spec.name, spec.default, descriptor).value
    return values


def stamp_ns(header: Any) -> int:
    """Header stamp as integer nanoseconds."""
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def set_stamp(header: Any, ns: int) -> None:
    """Write integer nanoseconds into a header stamp."""
    header.stamp.sec, header.stamp.nanosec = divmod(int(ns), 1_000_000_000)


def state_message(ns: int, x: Sequence[float]) -> FurutaState:
    """FurutaState with stamp ``ns`` and state (φ, φ̇, θ, θ̇)."""
    msg = FurutaState(phi=float(x[0]), phi_dot=float(x[1]), theta=float(x[2]), theta_dot=float(x[3]))
    set_stamp(msg.header, ns)
    return msg


def state_vector(msg: FurutaState) -> tuple[float, float, float, float]:
    """(φ, φ̇, θ, θ̇) of a FurutaState."""
    return (msg.phi, msg.phi_dot, msg.theta, msg.theta_dot)


def torque_message(ns: int, torque: float) -> WrenchStamped:
    """WrenchStamped carrying a torque about the motor axis (wrench.torque.z) [Nm]."""
    msg = WrenchStamped()
    set_stamp(msg.header, ns)
    msg.wrench.torque.z = float(torque)
    return msg


def cycle_marker_message(ns: int, event: int, cycle: str, scheme: str, repeat: int,
                         duration_s: float) -> CycleMarker:
    """CycleMarker (START = 0, END = 1) of one evaluation window, stamped ``ns``."""
    msg = CycleMarker(event=event, cycle=cycle, scheme=scheme, repeat=repeat, duration_s=duration_s)
    set_stamp(msg.header, ns)
    return msg


def set_string_parameter(client: Any, name: str, value: str,
                         answered: Callable[[bool, str], None]) -> None:
    """Ask a node's ``set_parameters`` service (``client``) for ``name = value``, asynchronously.

    ``answered(ok, reason)`` runs with the service's verdict; no answer is a refusal.
    """
    request = SetParameters.Request(parameters=[Parameter(name=name, value=ParameterValue(
        type=ParameterType.PARAMETER_STRING, string_value=value))])

    def done(future: Any) -> None:
        result = future.result().results[0] if future.result() else None
        answered(bool(result and result.successful), result.reason if result else 'no answer')
    client.call_async(request).add_done_callback(done)


#: where a loop topic's display twin is: /furuta/X -> /furuta/display/X
DISPLAY_PREFIX = '/furuta/display'
#: one message of a loop topic per this much stamp time goes to its display twin (50 Hz)
DISPLAY_PERIOD_NS = 20_000_000
#: the display twins: best effort, the newest only; a viewer must not slow the loop's writer
DISPLAY_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)


def display_topic(topic: str) -> str:
    """The display twin of a loop topic (``/furuta/measured_state`` -> ``/furuta/display/measured_state``)."""
    return DISPLAY_PREFIX + topic.removeprefix('/furuta')


def display_due(ns: int, next_ns: int) -> int | None:
    """The next display deadline if the message stamped ``ns`` goes to the display twin, else None.

    Due at or after ``next_ns``, or when the stamps went back past the period of the last one
    shown (a plant restarted in lockstep); deadlines fall on whole periods of stamp time.
    """
    if ns >= next_ns or ns < next_ns - 2 * DISPLAY_PERIOD_NS:
        return (ns // DISPLAY_PERIOD_NS + 1) * DISPLAY_PERIOD_NS
    return None


class DisplayTwin:
    """The display twin of one topic: offered every message, publishes one per DISPLAY_PERIOD_NS.

    A display (joint_states, ``furuta view``) reads the twins at 50 Hz instead of the loop's 1 kHz
    topics: a reader of two 1 kHz topics took 8 % of a core in its process just receiving them,
    on a machine whose two cores the loop already fills. The twin costs its writer one
    comparison per message and one more publish per 20 ms of stamp time.
    """

    def __init__(self, node: Node, msg_type: type, topic: str) -> None:
        self._pub = node.create_publisher(msg_type, display_topic(topic), DISPLAY_QOS)
        self._next_ns = 0

    def offer(self, ns: int, payload: bytes) -> None:
        """Publish ``payload`` (stamped ``ns``) on the twin if its period is due."""
        if (due := display_due(ns, self._next_ns)) is not None:
            self._pub.publish(payload)
            self._next_ns = due


class RawPublisher:
    """Publishes CDR payloads on ``topic``, and to its :class:`DisplayTwin` after each."""

    def __init__(self, node: Node, msg_type: type, topic: str) -> None:
        self._pub = node.create_publisher(msg_type, topic, PUBLISHER_QOS)
        self._twin = DisplayTwin(node, msg_type, topic)

    def publish(self, ns: int, payload: bytes) -> None:
        """Publish ``payload`` stamped ``ns``; the loop's publish first, then the twin's."""
        self._pub.publish(payload)
        self._twin.offer(ns, payload)


class StatePublisher:
    """Publishes FurutaState from vectors, as CDR bytes (:mod:`furuta_ros_support.cdr`)."""

    def __init__(self, node: Node, topic: str) -> None:
        self._raw = RawPublisher(node, FurutaState, topic)

    def publish(self, ns: int, x: Sequence[float]) -> None:
        """Publish state x with stamp ns."""
        self._raw.publish(ns, cdr.encode_state(ns, x))


class TorquePublisher:
    """Publishes WrenchStamped torques (wrench.torque.z), as CDR bytes."""

    def __init__(self, node: Node, topic: str) -> None:
        self._raw = RawPublisher(node, WrenchStamped, topic)

    def publish(self, ns: int, torque: float) -> None:
        """Publish a torque [Nm] with stamp ns."""
        self._raw.publish(ns, cdr.encode_torque(ns, torque))


#: the loop's topics by message type: (rclpy class, decoder of its raw payload)
DECODERS: dict[str, tuple[type, Callable[[bytes], tuple]]] = {
    'state': (FurutaState, cdr.decode_state),
    'torque': (WrenchStamped, cdr.decode_torque),
    'friction': (FrictionEstimate, cdr.decode_friction),
}


def decode_or_warn(decode: Callable[[bytes], tuple], payload: bytes, topic: str,
                   logger: Any) -> tuple | None:
    """``decode(payload)``, or None after a warning naming the topic and the fault (throttled)."""
    try:
        return decode(payload)
    except cdr.WireError as exc:
        logger.warning(f'{topic}: {exc}; message dropped', throttle_duration_sec=5.0)
        return None


def subscribe_raw(node: Node, kind: str, topic: str, callback: Callable[..., None],
                  qos: QoSProfile) -> Any:
    """Subscribe ``topic`` raw and call ``callback(*decoded fields)`` per message.

    ``kind`` is a key of :data:`DECODERS`. A payload that does not decode is dropped with a
    warning naming the topic and the fault (throttled), and the loop goes on.
    """
    msg_type, decode = DECODERS[kind]
    logger = node.get_logger()

    def on_payload(payload: bytes) -> None:
        fields = decode_or_warn(decode, payload, topic, logger)
        if fields is not None:
            callback(*fields)

    return node.create_subscription(msg_type, topic, on_payload, qos, raw=True)


def status_text(value: float) -> str:
    """A /furuta/status value: counters exactly, measurements to 6 significant digits.

    Exact counters because readers difference them (the soak's periods over an hour at 1 kHz,
    3.6e6, would be rounded to tens by 6 digits).
    """
    return str(value) if isinstance(value, int) else f'{value:.6g}'


class StatusPublisher:
    """One node's DiagnosticStatus on /furuta/status (diagnostic_msgs), stamped now."""

    def __init__(self, node: Node, name: str, hardware_id: str) -> None:
        self._node = node
        self._pub = node.create_publisher(DiagnosticArray, '/furuta/status', 10)
        self.name, self.hardware_id = name, hardware_id

    def publish(self, faults: Sequence[str], values: dict[str, str], ok_message: str = 'ok',
                warnings: Sequence[str] = ()) -> None:
        """ERROR with the faults joined as the message, else WARN with the warnings, else OK.

        ``values`` go as key/value pairs.
        """
        level = (DiagnosticStatus.ERROR if faults else
                 DiagnosticStatus.WARN if warnings else DiagnosticStatus.OK)
        status = DiagnosticStatus(name=self.name, hardware_id=self.hardware_id, level=level,
                                  message='; '.join(faults or warnings) or ok_message)
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self._node.get_clock().now().to_msg()
        self._pub.publish(msg)


def subscribe_controller_status(node: Node, callback: Callable[[dict[str, str]], None]) -> None:
    """Call ``callback(values)`` with the key/value pairs of each controller status (10 Hz)."""
    def on_status(msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name == 'controller':
                callback({pair.key: pair.value for pair in status.values})
    node.create_subscription(DiagnosticArray, '/furuta/status', on_status, 10)


def subscribe_controller_phase(node: Node, callback: Callable[[str], None]) -> None:
    """Call ``callback(phase)`` with each ``phase`` the controller reports on /furuta/status (10 Hz)."""
    subscribe_controller_status(node, lambda values: 'phase' in values and callback(values['phase']))


#: declared by the loop nodes; :func:`spin` applies it before the executor starts its threads
REALTIME_PRIORITY = ParamSpec(
    'realtime_priority', 0, 'SCHED_FIFO priority of the node process, 1-99, for a real-time run '
    '(0: normal scheduling); read at start', 0, realtime.MAX_PRIORITY, read_only=True)


def apply_realtime_priority(node: Node) -> None:
    """Schedule the node's process as its ``realtime_priority`` says; log what the OS did.

    Not in lockstep (a node on ``use_sim_time``, or one whose ``lockstep`` attribute is true):
    there the loop runs as fast as it can, and at SCHED_FIFO it would take the whole machine
    from everything unprivileged beside it (a recorder, the test): measured, a lockstep graph at
    priority 50 left the benchmark's own monitor no time to read a status message in 20 s.
    """
    priority = node.get_parameter(REALTIME_PRIORITY.name).value
    lockstep = getattr(node, 'lockstep', False) or (
        node.has_parameter('use_sim_time') and node.get_parameter('use_sim_time').value)
    if priority and lockstep:
        node.get_logger().warning(f'realtime_priority = {priority} ignored: lockstep runs as fast '
                                  'as it can and needs no real-time scheduling')
        return
    report = realtime.set_fifo_priority(priority)
    if report.refused:
        node.get_logger().warning(report.message())
    elif report.priority:
        node.get_logger().info(report.message())


def apply_nice(node: Node, nice: int) -> None:
    """Give the node's process (and what it starts after) the nice value ``nice``; log what the OS did.

    For a node that serves the loop rather than being in it (the bench and its recorder): when
    the machine is short of CPU, the loop's nodes at 0 come first (:func:`realtime.lower_priority`).
    """
    report = realtime.lower_priority(nice)
    (node.get_logger().warning if report.refused else node.get_logger().info)(report.message())


class _StopSignal:
    """A signal handler that only records the signal; the spin loop looks at it between callbacks."""

    def __init__(self) -> None:
        self.received: int | None = None

    def __call__(self, signum: int, frame: object) -> None:
        self.received = signum

    def interrupt(self, signum: int, frame: object) -> None:
        """Record the signal and interrupt at once (while the nodes are still being built)."""
        self.received = signum
        raise KeyboardInterrupt


def spin(node_factory: Callable[[], Node], args: list[str] | None = None, *,
         on_stop: Callable[[list[Node]], None] | None = None) -> None:
    """Init, build the node, spin it with the EventsExecutor until shutdown, clean up."""
    spin_nodes([node_factory], args, on_stop=on_stop)


def spin_nodes(node_factories: Sequence[Callable[[], Node]], args: list[str] | None = None, *,
               on_stop: Callable[[list[Node]], None] | None = None) -> None:
    """:func:`spin` for several nodes in one process, on one executor (a composed graph).

    The process takes the highest ``realtime_priority`` any of its nodes asks for. SIGINT and
    SIGTERM end the spin between two callbacks, never inside one: rclpy's own handlers shut the
    context down at once, and a callback still running then failed on its next publish (logged
    as FATAL "Exception in 'timers' callback ... publisher's context is invalid").
    ``on_stop(nodes)`` runs after such a signal, before the nodes are destroyed, with the
    context still valid (the recorder takes there what DDS had received before the stop).
    """
    stop = _StopSignal()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    # while the nodes are built (hw_bridge may wait for its port) either signal interrupts at
    # once; from the first callback on, only between callbacks
    for number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(number, stop.interrupt)
    nodes: list[Node] = []
    try:
        for factory in node_factories:
            nodes.append(factory())
        for number in (signal.SIGINT, signal.SIGTERM):
            signal.signal(number, stop)
        with_priority = [n for n in nodes if n.has_parameter(REALTIME_PRIORITY.name)]
        if with_priority:
            apply_realtime_priority(max(with_priority, key=lambda n: n.get_parameter(
                REALTIME_PRIORITY.name).value))
        from rclpy.experimental import EventsExecutor
        executor = EventsExecutor()
        for node in nodes:
            executor.add_node(node)
        realtime.freeze_startup_objects()  # no full collection of the imports inside the loop
        while rclpy.ok() and stop.received is None:
            executor.spin_once(timeout_sec=0.1)
        if on_stop is not None and rclpy.ok():
            on_stop(nodes)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if stop.received is not None and nodes:  # the one line a stop leaves in the log
            nodes[0].get_logger().info(f'stopped by {signal.Signals(stop.received).name}')
        for node in reversed(nodes):
            node.destroy_node()
        rclpy.try_shutdown()
