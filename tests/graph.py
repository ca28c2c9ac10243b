"""Helpers of the node-graph tests: start nodes as processes, watch topics from the test."""

from __future__ import annotations

import os
import pathlib
import re
import signal
import subprocess
import threading
import time
from collections.abc import Callable

from conftest import WORKSPACE

FURUTA = WORKSPACE / '.venv' / 'bin' / 'furuta'


class Graph:
    """Node processes started with `furuta run`, stopped (SIGINT, then SIGKILL) on exit."""

    def __init__(self, env: dict[str, str], logdir: pathlib.Path) -> None:
        self.env = env
        self.logdir = logdir
        self.procs: list[subprocess.Popen] = []

    def start(self, package: str, executable: str, *params: str, log_name: str = '') -> subprocess.Popen:
        """Start ``package executable`` with ``-p`` parameters; its log is ``log_name or executable``.log."""
        args = [str(FURUTA), 'run', package, executable]
        if params:
            args += ['--ros-args'] + [x for p in params for x in ('-p', p)]
        log = open(self.logdir / f'{log_name or executable}.log', 'w')
        proc = subprocess.Popen(args, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)
        self.procs.append(proc)
        return proc

    def start_tool(self, package: str, executable: str, *args: str) -> subprocess.Popen:
        """Start a plain executable (no ROS arguments); its stdout is a pipe."""
        proc = subprocess.Popen([str(FURUTA), 'run', package, executable, *args], env=self.env,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                start_new_session=True)
        self.procs.append(proc)
        return proc

    def param(self, *args: str) -> subprocess.CompletedProcess:
        """`furuta param ...` from another process."""
        return subprocess.run([str(FURUTA), 'param', *args], env=self.env, capture_output=True,
                              text=True, timeout=60)

    def stop(self) -> None:
        """SIGINT every process group, then SIGKILL what is left."""
        for proc in self.procs:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
        deadline = time.monotonic() + 10
        for proc in self.procs:
            try:
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()

    def logs(self) -> str:
        """All node logs, for assertion messages."""
        return '\n'.join(f'--- {p.name}\n{p.read_text()[-2000:]}' for p in self.logdir.glob('*.log'))

    def __enter__(self) -> Graph:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def wait_for(condition, timeout_s: float) -> bool:
    """Poll ``condition`` every 0.1 s for up to ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.1)
    return condition()


def spin_until(node, condition: Callable[[], bool], timeout: float) -> bool:
    """Spin ``node`` until ``condition()`` or ``timeout`` seconds."""
    import rclpy
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
        if condition():
            return True
    return False


def read_lines_in_background(stream) -> list[str]:
    """Lines of ``stream`` (stripped) appended to the returned list by a daemon thread until EOF.

    Keeps a child's stdout pipe drained, so the child never blocks on a full pipe.
    """
    lines: list[str] = []

    def pump() -> None:
        for line in stream:
            lines.append(line.strip())

    threading.Thread(target=pump, daemon=True).start()
    return lines


def wait_for_nodes(env: dict[str, str], names: set[str], timeout_s: float) -> bool:
    """True once every node of ``names`` is on the graph: past its imports, spinning or about to.

    A signal before that meets Python's own handler mid-import (a KeyboardInterrupt traceback);
    a fixed sleep was not enough on a slow day (numba still importing after 10 s).
    """
    import rclpy
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('test_wait_for_nodes', context=context)
    try:
        if wait_for(lambda: names <= set(node.get_node_names()), timeout_s):
            return True
        missing = sorted(names - set(node.get_node_names()))
        print(f'wait_for_nodes: not on the graph after {timeout_s} s: {missing}')
        return False
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


def launch(env: dict[str, str], log_dir: pathlib.Path, *args: str) -> subprocess.Popen:
    """`furuta launch ARGS` with its output on a pipe, in a session of its own."""
    return subprocess.Popen([str(FURUTA), 'launch', *args, '--log-dir', str(log_dir)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)


def started_pids(lines: list[str]) -> dict[str, list[int]]:
    """Label -> pids, from the launcher's 'X started (pid N)' reports."""
    pids: dict[str, list[int]] = {}
    for line in lines:
        if match := re.fullmatch(r'\[launch\] (\S+) started \(pid (\d+)\)', line):
            pids.setdefault(match.group(1), []).append(int(match.group(2)))
    return pids


def alive(pid: int) -> bool:
    """True while a process of that pid exists."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True
