"""bench node: the thesis's test cycles on the running graph, with markers, repeats and recording.

Publishes /furuta/reference for the cycle in progress (zero, step, chirp; section 3.2.2) and
/furuta/cycle START/END around each evaluation window (3.2.1); between runs it switches the
friction model through the friction estimator's parameter service, exactly as
``ros2 param set /friction_estimator model ...`` does, and waits for the answer (a refused scheme
is skipped and logged, the bench goes on). Its clock is the stamp of /furuta/measured_state, so it
runs the same against plant_sim in real time or in lockstep, and against the device. With
``record_bag`` set it starts a recorder (``furuta bag record``, its own process, crash-safe) and
closes it at the end. The plan is fixed at start: its parameters are read-only.

With ``experiment`` set to an identification experiment (ramp, constant, presliding,
p_oscillation, velocity; chapter 4) the bench drives /furuta/arm_torque itself, one run per
entry of ``levels`` and repeat, against plant_sim with ``pendulum:=detached`` or the device
with the pendulum taken off; the markers carry the kind and level, so ``furuta identify BAG``
reads the runs back.

The sequences are :class:`furuta_bench.sequencer.BenchSequencer` and
:class:`~furuta_bench.sequencer.ExperimentSequencer` (pure, tested alone).
"""

from __future__ import annotations

import math
import signal
import subprocess
import sys

import rclpy
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from furuta_controller.references import Reference
from furuta_friction.ros_support import (
    CONTRACT_QOS,
    ParamSpec,
    StatePublisher,
    TorquePublisher,
    spin,
    subscribe_raw,
)
from furuta_interfaces.msg import CycleMarker

from .bagio import CONTRACT
from .sequencer import ID_EXPERIMENTS, BenchSequencer, ExperimentSequencer, bench_plan

#: wall time between the last END and closing the recorder [s]
DRAIN_S = 1.0

SPECS = [
    ParamSpec('cycles', ['zero', 'step', 'chirp'], 'test cycles of each scheme, in order'),
    ParamSpec('schemes', ['none', 'coulomb', 'dahl', 'lugre_freidovich', 'lugre_observer_freidovich'],
              'friction models compared (furuta_friction.MODEL_NAMES)'),
    ParamSpec('repeats', 3, 'repeats of every cycle and scheme (eq. 3.21)', 1, 1000),
    ParamSpec('duration_s', 20.0, 'length of each evaluation window [s]', 0.01, 3600.0),
    ParamSpec('settle_s', 2.0, 'zero reference before each window [s]', 0.0, 600.0),
    ParamSpec('step_amplitude_rad', math.pi / 4, 'step height and chirp amplitude [rad]', 0.0, 3.2),
    ParamSpec('step_period_s', 10.0, 'step period [s]', 0.01, 3600.0),
    ParamSpec('chirp_c1', 0.0075, 'chirp coefficient c1 of eq. 3.18 [1/s²]', 0.0, 100.0),
    ParamSpec('friction_node', '/friction_estimator', 'node whose `model` parameter is switched'),
    ParamSpec('experiment', 'cycles', 'cycles: the test cycles through the controller; or an '
              'identification experiment driving /furuta/arm_torque itself (pendulum detached, '
              'no controller)', choices=('cycles', *ID_EXPERIMENTS)),
    ParamSpec('levels', [0.02], 'identification: moment [Nm], ramp amplitude [Nm], K_p [V/rad] or '
              'velocity reference [rad/s] per run'),
    ParamSpec('k_u', 10.96, 'identification: voltage constant for P control [V/Nm]', 0.01, 1000.0),
    ParamSpec('record_bag', '', 'bag directory to record the run into ("" = do not record)'),
    ParamSpec('shutdown_when_done', True, 'exit after the last window'),
]


