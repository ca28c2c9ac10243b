"""The node graph as separate processes: closed loop, live model switching, refusals, safety."""

from __future__ import annotations

import math
import os
import pathlib
import re
import signal
import subprocess
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import WrenchStamped  # noqa: E402
from graph import FURUTA, Graph, read_lines_in_background, spin_until  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from furuta_interfaces.msg import FrictionEstimate, FurutaState  # noqa: E402
from furuta_ros_support.ros_plumbing import stamp_ns, state_message, torque_message  # noqa: E402


def test_closed_loop_lockstep_keeps_the_pendulum_up_and_switches_the_model_live(
        ros_env: dict[str, str], monitor, tmp_path: pathlib.Path) -> None:
    """The loop as four processes in lockstep, with a live model switch.

    plant_sim (lockstep), observer, friction_estimator and controller run 5 s of closed loop from
    θ0 = 0.1 rad; `furuta param set` switches none -> lugre_freidovich while it runs.
    """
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
        # observer and estimator keep no time of their own (no /clock for them); the controller's
        # staleness watchdog runs on simulated time
        graph.start('furuta_controller', 'observer')
        graph.start('furuta_friction', 'friction_estimator')
        graph.start('furuta_controller', 'controller', 'use_sim_time:=true')
        # the monitor may match the estimator's publisher late on a loaded machine: switch only
        # once it has heard estimates of the first model
        assert spin_until(monitor, lambda: bool(states) and states[-1][0] > 1.5 and
                          len(estimates) > 100, 120), graph.logs()
        switched = graph.param('set', '/friction_estimator', 'model', 'lugre_freidovich')
        assert switched.returncode == 0, switched.stderr
        refused = graph.param('set', '/friction_estimator', 'sigma_0', '-1')
        assert refused.returncode == 1 and 'sigma_0 = -1' in refused.stderr
        got = graph.param('get', '/friction_estimator', 'sigma_0')
        assert got.stdout.strip() == '340.0'  # the old value stays
        # the monitor did not spin during the param calls: wait for both topics, not just one
        assert spin_until(monitor, lambda: states[-1][0] > 5.0 and sum(
            1 for _, m, _ in estimates[-200:] if m == 'lugre_freidovich') >= 100, 120), graph.logs()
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


def test_an_estimate_waited_for_that_never_comes_latches_once_its_publisher_is_matched(
        ros_env: dict[str, str], monitor, tmp_path: pathlib.Path) -> None:
    """friction_sync same_stamp, states at about 500 Hz from the test, no estimate ever.

    With no publisher of /furuta/friction_estimate the controller only waits for one: no fault
    for 1.5 s after the state armed, and commands come (each state answered without its
    estimate). Then a publisher that never publishes appears (a subscription matched that is
    never delivered to, as Fast DDS's shared-memory transport can leave one): the controller
    latches ``no /furuta/friction_estimate for 50 periods`` and says none was received.
    """
    torques: list[float] = []
    status: list[tuple[float, int, str]] = []
    monitor.create_subscription(WrenchStamped, '/furuta/arm_torque',
                                lambda m: torques.append(m.wrench.torque.z), 100)
    monitor.create_subscription(DiagnosticArray, '/furuta/status', lambda m: status.extend(
        (time.monotonic(), s.level, s.message) for s in m.status if s.name == 'controller'), 100)
    pub = monitor.create_publisher(FurutaState, '/furuta/measured_state', 100)
    k = [0]

    def send() -> None:
        k[0] += 1
        pub.publish(state_message(time.monotonic_ns(), (0.0, 0.0, 0.01, 0.0)))

    with Graph(ros_env, tmp_path) as graph:
        graph.start('furuta_controller', 'controller', 'stale_periods:=50')
        assert spin_until(monitor, lambda: pub.get_subscription_count() > 0 and bool(status), 60)
        monitor.create_timer(0.002, send)
        assert spin_until(monitor, lambda: k[0] > 200 and len(torques) > 50, 30), graph.logs()
        waited_from = time.monotonic()
        spin_until(monitor, lambda: False, 1.5)
        assert all(level == DiagnosticStatus.OK for t, level, _ in status if t > waited_from), status[-3:]
        assert torques and set(torques[-20:]) != {0.0}
        silent = monitor.create_publisher(FrictionEstimate, '/furuta/friction_estimate', 10)
        matched = time.monotonic()
        fault = 'no /furuta/friction_estimate for 50 periods'
        assert spin_until(monitor, lambda: any(level == DiagnosticStatus.ERROR and fault in text
                                               for t, level, text in status if t > matched), 30), \
            (status[-3:], graph.logs())
        monitor.destroy_publisher(silent)
        log = (graph.logdir / 'controller.log').read_text()
        said = r' \(none received in the [\d.]+ ms since its publisher matched\)'
        assert re.search(re.escape(fault) + said, log), log
        torques.clear()
        assert spin_until(monitor, lambda: len(torques) > 20, 30) and set(torques[-10:]) == {0.0}



