"""`furuta param` through its daemon.

The same answers as from the command's own process, and a daemon that steps aside for a live
one, comes back after a crash, and goes away when idle or told to.
"""

from __future__ import annotations

import os
import pathlib
import signal
import subprocess
import sys

import pytest

pytest.importorskip('rclpy')

from graph import FURUTA, Graph, wait_for  # noqa: E402

from furuta_bench.cli import param_daemon  # noqa: E402


def param(env: dict[str, str], *args: str) -> tuple[int, str, str]:
    """`furuta param ARGS`: (exit code, stdout, stderr)."""
    out = subprocess.run([str(FURUTA), 'param', *args], env=env, capture_output=True, text=True,
                         timeout=120)
    return out.returncode, out.stdout, out.stderr


def daemon_pids(path: pathlib.Path) -> list[int]:
    """Pids of daemon processes serving ``path`` (from /proc)."""
    pids = []
    for proc in pathlib.Path('/proc').iterdir():
        if proc.name.isdigit():
            try:
                cmdline = (proc / 'cmdline').read_bytes().split(b'\0')
            except OSError:
                continue
            if b'furuta_bench.cli.param_daemon' in cmdline and str(path).encode() in cmdline:
                pids.append(int(proc.name))
    return pids


def test_the_daemon_answers_as_the_command_itself_would(ros_env: dict[str, str],
                                                        tmp_path: pathlib.Path) -> None:
    """get, set, a refused set, list, describe and an absent node: daemon and --no-daemon agree.

    A second daemon for the same graph steps aside; told to stop, the daemon goes; with no place
    for one, the command answers from its own process.
    """
    path = param_daemon.socket_path(ros_env)
    with Graph(ros_env, tmp_path) as graph:
        graph.start('furuta_friction', 'friction_estimator')
        assert param(ros_env, 'get', '/friction_estimator', 'model', '--timeout', '60') == (0, 'none\n', '')
        (pid,) = daemon_pids(path)  # the first call started it
        assert path.is_socket() and (path.stat().st_mode & 0o777) == 0o600
        calls = [('set', '/friction_estimator', 'model', 'lugre_freidovich'),
                 ('get', '/friction_estimator', 'model'),
                 ('set', '/friction_estimator', 'sigma_0', '-1'),
                 ('get', '/friction_estimator', 'sigma_0'),
                 ('list', '/friction_estimator'),
                 ('describe', '/friction_estimator', 'sigma_0'),
                 ('get', '/no_such_node', 'model', '--timeout', '1')]
        for call in calls:
            by_daemon = param(ros_env, *call)
            assert by_daemon == param(ros_env, *call, '--no-daemon'), call
        assert param(ros_env, 'get', '/friction_estimator', 'model')[1] == 'lugre_freidovich\n'
        code, _, err = param(ros_env, 'set', '/friction_estimator', 'sigma_0', '-1')
        assert code == 1 and 'sigma_0 = -1' in err
        assert daemon_pids(path) == [pid]  # one daemon served every call
        # a second daemon for the same graph finds the lock taken and leaves at once
        second = subprocess.run([sys.executable, '-m', 'furuta_bench.cli.param_daemon',
                                 str(path)], env=ros_env, capture_output=True, text=True, timeout=60)
        assert second.returncode == 0, second.stderr
        assert daemon_pids(path) == [pid] and param(ros_env, 'get', '/friction_estimator', 'model')[0] == 0
        assert param_daemon.stop(path)
        assert wait_for(lambda: not daemon_pids(path), 30) and not path.exists()
        # no place for a daemon's socket (XDG_RUNTIME_DIR missing): the command asks itself
        nowhere = {**ros_env, 'XDG_RUNTIME_DIR': str(tmp_path / 'missing')}
        assert param(nowhere, 'get', '/friction_estimator', 'model') == (0, 'lugre_freidovich\n', '')
        assert not daemon_pids(param_daemon.socket_path(nowhere))


def test_a_killed_daemon_is_replaced_and_an_idle_one_exits(ros_env: dict[str, str],
                                                          tmp_path: pathlib.Path) -> None:
    """SIGKILL leaves a stale socket: the next call starts a new daemon; idle, it goes away."""
    env = {**ros_env, param_daemon.IDLE_ENV: '5'}
    path = param_daemon.socket_path(env)
    with Graph(env, tmp_path) as graph:
        graph.start('furuta_friction', 'friction_estimator')
        assert param(env, 'get', '/friction_estimator', 'model', '--timeout', '60')[0] == 0
        (first,) = daemon_pids(path)
        os.kill(first, signal.SIGKILL)
        assert wait_for(lambda: not daemon_pids(path), 10) and path.exists()  # stale
        assert param(env, 'get', '/friction_estimator', 'model', '--timeout', '60') == (0, 'none\n', '')
        (second,) = daemon_pids(path)
        assert second != first
        # 5 s without a request: it exits by itself and takes its socket with it
        assert wait_for(lambda: not daemon_pids(path), 30) and not path.exists()