class BenchNode(Node):
    """Adapter: state stamps in, BenchSequencer, reference/markers/parameter calls out."""

    def __init__(self) -> None:
        super().__init__('bench')
        values = {}
        for spec in SPECS:
            descriptor = spec.descriptor()
            descriptor.read_only = True  # the plan is fixed once the bench runs
            values[spec.name] = self.declare_parameter(spec.name, spec.default, descriptor).value
        a = values['step_amplitude_rad']
        refs = {'step': Reference('step', amplitude=a, period=values['step_period_s']),
                'chirp': Reference('chirp', amplitude=a, c1=values['chirp_c1'])}
        self.identifying = values['experiment'] != 'cycles'
        if self.identifying:
            self.sequencer = ExperimentSequencer(
                values['experiment'], list(values['levels']), values['repeats'],
                duration_s=values['duration_s'], settle_s=values['settle_s'], k_u=values['k_u'])
            plan = self.sequencer.plan
            self._torque = TorquePublisher(self, '/furuta/arm_torque')
        else:
            plan = bench_plan(list(values['cycles']), list(values['schemes']), values['repeats'])
            self.sequencer = BenchSequencer(plan, duration_s=values['duration_s'],
                                            settle_s=values['settle_s'], references=refs)
        self.shutdown_when_done = values['shutdown_when_done']
        self._reference = StatePublisher(self, '/furuta/reference')
        self._cycle = self.create_publisher(CycleMarker, '/furuta/cycle', CONTRACT_QOS)
        self._client = self.create_client(SetParameters, f'{values["friction_node"]}/set_parameters')
        self._recorder = None
        if values['record_bag']:
            self._recorder = subprocess.Popen(
                [sys.executable, '-m', 'furuta_bench.recorder_node', '-o', values['record_bag'],
                 *CONTRACT])
        self._ready = False
        self._last_t = 0
        self._window_start = 0  # stamp of the open window's START [ns]
        self._finished = False
        # the newest states, not every one: the reference must keep up with a lockstep loop (a
        # 1000-deep queue let it fall behind and the arm followed a late step); a lost state
        # cannot stretch a window, since END is stamped START + duration_s
        subscribe_raw(self, 'state', '/furuta/measured_state', self._on_state, CONTRACT_QOS)
        self.get_logger().info(f'bench: {len(plan)} windows of {values["duration_s"]} s')

    def _on_state(self, t: int, x: tuple[float, float, float, float]) -> None:
        self._last_t = t
        if not self._ready:
            # start when the recorder listens (it alone subscribes to the markers) and the
            # parameter service answers
            recording = self._recorder is None or self._cycle.get_subscription_count() > 0
            self._ready = recording and (self.identifying or self._client.service_is_ready())
            if not self._ready:
                self._reference.publish(t, (0.0, 0.0, 0.0, 0.0))
                if self.identifying:
                    self._torque.publish(t, 0.0)  # lockstep plant_sim waits for an answer
                return
        if self.identifying:
            action = self.sequencer.step(t, x[0], x[1])
            self._torque.publish(t, action.torque)
            switch_to = None
        else:
            action = self.sequencer.step(t)
            self._reference.publish(t, action.reference)
            switch_to = action.switch_to
        for event, run in action.markers:
            m = CycleMarker(event=event, cycle=run.cycle, scheme=run.scheme, repeat=run.repeat,
                            duration_s=self.sequencer.duration_ns * 1e-9)
            if event == 0:
                self._window_start = t
            # the window is exactly [START, START + duration): END comes at the first state at or
            # after that, stamped with it, however many states were not seen
            stamp = t if event == 0 else self._window_start + self.sequencer.duration_ns
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
            self._cycle.publish(m)
            self.get_logger().info(f'{"START" if event == 0 else "END"} {run.cycle}/{run.scheme} '
                                   f'repeat {run.repeat} at {stamp * 1e-9:.3f} s')
        if switch_to is not None:
            self._switch(switch_to)
        if action.done and not self._finished:
            self._finish()

    def _switch(self, scheme: str) -> None:
        request = SetParameters.Request(parameters=[Parameter(name='model', value=ParameterValue(
            type=ParameterType.PARAMETER_STRING, string_value=scheme))])

        def answered(future) -> None:
            result = future.result().results[0] if future.result() else None
            ok = bool(result and result.successful)
            reason = result.reason if result else 'no answer'
            if not ok:
                self.get_logger().error(f'model = {scheme!r} refused ({reason}); its runs are skipped')
            self.sequencer.switch_result(ok, reason, self._last_t)
        self._client.call_async(request).add_done_callback(answered)

    def _finish(self) -> None:
        self._finished = True
        for run, reason in self.sequencer.skipped:
            self.get_logger().warning(f'skipped {run.cycle}/{run.scheme} repeat {run.repeat}: {reason}')
        self.get_logger().info('bench: plan done')
        # let the last END and states reach the recorder before it closes
        self._drain = self.create_timer(DRAIN_S, self._close, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _close(self) -> None:
        self._drain.cancel()
        self.stop_recorder()
        if self.shutdown_when_done:
            rclpy.try_shutdown()

    def stop_recorder(self) -> None:
        """SIGINT the recorder and wait for it to close the bag."""
        if self._recorder is not None and self._recorder.poll() is None:
            self._recorder.send_signal(signal.SIGINT)
            try:
                self._recorder.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self._recorder.kill()
        self._recorder = None

    def destroy_node(self) -> None:
        """Never leave a recorder behind."""
        self.stop_recorder()
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    """Console entry ``bench``."""
    spin(BenchNode, args)


if __name__ == '__main__':
    main()