def test_plant_sim_counts_in_its_statistics_every_state_stamped_before_them(
        ros_env: dict[str, str], monitor, tmp_path: pathlib.Path) -> None:
    """The status published at once when commands stop counts the periods of the states before it.

    The test answers every state (200 Hz, watchdog 20 periods) until a 1 Hz status has counted
    100 periods, then stops. Between that status and the watchdog's immediate ERROR status,
    plant_sim's period count grows by exactly the states stamped in between (what the soak
    compares a bag with): a status sent inside a tick, after the period was counted but before
    its state was stamped, counts one state more than the stamps show.
    """
    stamps: list[int] = []
    statuses: list[tuple[int, bytes, int]] = []  # stamp, level, periods
    commands = monitor.create_publisher(WrenchStamped, '/furuta/arm_torque', 100)
    answering = [True]

    def on_state(m: FurutaState) -> None:
        ns = stamp_ns(m.header)
        stamps.append(ns)
        if answering[0]:
            commands.publish(torque_message(ns, 0.0))

    def on_status(m: DiagnosticArray) -> None:
        for st in m.status:
            if st.name == 'plant_sim':
                values = {kv.key: kv.value for kv in st.values}
                statuses.append((stamp_ns(m.header), st.level, int(values['periods'])))
    monitor.create_subscription(FurutaState, '/furuta/measured_state', on_state, 1000)
    monitor.create_subscription(DiagnosticArray, '/furuta/status', on_status, 100)
    with Graph(ros_env, tmp_path) as graph:
        graph.start('furuta_plant_sim', 'plant_sim', 'rate_hz:=200.0', 'watchdog_periods:=20')
        assert spin_until(monitor, lambda: any(p >= 100 for _, lv, p in statuses
                                               if lv == DiagnosticStatus.OK), 120), graph.logs()
        answering[0] = False
        assert spin_until(monitor, lambda: any(lv == DiagnosticStatus.ERROR for _, lv, _ in statuses),
                          30), graph.logs()
        spin_until(monitor, lambda: False, 0.5)  # the states stamped before it have all come
    before = [s for s in statuses if s[1] == DiagnosticStatus.OK and s[2] >= 100][-1]
    tripped = next(s for s in statuses if s[1] == DiagnosticStatus.ERROR)
    between = sum(1 for ns in stamps if before[0] < ns <= tripped[0])
    assert tripped[2] - before[2] == between, (before, tripped, between)


def test_plant_sim_warns_once_while_the_loop_misses_more_than_it_tolerates(
        ros_env: dict[str, str], monitor, tmp_path: pathlib.Path) -> None:
    """A loop that answers one state in four (200 Hz): WARN on the status naming the remedies.

    The log says it once; answered again at every state, the status is OK again once the last
    5 s window holds no more than the tolerance (10 %).
    """
    statuses: list[tuple[bytes, str]] = []
    commands = monitor.create_publisher(WrenchStamped, '/furuta/arm_torque', 100)
    every = [4]
    seen = [0]

    def on_state(m: FurutaState) -> None:
        seen[0] += 1
        if seen[0] % every[0] == 0 or seen[0] == 1:
            commands.publish(torque_message(stamp_ns(m.header), 0.0))

    monitor.create_subscription(FurutaState, '/furuta/measured_state', on_state, 1000)
    monitor.create_subscription(DiagnosticArray, '/furuta/status', lambda m: statuses.extend(
        (st.level, st.message) for st in m.status if st.name == 'plant_sim'), 100)
    with Graph(ros_env, tmp_path) as graph:
        graph.start('furuta_plant_sim', 'plant_sim', 'rate_hz:=200.0', 'watchdog_periods:=100')
        assert spin_until(monitor, lambda: any(lv == DiagnosticStatus.WARN for lv, _ in statuses), 60), \
            (statuses[-3:], graph.logs())
        every[0] = 1
        warned = len(statuses)
        assert spin_until(monitor, lambda: any(lv == DiagnosticStatus.OK for lv, _ in statuses[warned:]),
                          30), (statuses[-3:], graph.logs())
        log = (tmp_path / 'plant_sim.log').read_text()
    message = next(msg for lv, msg in statuses if lv == DiagnosticStatus.WARN)
    assert 'of the periods of the last 5 s missed (tolerance 10 %)' in message, message
    assert 'composed:=true' in message and 'realtime_priority:=50' in message and 'rate_hz' in message
    assert log.count('of the periods of the last 5 s missed') == 1, log


