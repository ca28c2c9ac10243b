"""The display on a running graph: /joint_states for robot_state_publisher, `furuta view` for Foxglove.

The bench runs a step on the lockstep graph with ``joint_states:=true`` and records its bag,
while `furuta view` serves the graph on a free localhost port. From the test: a WebSocket client
(websockets, subprotocol foxglove.sdk.v1, as the Foxglove app connects) subscribes to every
channel it advertises, and an rclpy subscriber reads /joint_states. Both are held to the bag the
bench recorded: every pose shown is a state the plant published, at that state's stamp.
"""

from __future__ import annotations

import asyncio
import base64
import json
import math
import os
import pathlib
import re
import signal
import struct
import subprocess
import threading

import numpy as np
import pytest

pytest.importorskip('rclpy')

import websockets  # noqa: E402
from ament_index_python.packages import get_package_share_directory  # noqa: E402
from graph import (  # noqa: E402
    FURUTA,
    alive,
    launch,
    read_lines_in_background,
    spin_until,
    started_pids,
    wait_for,
)
from protobuf_wire import decode, message_types  # noqa: E402
from urdf_parser_py import urdf  # noqa: E402

from furuta_bench.bags import bagio, bagread  # noqa: E402
from furuta_bench.sim.lockstep import simulate  # noqa: E402
from furuta_bench.sim.scenario import Scenario  # noqa: E402

ENOUGH = 60  # display messages of each kind to judge, at least (1.2 s at 50 Hz)
MOVED_RAD = 0.1  # and until φ has covered this range: the step is π/4 high


async def collect_channels(port: int, enough: int, timeout_s: float) -> dict:
    """Advertised channels and decoded messages of each, until ``enough`` signals and the arm moved."""
    async with websockets.connect(f'ws://127.0.0.1:{port}', subprotocols=['foxglove.sdk.v1'],
                                  max_size=None) as ws:
        channels: dict[int, dict] = {}
        while not {'/tf', '/furuta/scene', '/furuta/signals'} <= {c['topic'] for c in channels.values()}:
            message = json.loads(await asyncio.wait_for(ws.recv(), timeout_s))
            if message['op'] == 'advertise':
                channels.update({c['id']: c for c in message['channels']})
        ids = dict(enumerate(channels))  # subscription id -> channel id
        await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
            {'id': sid, 'channelId': cid} for sid, cid in ids.items()]}))
        received: dict[str, list] = {c['topic']: [] for c in channels.values()}
        types = {c['id']: message_types(base64.b64decode(c['schema'])) for c in channels.values()
                 if c['encoding'] == 'protobuf'}
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout_s
        phis: list[float] = []
        while (len(phis) < enough or max(phis) - min(phis) < MOVED_RAD
               or len(received['/tf']) < len(received['/furuta/signals'])):
            data = await asyncio.wait_for(ws.recv(), max(0.1, deadline - loop.time()))
            if not isinstance(data, bytes):
                continue
            opcode, sid, log_time = struct.unpack_from('<BIQ', data)
            channel = channels[ids[sid]]
            payload = data[13:]
            if channel['encoding'] == 'json':
                value = json.loads(payload)
            else:
                value = decode(payload, channel['schemaName'], types[channel['id']])
            received[channel['topic']].append((log_time, value))
            if channel['topic'] == '/furuta/signals':
                phis.append(value['phi_rad'])
        return {'channels': list(channels.values()), 'received': received}


def view_port(lines: list[str], timeout_s: float) -> int:
    """The port `furuta view --port 0` says it serves on."""
    assert wait_for(lambda: any('ws://127.0.0.1:' in line for line in lines), timeout_s), lines
    return int(re.search(r'ws://127\.0\.0\.1:(\d+)', next(
        line for line in lines if 'ws://127.0.0.1:' in line)).group(1))


def quaternion_angle(q: dict, axis: str) -> float:
    """The turn [rad] of a quaternion about one axis (zero fields are left out of protobuf)."""
    return 2.0 * math.atan2(q.get(axis, 0.0), q.get('w', 0.0))


