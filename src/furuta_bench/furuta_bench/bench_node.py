"""bench node: the thesis's test cycles on the running graph, with markers, repeats and recording.

Publishes /furuta/reference for the cycle in progress (zero, step, chirp; section 3.2.2) and
/furuta/cycle START/END around each evaluation window (3.2.1); between runs it switches the
friction model as ``ros2 param set /friction_estimator model ...`` does and waits for the answer
(a refused or unanswered scheme's runs are skipped and logged). Its clock is the stamp of
/furuta/measured_state: the same against plant_sim (real time or lockstep) and the device. With
``record_bag`` it starts a recorder (its own process, crash-safe), closes it at the end and
scores the bag as ``furuta score`` does: the table in its log, ``<bag>.score.json`` and
``<bag>.q11.png`` beside it; ``score_bags`` scores given bags instead of running the plan. The
plan is fixed at start (read-only parameters). Both run at ``nice``: the loop first on a busy machine.
With ``experiment`` an identification experiment (ramp, constant, presliding, p_oscillation,
velocity; chapter 4) the bench drives /furuta/arm_torque itself, one run per entry of ``levels``
and repeat, against plant_sim with ``pendulum:=detached`` or the device without its pendulum;
the markers carry the kind and level, for ``furuta identify BAG`` (:mod:`furuta_bench.sequencer`).
"""

from __future__ import annotations

import rclpy
from rcl_interfaces.srv import SetParameters
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node

from furuta_bench import sequencer as seq
from furuta_bench.analysis.score import bench_report
from furuta_bench.bags.bagio import CONTRACT
from furuta_bench.bags.recorder_process import reader_node_name, start_recorder, stop_recorder
from furuta_interfaces.msg import CycleMarker
from furuta_ros_support import ros_plumbing as plumbing

DRAIN_S = 1.0  # wall time for the last END and states to reach the recorder before it closes [s]


class BenchNode(Node):
    """Adapter: state stamps in, the sequencer, reference/markers/parameter calls out."""

    def __init__(self) -> None:
        super().__init__('bench')
        values = plumbing.declare_read_only(self, seq.BENCH_SPECS)  # the plan is fixed once the bench runs
        plumbing.apply_nice(self, values['nice'])  # before the recorder starts: it inherits the value
        self.sequencer = seq.sequencer_from_parameters(values)
        self.identifying = values['experiment'] != 'cycles'
        if self.identifying:
            self._torque = plumbing.TorquePublisher(self, '/furuta/arm_torque')
        self._stamps = seq.MarkerStamps(self.sequencer.duration_ns)
        self.shutdown_when_done = values['shutdown_when_done']
        self._reference = plumbing.StatePublisher(self, '/furuta/reference')
        self._cycle = self.create_publisher(CycleMarker, '/furuta/cycle', plumbing.MARKER_QOS)
        self._client = self.create_client(SetParameters, f'{values["friction_node"]}/set_parameters')
        self._bag, scoring = values['record_bag'], values['score_bags']
        self._recorder_name, record = f'{self.get_name()}_recorder', self._bag and not scoring
        self._recorder = start_recorder(self._bag, CONTRACT, self._recorder_name) if record else None
        # a swing-up must be caught before the first window, and no window opens before the
        # controller has received a reference (one sent before its subscription matched is lost)
        self._ready, self._caught, self._heard = False, not values['wait_for_catch'], self.identifying
        plumbing.subscribe_controller_status(self, self._on_controller)
        self._last_t, self._finished = 0, False
        if scoring:  # nothing to run: score the bags, then close
            self._report(scoring.split(':'))
            self._drain = self.create_timer(0.01, self._close)
            return
        # the newest states, not every one, to keep up with a lockstep loop (a 1000-deep queue let
        # the arm follow a late step); a lost state cannot stretch a window (END = START + duration)
        plumbing.subscribe_raw(self, 'state', '/furuta/measured_state', self._on_state, plumbing.CONTRACT_QOS)
        self.get_logger().info(f'bench: {len(self.sequencer.plan)} windows of {values["duration_s"]} s')

    def _report(self, bags: list[str]) -> None:
        for line in bench_report(bags):
            self.get_logger().info(line)

    def _on_state(self, t: int, x: tuple[float, float, float, float]) -> None:
        self._last_t, t = t, t + self.sequencer.lead_ns  # answered ahead (seq.BenchSequencer)
        if not self._ready:
            # start when its own recorder listens to the markers and the parameter service answers
            recording = self._recorder is None or reader_node_name(self._recorder_name) in {
                i.node_name for i in self.get_subscriptions_info_by_topic('/furuta/cycle')}
            self._ready = recording and self._caught and self._heard and (
                self.identifying or self._client.service_is_ready())
            if not self._ready:
                self._reference.publish(t, (0.0, 0.0, 0.0, 0.0))
                if self.identifying:
                    self._torque.publish(t, 0.0)  # lockstep plant_sim waits for an answer
                return
        action = self.sequencer.step_state(t, x)
        if self.identifying:
            self._torque.publish(t, action.torque)
        else:
            self._reference.publish(t, action.reference)
        for event, run in action.markers:
            stamp = self._stamps.stamp(event, t)
            self._cycle.publish(plumbing.cycle_marker_message(
                stamp, event, run.cycle, run.scheme, run.repeat, self.sequencer.duration_ns * 1e-9))
            self.get_logger().info(seq.describe_marker(event, run, stamp))
        if getattr(action, 'switch_to', None) is not None:
            self._switch(action.switch_to)
        if getattr(action, 'unanswered', None) is not None:
            self.get_logger().error('model = {!r}: {}; its runs are skipped'.format(*action.unanswered))
        if action.done and not self._finished:
            self._finish()

    def _on_controller(self, values: dict[str, str]) -> None:
        self._heard = self._heard or values.get('references_received', '0') != '0'
        if values.get('phase') == 'balance' and not self._caught:
            self._caught = True
            self.get_logger().info('bench: the controller balances; the plan starts')

    def _switch(self, scheme: str) -> None:
        def answered(ok: bool, reason: str) -> None:
            if not ok:
                self.get_logger().error(f'model = {scheme!r} refused ({reason}); its runs are skipped')
            self.sequencer.switch_result(ok, reason, self._last_t, scheme)
        plumbing.set_string_parameter(self._client, 'model', scheme, answered)

    def _finish(self) -> None:
        self._finished = True
        for run, reason in self.sequencer.skipped:
            self.get_logger().warning(f'skipped {seq.describe_run(run)}: {reason}')
        self.get_logger().info('bench: plan done')
        self._drain = self.create_timer(DRAIN_S, self._close, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _close(self) -> None:
        self._drain.cancel()
        if self._recorder is not None:  # the bag is closed once the recorder has exited
            self._cycle.wait_for_all_acked(Duration(seconds=5.0))  # the last END is in its queue
            stop_recorder(self._recorder)
            self._report([self._bag])
        if self.shutdown_when_done:
            rclpy.try_shutdown()

    def destroy_node(self) -> None:
        """Never leave a recorder behind (SIGINT: it closes the bag)."""
        stop_recorder(self._recorder)
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    """Console entry ``bench``."""
    plumbing.spin(BenchNode, args)