def test_realtime_priority_schedules_the_node_process_and_is_read_only(
        ros_env: dict[str, str], tmp_path: pathlib.Path) -> None:
    """``realtime_priority:=10`` is applied at start and cannot be changed live.

    The node's threads are at SCHED_FIFO 10 as its log says (or the log says the OS refused and
    they are not); ``param set`` of it is refused and the value stays.
    """
    with Graph(ros_env, tmp_path) as graph:
        proc = graph.start('furuta_friction', 'friction_estimator', 'realtime_priority:=10')
        assert graph.param('get', '/friction_estimator', 'realtime_priority').stdout.strip() \
            == '10', graph.logs()
        log = (tmp_path / 'friction_estimator.log').read_text()
        tids = [int(t) for t in os.listdir(f'/proc/{proc.pid}/task')]
        policies = {os.sched_getscheduler(t) for t in tids}
        if 'SCHED_FIFO priority 10 on' in log:
            assert policies == {os.SCHED_FIFO}, log
            assert {os.sched_getparam(t).sched_priority for t in tids} == {10}
        else:
            assert 'realtime_priority = 10 refused by the OS' in log, log
            assert policies == {os.SCHED_OTHER}
        refused = graph.param('set', '/friction_estimator', 'realtime_priority', '20')
        assert refused.returncode == 1 and 'read-only' in refused.stderr, refused.stderr
        assert graph.param('get', '/friction_estimator', 'realtime_priority').stdout.strip() == '10'
        # lockstep runs as fast as it can: a priority there would starve the machine; ignored
        plant = graph.start('furuta_plant_sim', 'plant_sim', 'clock_mode:=lockstep',
                            'realtime_priority:=10')
        assert graph.param('get', '/plant_sim', 'realtime_priority').stdout.strip() == '10'
        assert 'realtime_priority = 10 ignored' in (tmp_path / 'plant_sim.log').read_text()
        assert {os.sched_getscheduler(int(t)) for t in os.listdir(f'/proc/{plant.pid}/task')} \
            == {os.SCHED_OTHER}


def test_hw_bridge_end_to_end_with_the_emulated_device(
        ros_env: dict[str, str], monitor, tmp_path: pathlib.Path) -> None:
    """device_emulator behind a pty + hw_bridge, separate processes.

    Frames arrive at the device rate (the bridge's frame count; it publishes the newest of each
    read), torque commands reach the device and turn the arm, and when the commands stop the
    bridge's watchdog sends zero (the device's own watchdog is tested on the emulator,
    test_fuzz_and_scaling).
    """
    states: list[tuple[float, float]] = []
    status: list[tuple[bytes, str, dict]] = []
    monitor.create_subscription(FurutaState, '/furuta/measured_state',
                                lambda m: states.append((m.phi, m.phi_dot)), 100)
    monitor.create_subscription(DiagnosticArray, '/furuta/status', lambda m: status.extend(
        (s.level, s.message, {kv.key: kv.value for kv in s.values}) for s in m.status
        if s.name == 'hw_bridge'), 100)
    pub = monitor.create_publisher(WrenchStamped, '/furuta/arm_torque', 10)
    applied: list[float] = []
    monitor.create_subscription(WrenchStamped, '/furuta/applied_torque',
                                lambda m: applied.append(m.wrench.torque.z), 100)
    link = tmp_path / 'tty'
    with Graph(ros_env, tmp_path) as graph:
        emulator = graph.start_tool('furuta_hw_bridge', 'device_emulator', '--rate', '500',
                                    '--theta0', '3.14159', '--release-after', '1',
                                    '--link', str(link))
        assert emulator.stdout.readline().startswith('/dev/pts/')
        graph.start('furuta_hw_bridge', 'hw_bridge', f'port:={link}')
        assert spin_until(monitor, lambda: len(states) > 500, 60), graph.logs()
        assert spin_until(monitor, lambda: bool(status), 10)
        frames0, t0 = int(status[-1][2]['frames_ok']), time.monotonic()
        n0 = len(states)
        assert spin_until(monitor, lambda: time.monotonic() - t0 > 3.0, 5)
        rate = (int(status[-1][2]['frames_ok']) - frames0) / (time.monotonic() - t0)
        assert 300 < rate < 700  # 500 Hz device; status is sampled at 2 Hz
        assert len(states) > n0 + 100  # and states keep coming
        assert spin_until(monitor, lambda: pub.get_subscription_count() > 0, 10)
        phi0 = states[-1][0]
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline:
            pub.publish(torque_message(0, 0.3))
            rclpy.spin_once(monitor, timeout_sec=0.004)
        assert states[-1][0] - phi0 > 0.5, graph.logs()  # the arm turned under 0.3 Nm
        assert max(applied) == pytest.approx(0.3, abs=1e-3)  # k_u scaling both ways
        # no more commands: within the bridge watchdog (50 ms) it sends zero torque
        assert spin_until(monitor, lambda: bool(applied) and applied[-1] == 0.0, 5)
        assert spin_until(monitor, lambda: bool(status) and
                          int(status[-1][2]['frames_ok']) > 1000, 10)
        # a latched fault (a start-up gap in the frames, say) clears on request while frames flow
        clear = monitor.create_client(Trigger, '/hw_bridge/clear_fault')
        assert clear.wait_for_service(timeout_sec=30)
        future = clear.call_async(Trigger.Request())
        assert spin_until(monitor, future.done, 30) and future.result().success
        # quiet commands are an error until the next command: OK once commands come again
        assert 'no /furuta/arm_torque' in status[-1][1], status[-1]

        def commanded_and_ok() -> bool:
            pub.publish(torque_message(0, 0.0))
            return status[-1][0] == DiagnosticStatus.OK
        assert spin_until(monitor, commanded_and_ok, 5), status[-1]
        # the device goes away: the bridge keeps running and says so (it used to die on the
        # next write with a traceback)
        os.killpg(emulator.pid, signal.SIGKILL)
        emulator.wait(timeout=10)
        pub.publish(torque_message(0, 0.1))
        assert spin_until(monitor, lambda: bool(status) and
                          'serial line lost' in status[-1][1], 10), graph.logs()
        bridge = graph.procs[-1]
        assert bridge.poll() is None, graph.logs()
    assert 'Traceback' not in (tmp_path / 'hw_bridge.log').read_text()