def test_joint_states_and_the_foxglove_view_show_the_states_the_plant_published(
        ros_env: dict[str, str], tmp_path: pathlib.Path) -> None:
    """/joint_states and the view's /tf, /furuta/scene, /furuta/signals are the bag's states.

    Exact equality by stamp: both display paths copy the plant's doubles (CDR, then protobuf or
    JSON, which writes a double's shortest round-trip text). The joint names are the URDF's;
    /joint_states comes at most at its 50 Hz timer (it publishes on a new state only); both are
    watched from the window's START until the arm has moved 0.1 rad, so a view that froze or
    swapped φ and θ fails.
    """
    import rclpy
    from sensor_msgs.msg import JointState

    bag = tmp_path / 'bag'
    graph = launch(ros_env, tmp_path / 'logs', 'furuta_bench', 'bench.launch.yaml', 'lockstep:=true',
                   'joint_states:=true', 'cycles:=[step]', 'schemes:=[none]', 'duration_s:=6.0',
                   'settle_s:=0.5', f'record_bag:={bag}')
    view = subprocess.Popen([str(FURUTA), 'view', '--port', '0'], env=ros_env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    graph_lines, view_lines = read_lines_in_background(graph.stdout), read_lines_in_background(view.stdout)
    rclpy.init(domain_id=int(ros_env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('test_display')
    joint_states: list[tuple[float, JointState]] = []
    node.create_subscription(JointState, '/joint_states',
                             lambda m: joint_states.append((node.get_clock().now().nanoseconds, m)), 100)
    try:
        port = view_port(view_lines, 60)
        # from the window's start on, every state shown is in the bag (its recorder started before)
        assert spin_until(node, lambda: any('START step' in line for line in graph_lines), 120), \
            graph_lines[-30:]
        watched_from_ns = node.get_clock().now().nanoseconds
        result: dict = {}
        client = threading.Thread(
            target=lambda: result.update(asyncio.run(collect_channels(port, ENOUGH, 120))))
        client.start()
        def watched() -> list[float]:
            return [m.position[0] for t, m in joint_states if t >= watched_from_ns]
        assert spin_until(node, lambda: len(watched()) >= ENOUGH and np.ptp(watched()) > MOVED_RAD, 120), (
            graph_lines[-30:], view_lines)
        node.destroy_node()
        client.join(timeout=130)
        assert 'received' in result, (view_lines, graph_lines[-30:])
        code = graph.wait(timeout=240)  # the bench's plan ends the launch
        assert code == 0, graph_lines[-40:]
        os.killpg(view.pid, signal.SIGINT)
        assert view.wait(timeout=30) == 0, view_lines
    finally:
        rclpy.try_shutdown()
        for proc in (graph, view):
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
    assert sorted(started_pids(graph_lines)) == ['bench', 'controller', 'friction_estimator',
                                                 'joint_states', 'observer', 'plant_sim']
    assert not [p for ps in started_pids(graph_lines).values() for p in ps if alive(p)]

    recorded = bagread.read_bag(bag)
    stamps, states = bagread.furuta_states(recorded.topics['/furuta/measured_state'])
    by_stamp = {int(t): x for t, x in zip(stamps, states, strict=True)}

    robot = urdf.Robot.from_xml_file(str(pathlib.Path(get_package_share_directory('furuta_bench'))
                                         / 'urdf/furuta_pendulum.urdf'))

    # /joint_states: the URDF's joints, positions and velocities of a recorded state, at its stamp
    shown = [m for t, m in joint_states if t >= watched_from_ns]
    assert len(shown) >= ENOUGH
    for m in shown:
        assert list(m.name) == [j.name for j in robot.joints]
        x = by_stamp[m.header.stamp.sec * 10**9 + m.header.stamp.nanosec]
        assert list(m.position) == [x[0], x[2]] and list(m.velocity) == [x[1], x[3]]
    received = [t for t, _ in joint_states if t >= watched_from_ns]  # spun all along: as they came
    rate_hz = (len(received) - 1) / ((received[-1] - received[0]) * 1e-9)
    print(f'/joint_states: {len(received)} messages watched at {rate_hz:.1f} Hz (wall)')
    assert rate_hz <= 52.0  # a 50 Hz timer; slower on a busy machine is allowed

    # the view: its three channels, each pose a recorded state, the transforms the URDF's
    topics = {c['topic']: c for c in result['channels']}
    assert topics['/tf']['schemaName'] == 'foxglove.FrameTransforms'
    assert topics['/furuta/scene']['schemaName'] == 'foxglove.SceneUpdate'
    scene = result['received']['/furuta/scene']
    assert scene and {e['frame_id'] for e in scene[0][1]['entities']} == {link.name for link in robot.links}
    signals = dict(result['received']['/furuta/signals'])
    bag_torques = {topic: set(bagread.wrench_torques(recorded.topics[topic])[1].tolist())
                   for topic in ('/furuta/arm_torque', '/furuta/applied_torque')}
    come: dict[str, bool] = {}  # a sample not come yet is left out of the record, never made up
    phis = []
    for log_time, tf in result['received']['/tf']:
        x = by_stamp[log_time]
        arm, pendulum = tf['transforms']
        assert (arm['child_frame_id'], pendulum['child_frame_id']) == ('arm_link', 'pendulum_link')
        np.testing.assert_allclose(quaternion_angle(arm['rotation'], 'z'), x[0], atol=1e-12)
        np.testing.assert_allclose(quaternion_angle(pendulum['rotation'], 'x'), x[2], atol=1e-12)
        np.testing.assert_allclose(pendulum['translation']['x'],
                                   robot.joint_map['pendulum_joint'].origin.xyz[0])
        record = signals[log_time]
        assert (record['phi_rad'], record['theta_rad']) == (x[0], x[2])
        for key, topic in (('arm_torque_nm', '/furuta/arm_torque'),
                           ('applied_torque_nm', '/furuta/applied_torque'), ('friction_model', None)):
            # each twin is discovered on its own, so one may come after the first states; once come,
            # every later record has it, and it is a value the loop published
            assert key in record or not come.get(key), (key, log_time)
            come[key] = key in record
            if key in record:
                assert (record[key] == 'none') if topic is None else (record[key] in bag_torques[topic])
        phis.append(x[0])
    assert len(phis) >= ENOUGH
    assert all(come.values()) and len(come) == 3, come  # the last record has every signal
    print(f'view: {len(phis)} poses checked, φ from {min(phis):.3f} to {max(phis):.3f} rad')
    assert max(phis) - min(phis) > MOVED_RAD  # the step moved the arm while it was watched


def test_the_view_shows_a_played_bag(ros_env: dict[str, str], tmp_path: pathlib.Path) -> None:
    """`furuta bag play` sends the display twins too: the view shows a recorded step, pose by pose.

    A 1 kHz bag of a step on the runner, played in real time; every /tf the client gets is a
    recorded state at its stamp (exact, as above), 50 per second of the run.
    """
    src = bagio.write_tape(simulate(scenario=Scenario(duration=4.0).with_changes(**{'cycle.kind': 'step'})),
                           tmp_path / 'src', decimate=10)
    stamps, states = bagread.furuta_states(bagread.read_bag(src).topics['/furuta/measured_state'])
    by_stamp = {int(t): x for t, x in zip(stamps, states, strict=True)}
    view = subprocess.Popen([str(FURUTA), 'view', '--port', '0'], env=ros_env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    view_lines = read_lines_in_background(view.stdout)
    player = None
    try:
        port = view_port(view_lines, 60)
        result: dict = {}
        client = threading.Thread(
            target=lambda: result.update(asyncio.run(collect_channels(port, ENOUGH, 90))))
        client.start()
        player = subprocess.run([str(FURUTA), 'bag', 'play', str(src), '--topics', '/furuta/measured_state',
                                 '/furuta/applied_torque'], env=ros_env, capture_output=True, text=True,
                                timeout=90)
        client.join(timeout=100)
        assert player.returncode == 0, player.stderr
        assert 'received' in result, view_lines
        os.killpg(view.pid, signal.SIGINT)
        assert view.wait(timeout=30) == 0, view_lines
    finally:
        if view.poll() is None:
            os.killpg(view.pid, signal.SIGKILL)
    tf = result['received']['/tf']
    assert len(tf) >= ENOUGH
    phis = []
    for log_time, message in tf:
        x = by_stamp[log_time]  # a recorded state, at its stamp
        arm, pendulum = message['transforms']
        np.testing.assert_allclose(quaternion_angle(arm['rotation'], 'z'), x[0], atol=1e-12)
        np.testing.assert_allclose(quaternion_angle(pendulum['rotation'], 'x'), x[2], atol=1e-12)
        phis.append(x[0])
    spacing_ms = np.diff(sorted(set(t for t, _ in tf))) * 1e-6
    print(f'played bag in the view: {len(tf)} poses, stamps {np.median(spacing_ms):.0f} ms apart (median)')
    assert np.median(spacing_ms) == pytest.approx(20.0, abs=1.0)  # the twin's 50 Hz of stamp time
    assert max(phis) - min(phis) > MOVED_RAD
