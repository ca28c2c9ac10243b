"""A node of the real-time loop dies (SIGKILL) and comes back: what the others do, and the bag.

The loop at 500 Hz (plant_sim, friction_estimator with LuGre, controller waiting for the
estimate of each state), plant_sim's watchdog at 10 periods and the controller's at 500 (see
STALE), a recorder of every topic beside it.
Kill the friction estimator: the controller latches a fault naming the input that stopped.
Start it again, reset plant_sim and clear the fault: the loop holds the pendulum again. Kill
the controller: plant_sim zeroes the torque 10 periods after the last command and says so on
/furuta/status. Start it again, reset: held again. The recorder records through all of it, and
its bag shows the estimator's gap.
"""

from __future__ import annotations

import os
import pathlib
import signal
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from graph import Graph, wait_for_nodes  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from furuta_bench.bags.bagread import furuta_states, read_bag, wrench_torques  # noqa: E402
from furuta_controller.controller_node import WATCHDOG_S as WATCHDOG_CHECK_S  # noqa: E402

#: plant_sim's command watchdog, and the controller's staleness limit [periods]. At 10 periods
#: (20 ms) the controller also latched on ordinary stalls of this 2-core machine under normal
#: scheduling (a state or an estimate 20 ms late: 2 of 4 start-ups), and at 100 (200 ms) still
#: in 2 of 5 runs while a node restarted beside the loop; 500 is the default's second. A plant
#: that zeroes a late command picks the next one up again, so its watchdog stays at 10
PERIOD_S, WATCHDOG, STALE = 0.002, 10, 500
ESTIMATOR = ('furuta_friction', 'friction_estimator', f'sample_time:={PERIOD_S}', 'model:=lugre_freidovich')
CONTROLLER = ('furuta_controller', 'controller', f'sample_time:={PERIOD_S}', f'stale_periods:={STALE}',
              'friction_sync:=same_stamp')