def test_hw_bridge_reports_a_device_that_never_sends(
        ros_env: dict[str, str], monitor, tmp_path: pathlib.Path) -> None:
    """A silent device (a pty nobody writes to): the frame watchdog trips from its first check.

    Before, with no frame ever received, the bridge checked nothing and reported OK.
    """
    status: list[tuple[int, str]] = []
    monitor.create_subscription(DiagnosticArray, '/furuta/status', lambda m: status.extend(
        (s.level, s.message) for s in m.status if s.name == 'hw_bridge'), 100)
    master, slave = os.openpty()
    try:
        with Graph(ros_env, tmp_path) as graph:
            graph.start('furuta_hw_bridge', 'hw_bridge', f'port:={os.ttyname(slave)}')
            assert spin_until(monitor, lambda: bool(status) and 'no sensor frames' in status[-1][1],
                              60), (status, graph.logs())
            assert status[-1][0] == DiagnosticStatus.ERROR
    finally:
        os.close(master)
        os.close(slave)


def test_closed_loop_through_hw_bridge_and_the_emulated_device(
        ros_env: dict[str, str], monitor, tmp_path: pathlib.Path) -> None:
    """The closed loop on the device path: released, the pendulum stays up for 6 s.

    device_emulator (the plant behind a pty, 500 Hz, held until 500 commands came, then
    'released' on its stdout) + hw_bridge + observer + friction_estimator (LuGre) + controller,
    real time, at SCHED_FIFO 50 where the machine allows it; the emulator at 60, above the loop,
    as a device keeps its own time whatever the computer does. The clock starts at the release,
    not at the first frame: the controller imports python-control for 5-15 s, and a window
    counted from the first frame could end with the pendulum still held at θ0. The release
    comes after 1 s of commands, as an operator lets go once the loop runs: in its first second
    the controller, still being matched by the others' DDS endpoints, stalled for 280-530 ms
    (measured per callback), and released after 0.1 s the pendulum fell in 1 of 18 runs.
    """
    thetas: list[tuple[float, float]] = []
    monitor.create_subscription(FurutaState, '/furuta/measured_state', lambda m: thetas.append(
        (time.monotonic(), m.theta)), 100)
    link = tmp_path / 'tty'
    T, RT = 'sample_time:=0.002', 'realtime_priority:=50'
    with Graph(ros_env, tmp_path) as graph:
        emulator = graph.start_tool('furuta_hw_bridge', 'device_emulator', '--rate', '500',
                                    '--theta0', '0.1', '--release-after', '500', '--link', str(link),
                                    '--realtime-priority', '60')
        assert emulator.stdout.readline().startswith('/dev/pts/')
        lines = read_lines_in_background(emulator.stdout)
        graph.start('furuta_controller', 'observer', T, RT)
        graph.start('furuta_friction', 'friction_estimator', T, 'model:=lugre_freidovich', RT)
        graph.start('furuta_controller', 'controller', T, 'friction_sync:=latest', RT)
        graph.start('furuta_hw_bridge', 'hw_bridge', f'port:={link}', RT)
        assert spin_until(monitor, lambda: 'released' in lines, 90), (lines, graph.logs())
        released = time.monotonic()
        assert spin_until(monitor, lambda: bool(thetas) and thetas[-1][0] - released > 6.0, 30), graph.logs()
    late = np.abs([th for t, th in thetas if t > released])
    last_second = np.median(late[-500:])
    print(f'hw loop: max |theta| {late.max():.3f}, median of the last second {last_second:.4f}; '
          f'{lines[-1] if lines else "no emulator report"}')
    assert late.max() < 0.5, (late.max(), lines, graph.logs())
    # caught and held near upright; a pendulum still held would stay at θ0 = 0.100
    assert last_second < 0.05, (last_second, lines, graph.logs())


