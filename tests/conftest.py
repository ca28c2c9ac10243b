"""Shared fixtures of the workspace tests: the environment of env.sh and a DDS domain per test."""

from __future__ import annotations

import itertools
import os
import pathlib
from collections.abc import Iterator

import pytest

WORKSPACE = pathlib.Path(__file__).resolve().parents[1]
_domains = itertools.count()


def next_domain_id() -> int:
    """A ROS_DOMAIN_ID for one test: distinct within a run, spread over runs by the PID.

    Fast DDS maps domain d to UDP ports 7400 + 250 d + ...; ids up to 100 stay below 32768.
    """
    return 1 + (os.getpid() * 7 + next(_domains)) % 100


def files_in_use(root: str = '/dev/shm') -> set[str]:
    """Paths under ``root`` that a live process has mapped or open (what /proc shows us)."""
    used: set[str] = set()
    for proc in pathlib.Path('/proc').glob('[0-9]*'):
        try:
            maps = (proc / 'maps').read_text()
            used.update(line[line.index(root):].removesuffix(' (deleted)')
                        for line in maps.splitlines() if root in line)
            for fd in (proc / 'fd').iterdir():
                target = os.readlink(fd)
                if target.startswith(root):
                    used.add(target)
        except OSError:  # gone meanwhile, or not ours to read
            continue
    return used


def remove_stale_fastdds_segments(root: str = '/dev/shm') -> list[str]:
    """Remove the Fast DDS files under ``root`` that no live process has mapped or open.

    Segments, ports, their locks and mutexes; returns the names removed. A SIGKILLed process leaves
    its files behind, and Fast DDS (2.14) can hang for ever creating a participant that opens a port
    such a process left half made (a node that never started, stuck in C where SIGINT cannot reach
    it, after the loop-death tests; eProsima/Fast-DDS#5053, #5469). The test domains come round
    again from run to run, and with them those ports.
    """
    used = files_in_use(root)
    removed = []
    for path in pathlib.Path(root).glob('*fastrtps_*'):
        if str(path) not in used:
            try:
                path.unlink()
                removed.append(path.name)
            except OSError:  # another user's, or removed meanwhile
                pass
    return removed


@pytest.fixture
def ros_env() -> Iterator[dict[str, str]]:
    """Environment for a ROS child process: env.sh's variables and a domain of its own.

    Fast DDS files that no live process uses are removed first (remove_stale_fastdds_segments);
    a `furuta param` daemon started in that domain is stopped when the test ends.
    """
    remove_stale_fastdds_segments()
    env = dict(os.environ)
    env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)  # let the child bootstrap its library path
    env['ROS_DOMAIN_ID'] = str(next_domain_id())
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['PYTHONUNBUFFERED'] = '1'
    env['FURUTA_PARAM_DAEMON_IDLE_S'] = '120'  # and if the stop below misses it, not for long
    yield env
    from furuta_bench.cli import param_daemon
    param_daemon.stop(param_daemon.socket_path(env))


@pytest.fixture
def monitor(ros_env: dict[str, str]):
    """An rclpy node in the test process on the test's own domain (rclpy imported only here)."""
    rclpy = pytest.importorskip('rclpy')
    rclpy.init(domain_id=int(ros_env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('test_monitor')
    yield node
    node.destroy_node()
    rclpy.try_shutdown()


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark ``graph`` every test that starts ROS processes (it takes ``ros_env``).

    `make test` runs those one at a time, after the rest has run on every core: a node graph's
    timing is what they test, and a second test beside them would take its CPU.
    """
    for item in items:
        if 'ros_env' in getattr(item, 'fixturenames', ()):
            item.add_marker(pytest.mark.graph)
