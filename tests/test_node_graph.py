"""The node graph as separate processes: closed loop, live model switching, refusals, safety."""

from __future__ import annotations

import math
import pathlib

import pytest

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import WrenchStamped  # noqa: E402
from graph import Graph, spin_until  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from furuta_friction.ros_support import state_message  # noqa: E402
from furuta_interfaces.msg import FrictionEstimate, FurutaState  # noqa: E402


@pytest.fixture
def monitor(ros_env: dict[str, str]):
    """An rclpy node in the test process on the test's own domain."""
    rclpy.init(domain_id=int(ros_env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('test_monitor')
    yield node
    node.destroy_node()
    rclpy.try_shutdown()


def test_closed_loop_lockstep_keeps_the_pendulum_up_and_switches_the_model_live(
        ros_env: dict[str, str], monitor, tmp_path: pathlib.Path) -> None:
    """plant_sim (lockstep), observer, friction_estimator, controller as four processes: 5 s of
    closed loop from θ0 = 0.1 rad; `furuta param set` switches none -> lugre_freidovich live."""
    states: list[tuple[float, float]] = []
    estimates: list[tuple[float, str, float]] = []
    monitor.create_subscription(FurutaState, '/furuta/measured_state', lambda m: states.append(
        (m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, m.theta)), 100)
    monitor.create_subscription(FrictionEstimate, '/furuta/friction_estimate',
                                lambda m: estimates.append((m.header.stamp.sec + 1e-9 *
                                                            m.header.stamp.nanosec, m.model,
                                                            m.torque)), 100)
    with Graph(ros_env, tmp_path) as graph:
        graph.start('furuta_plant_sim', 'plant_sim', 'clock_mode:=lockstep')
        for pkg, exe in (('furuta_controller', 'observer'), ('furuta_friction', 'friction_estimator'),
                         ('furuta_controller', 'controller')):
            graph.start(pkg, exe, 'use_sim_time:=true')
        assert spin_until(monitor, lambda: bool(states) and states[-1][0] > 1.5, 120), graph.logs()
        switched = graph.param('set', '/friction_estimator', 'model', 'lugre_freidovich')
        assert switched.returncode == 0, switched.stderr
        refused = graph.param('set', '/friction_estimator', 'sigma_0', '-1')
        assert refused.returncode == 1 and 'sigma_0 = -1' in refused.stderr
        got = graph.param('get', '/friction_estimator', 'sigma_0')
        assert got.stdout.strip() == '340.0'  # the old value stays
        assert spin_until(monitor, lambda: states[-1][0] > 5.0, 120), graph.logs()
    thetas = [abs(th) for _, th in states]
    assert max(thetas) < 0.2, 'pendulum fell'
    assert abs(states[-1][1]) < 0.05
    before = [f for t, m, f in estimates if m == 'none']
    after = [f for t, m, f in estimates if m == 'lugre_freidovich']
    assert before and all(f == 0.0 for f in before)
    assert after and max(abs(f) for f in after) > 1e-3  # the LuGre estimate is live
    stamps = [t for t, _ in states]
    assert all(b >= a for a, b in zip(stamps, stamps[1:], strict=False))  # the loop never stopped


def test_non_finite_input_latches_zero_torque_until_cleared(
        ros_env: dict[str, str], monitor, tmp_path: pathlib.Path) -> None:
    """A NaN state trips the controller's latch: zero torque, ERROR status, cleared by service."""
    torques: list[float] = []
    status: list[tuple[int, str]] = []
    monitor.create_subscription(WrenchStamped, '/furuta/arm_torque',
                                lambda m: torques.append(m.wrench.torque.z), 100)
    monitor.create_subscription(DiagnosticArray, '/furuta/status', lambda m: status.extend(
        (s.level, s.message) for s in m.status if s.name == 'controller'), 100)
    pub = monitor.create_publisher(FurutaState, '/furuta/measured_state', 10)
    with Graph(ros_env, tmp_path) as graph:
        graph.start('furuta_controller', 'controller', 'use_friction:=false')
        assert spin_until(monitor, lambda: pub.get_subscription_count() > 0 and bool(status), 60)
        k = [0]

        def send(theta: float) -> None:
            k[0] += 1
            pub.publish(state_message(k[0] * 1_000_000, (0.0, 0.0, theta, 0.0)))

        send(0.05)
        assert spin_until(monitor, lambda: bool(torques) and torques[-1] != 0.0, 30)
        send(math.nan)
        assert spin_until(monitor, lambda: status[-1][0] == DiagnosticStatus.ERROR, 30)
        assert 'non-finite' in status[-1][1]
        torques.clear()
        send(0.05)
        assert spin_until(monitor, lambda: bool(torques), 30) and set(torques) == {0.0}
        client = monitor.create_client(Trigger, '/controller/clear_fault')
        assert client.wait_for_service(timeout_sec=30)
        future = client.call_async(Trigger.Request())
        assert spin_until(monitor, future.done, 30) and 'non-finite' in future.result().message
        torques.clear()
        send(0.05)
        assert spin_until(monitor, lambda: bool(torques) and torques[-1] != 0.0, 30)
        stop = monitor.create_client(Trigger, '/controller/emergency_stop')
        assert stop.wait_for_service(timeout_sec=30)
        future = stop.call_async(Trigger.Request())
        assert spin_until(monitor, future.done, 30)
        torques.clear()
        send(0.05)
        assert spin_until(monitor, lambda: bool(torques), 30) and set(torques) == {0.0}
