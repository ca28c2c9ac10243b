"""`furuta topic list|echo|hz` and `furuta node list` on a running plant_sim, as ros2cli users expect."""

from __future__ import annotations

import re
import signal
import subprocess
import time

import yaml
from graph import FURUTA, Graph, wait_for_nodes

RATE_HZ = 250.0


def furuta(env: dict[str, str], *args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    """One `furuta` command in the test's domain."""
    return subprocess.run([str(FURUTA), *args], env=env, capture_output=True, text=True,
                          timeout=timeout)


def test_the_topic_and_node_tools_on_a_running_plant(ros_env, tmp_path) -> None:
    """Node list, topic list -t, echo --once of the status, hz of the state at its rate."""
    with Graph(ros_env, tmp_path) as graph:
        graph.start('furuta_plant_sim', 'plant_sim', f'rate_hz:={RATE_HZ}')
        assert wait_for_nodes(ros_env, {'plant_sim'}, 60), graph.logs()
        nodes = furuta(ros_env, 'node', 'list')
        assert nodes.returncode == 0, nodes.stderr
        assert '/plant_sim' in nodes.stdout.split() and '_furuta' not in nodes.stdout
        topics = furuta(ros_env, 'topic', 'list', '-t')
        assert '/furuta/measured_state [furuta_interfaces/msg/FurutaState]' in topics.stdout.splitlines()
        echo = furuta(ros_env, 'topic', 'echo', '/furuta/status', '--once')
        assert echo.returncode == 0, echo.stderr
        assert echo.stdout.endswith('---\n') and echo.stdout.count('---\n') == 1
        status = yaml.safe_load(echo.stdout.removesuffix('---\n'))
        assert status['status'][0]['name'] == 'plant_sim' and status['status'][0]['level'] == 0
        assert {v['key'] for v in status['status'][0]['values']} >= {'periods', 'missed'}
        hz = furuta(ros_env, 'topic', 'hz', '/furuta/measured_state', '--duration', '8')
        assert hz.returncode == 0, hz.stderr
        rates = [float(x) for x in re.findall(r'^average rate: ([\d.]+)$', hz.stdout, re.MULTILINE)]
        assert len(rates) >= 2, hz.stdout  # discovery may take a few of the 8 s
        assert re.search(r'^\tmin: [\d.]+s max: [\d.]+s std dev: [\d.]+s window: \d+$', hz.stdout,
                         re.MULTILINE), hz.stdout
        # the plant's timer at 250 Hz; a loaded 2-core machine misses some of its periods
        assert 0.6 * RATE_HZ < rates[-1] < 1.1 * RATE_HZ, hz.stdout


def test_echo_of_a_topic_nobody_publishes_waits(ros_env) -> None:
    """As ros2cli: it says the topic is not published yet and waits; Ctrl-C ends it with 0."""
    proc = subprocess.Popen([str(FURUTA), 'topic', 'echo', '/furuta/nobody_publishes'], env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(5.0)
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=15)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert out == ''
    assert 'WARNING: topic [/furuta/nobody_publishes] does not appear to be published yet' in err