def test_the_hardware_launch_file_runs_the_loop_beside_the_emulated_device(
        ros_env: dict[str, str], monitor, tmp_path: pathlib.Path) -> None:
    """hw_graph.launch.yaml, included by a test launch file beside device_emulator: held for 6 s.

    Both start at once, so hw_bridge waits for the emulator's device link (port_wait_s); the
    loop runs in real time as in the device test above (500 Hz, released after 500 commands,
    FIFO 50 for the loop and 60 for the emulator where the machine allows it). Then Ctrl-C:
    every process ends, the launcher with 0.
    """
    link = tmp_path / 'tty'
    spec = tmp_path / 'hw_test.launch.yaml'
    spec.write_text(
        'launch:\n'
        '- node: {pkg: furuta_hw_bridge, exec: device_emulator, on_exit: shutdown, args: "--rate 500 '
        f'--theta0 0.1 --release-after 500 --link {link} --realtime-priority 60"}}\n'
        '- include:\n'
        '    file: $(find-pkg-share furuta_bench)/launch/hw_graph.launch.yaml\n'
        '    arg:\n'
        f'    - {{name: port, value: {link}}}\n'
        "    - {name: sample_time, value: '0.002'}\n"
        '    - {name: model, value: lugre_freidovich}\n'
        "    - {name: realtime_priority, value: '50'}\n")
    thetas: list[tuple[float, float]] = []
    monitor.create_subscription(FurutaState, '/furuta/measured_state', lambda m: thetas.append(
        (time.monotonic(), m.theta)), 100)
    proc = subprocess.Popen([str(FURUTA), 'launch', str(spec), '--log-dir', str(tmp_path / 'logs')],
                            env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    lines = read_lines_in_background(proc.stdout)
    try:
        assert spin_until(monitor, lambda: '[device_emulator] released' in lines, 120), lines[-40:]
        released = time.monotonic()
        assert spin_until(monitor, lambda: bool(thetas) and thetas[-1][0] - released > 6.0, 30), lines[-40:]
        os.killpg(proc.pid, signal.SIGINT)
        code = proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    late = np.abs([th for t, th in thetas if t > released])
    print(f'hw launch: max |theta| {late.max():.3f}, median of the last second '
          f'{np.median(late[-500:]):.4f}')
    assert late.max() < 0.5 and np.median(late[-500:]) < 0.05, (late.max(), lines[-40:])
    assert code == 0, lines[-30:]
    started = [line for line in lines if line.startswith('[launch] ') and ' started (pid ' in line]
    assert len(started) == 5, started  # the emulator, hw_bridge and the three loop nodes
    # a clean stop of each: exit status 0, one line from each ROS node, no traceback
    names = [line.split()[1] for line in started]
    for name in names:
        assert any(re.fullmatch(rf'\[launch\] {name} \(pid \d+\) ended: exit code 0', line)
                   for line in lines), (name, lines[-40:])
    for name in set(names) - {'device_emulator'}:
        assert sum(f'[{name}]: stopped by SIGINT' in line for line in lines) == 1, (name, lines[-40:])
    assert not [line for line in lines if 'Traceback' in line or '[FATAL]' in line], lines[-60:]