class Watcher:
    """The test's own node: every /furuta/status, and the Trigger services it calls."""

    def __init__(self, domain_id: int) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node('test_node_death', context=self.context)
        self.statuses: list[tuple[float, str, int, str, dict[str, str]]] = []
        self.node.create_subscription(DiagnosticArray, '/furuta/status', self._on_status, 100)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _on_status(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            self.statuses.append((time.monotonic(), s.name, s.level, s.message,
                                  {kv.key: kv.value for kv in s.values}))

    def spin(self, seconds: float) -> None:
        """Spin for ``seconds`` of wall time."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.02)

    def until(self, condition, seconds: float) -> bool:
        """Spin until ``condition()`` holds, for up to ``seconds``."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.02)
            if condition():
                return True
        return False

    def latest(self, name: str) -> tuple | None:
        """The newest status of the node ``name``."""
        return next((s for s in reversed(self.statuses) if s[1] == name), None)

    def call(self, service: str) -> Trigger.Response:
        """Call a Trigger service and wait for its answer."""
        client = self.node.create_client(Trigger, service)
        assert client.wait_for_service(timeout_sec=30), service
        future = client.call_async(Trigger.Request())
        self.executor.spin_until_future_complete(future, timeout_sec=10)
        assert future.done(), service
        return future.result()

    def close(self) -> None:
        """Destroy the node and shut its context down."""
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def _held(watcher: Watcher, seconds: float) -> float:
    """Spin ``seconds``; the largest |θ| plant_sim reported meanwhile [rad]."""
    since = time.monotonic()
    watcher.spin(seconds)
    thetas = [abs(float(s[4]['theta'])) for s in watcher.statuses if s[1] == 'plant_sim' and s[0] > since]
    assert thetas, 'no plant_sim status'
    return max(thetas)


def test_a_killed_loop_node_is_caught_named_and_the_loop_recovers(ros_env: dict[str, str],
                                                                  tmp_path: pathlib.Path) -> None:
    """Estimator, then controller: SIGKILL, the fault, restart, reset, held again; the bag's gap."""
    watcher = Watcher(int(ros_env['ROS_DOMAIN_ID']))
    try:
        with Graph(ros_env, tmp_path) as graph:
            graph.start('furuta_plant_sim', 'plant_sim', 'rate_hz:=500.0',
                        f'watchdog_periods:={WATCHDOG}')
            estimator, controller = graph.start(*ESTIMATOR), graph.start(*CONTROLLER)
            recorder = graph.start_tool('furuta_bench', 'recorder', '-o', str(tmp_path / 'bag'))
            assert wait_for_nodes(ros_env, {'plant_sim', 'friction_estimator', 'controller', 'recorder'},
                                  90), graph.logs()
            assert watcher.until(lambda: float((watcher.latest('plant_sim') or (0,) * 4 + ({},))[4]
                                               .get('periods', 0)) > 1000, 60), graph.logs()
            # start clean: a start-up stall (discovery, imports beside) may have tripped a watchdog
            started = watcher.call('/controller/clear_fault').message
            assert watcher.call('/plant_sim/reset').success
            assert _held(watcher, 2.0) < 0.2, (started, watcher.latest('controller'), graph.logs())

            os.kill(estimator.pid, signal.SIGKILL)  # 1. the estimator dies
            killed = time.monotonic()
            fault = f'no /furuta/friction_estimate for {STALE} periods'
            assert watcher.until(lambda: any(s[1] == 'controller' and s[0] > killed and fault in s[3]
                                             and s[2] == DiagnosticStatus.ERROR for s in watcher.statuses),
                                 5), (watcher.latest('controller'), graph.logs())
            watcher.spin(1.0)  # the pendulum falls under zero torque meanwhile
            estimator = graph.start(*ESTIMATOR, log_name='friction_estimator_restarted')
            assert wait_for_nodes(ros_env, {'friction_estimator'}, 90), graph.logs()
            watcher.spin(1.0)
            reset = watcher.call('/plant_sim/reset')
            cleared = watcher.call('/controller/clear_fault')
            assert reset.success and cleared.success and fault in cleared.message, cleared.message
            assert _held(watcher, 3.0) < 0.2, graph.logs()

            os.kill(controller.pid, signal.SIGKILL)  # 2. the controller dies
            killed = time.monotonic()
            assert watcher.until(lambda: any(s[1] == 'plant_sim' and s[0] > killed
                                             and 'torque zero' in s[3] and s[2] == DiagnosticStatus.ERROR
                                             for s in watcher.statuses), 5), graph.logs()
            watcher.spin(1.0)
            controller = graph.start(*CONTROLLER, log_name='controller_restarted')
            assert wait_for_nodes(ros_env, {'controller'}, 90), graph.logs()
            watcher.spin(1.0)
            assert watcher.call('/plant_sim/reset').success
            assert _held(watcher, 3.0) < 0.2, graph.logs()
            assert recorder.poll() is None, graph.logs()  # recording all along
    finally:
        watcher.close()
    bag = read_bag(tmp_path / 'bag')
    assert bag.problems == [], bag.problems
    t_state, _ = furuta_states(bag.topics['/furuta/measured_state'])
    t_state = t_state[t_state > 0]  # the state plant_sim publishes as it starts is stamped 0
    t_est = np.sort(bag.topics['/furuta/friction_estimate'].times())
    t_applied, applied = wrench_torques(bag.topics['/furuta/applied_torque'])
    # the estimator's gap (dead from the kill to its restart: over 2 s), and the states recorded
    # all through it (the plant ran on: at least half its periods are in the bag)
    gap = int(np.argmax(np.diff(t_est)))
    assert t_est[gap + 1] - t_est[gap] > 2e9
    inside = np.count_nonzero((t_state > t_est[gap]) & (t_state < t_est[gap + 1]))
    assert inside > 0.5 * (t_est[gap + 1] - t_est[gap]) * 1e-9 / PERIOD_S, inside
    # the estimator's death: the controller's first zero after the last estimate, latched once
    # the estimate is STALE periods old, at its next 10 ms check (counted from the estimate the
    # controller had taken: one still queued behind the check is not)
    t_cmd, torque = wrench_torques(bag.topics['/furuta/arm_torque'])
    last_estimate = t_est[gap]
    latched_s = (t_cmd[(t_cmd > last_estimate) & (torque == 0.0)][0] - last_estimate) * 1e-9
    assert 0.9 * STALE * PERIOD_S <= latched_s <= STALE * PERIOD_S + 3 * WATCHDOG_CHECK_S, latched_s
    # the controller's death: after its last command, the plant applied it 10 more periods, then zero
    gaps = np.diff(t_cmd)
    last = t_cmd[int(np.argmax(gaps))]  # the last command before the longest silence
    after = applied[t_applied > last][:3 * WATCHDOG]
    held = int(np.argmax(after == 0.0))
    print(f'estimator gap {np.diff(t_est).max() * 1e-9:.2f} s, latched {latched_s * 1e3:.1f} ms after its '
          f'last estimate; the plant held the controller\'s last command {held} periods, then zero')
    assert after[held] == 0.0 and held <= WATCHDOG, after
