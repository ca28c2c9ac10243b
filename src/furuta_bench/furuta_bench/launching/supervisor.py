"""The processes of a launch plan: started in order, watched, restarted or stopped as it says.

Each node runs as its own process in its own process group, its output prefixed with
``[label]`` (and written to ``<log_dir>/<label>.log``). A node that exits is reported with its
name and exit status; it is started again where ``respawn`` is true, and it ends the launch
where ``on_exit: shutdown`` (the loop nodes and the bench say so), as ``ros2 launch`` does. On
SIGINT or SIGTERM, or at such a shutdown, the others stop in reverse order: SIGINT, then SIGTERM
after ``sigterm_timeout``, then SIGKILL after ``sigkill_timeout``. No rclpy here.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import pathlib
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from typing import TextIO

from .description import NodeAction


@dataclasses.dataclass
class _Running:
    action: NodeAction
    proc: subprocess.Popen
    pump: threading.Thread
    restart_at: float | None = None
    reported: bool = False


def describe_exit(code: int) -> str:
    """'exit code 3' or 'killed by SIGKILL' for a Popen return code."""
    if code < 0:
        try:
            return f'killed by {signal.Signals(-code).name}'
        except ValueError:
            return f'killed by signal {-code}'
    return f'exit code {code}'


class Supervisor:
    """Run ``nodes`` until a shutdown; :meth:`run` returns the launch's exit code.

    Parameters
    ----------
    nodes : list of NodeAction
        In start order.
    resolve : callable
        ``resolve(package, executable)`` -> path of the executable (``furuta run``'s lookup).
    log_dir : path
        Where each node's output is also written.
    out : text stream
        Where the prefixed output and the launcher's reports go.
    """

    def __init__(self, nodes: list[NodeAction], *, resolve: Callable[[str, str], pathlib.Path],
                 log_dir: pathlib.Path, out: TextIO = sys.stdout,
                 env: dict[str, str] | None = None) -> None:
        self.nodes, self.resolve, self.log_dir, self.out = nodes, resolve, log_dir, out
        self.env = dict(os.environ if env is None else env)
        self._lock = threading.Lock()
        self._stop_requested: str | None = None
        self.running: list[_Running] = []

    def say(self, line: str) -> None:
        """One report line of the launcher."""
        with self._lock:
            self.out.write(f'[launch] {line}\n')
            self.out.flush()

    def _start(self, action: NodeAction) -> _Running:
        path = self.resolve(action.package, action.executable)
        proc = subprocess.Popen([str(path), *action.arguments()], env=self.env,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                start_new_session=True)
        log = open(self.log_dir / f'{action.label}.log', 'a')  # noqa: SIM115 - the pump closes it

        def pump() -> None:
            with log:
                for line in proc.stdout:
                    log.write(line)
                    log.flush()
                    if action.output != 'log':
                        with self._lock:
                            self.out.write(f'[{action.label}] {line}')
                            self.out.flush()

        thread = threading.Thread(target=pump, name=f'out-{action.label}', daemon=True)
        thread.start()
        self.say(f'{action.label} started (pid {proc.pid})')
        return _Running(action, proc, thread)

    def request_stop(self, reason: str) -> None:
        """Ask :meth:`run` to stop every node (safe from a signal handler)."""
        self._stop_requested = self._stop_requested or reason

    def run(self, *, poll_s: float = 0.1) -> int:
        """Start the nodes, supervise them, stop them; 0 unless a node failed or could not start."""
        self.log_dir.mkdir(parents=True, exist_ok=True)
        previous = {s: signal.signal(s, lambda num, _frame: self.request_stop(
            signal.Signals(num).name)) for s in (signal.SIGINT, signal.SIGTERM)}
        code = 0
        try:
            for action in self.nodes:
                if self._stop_requested:
                    break
                self.running.append(self._start(action))
            code = self._supervise(poll_s)
        except LookupError as exc:  # an executable that is not there: nothing is left running
            self.say(f'cannot start: {exc}')
            code = 1
        finally:
            self.stop_all()
            for s, handler in previous.items():
                signal.signal(s, handler)
        return code

    def _supervise(self, poll_s: float) -> int:
        failed = False
        while not self._stop_requested:
            time.sleep(poll_s)
            alive = 0
            for entry in self.running:
                if entry.restart_at is not None:
                    if time.monotonic() >= entry.restart_at:
                        self.say(f'respawning {entry.action.label}')
                        fresh = self._start(entry.action)
                        entry.proc, entry.pump, entry.restart_at = fresh.proc, fresh.pump, None
                    alive += 1
                    continue
                status = entry.proc.poll()
                if status is None:
                    alive += 1
                    continue
                if entry.reported:
                    continue
                entry.reported = True
                self.say(f'{entry.action.label} (pid {entry.proc.pid}) ended: {describe_exit(status)}')
                if entry.action.respawn:
                    entry.restart_at = time.monotonic() + entry.action.respawn_delay
                    entry.reported = False
                    alive += 1
                    continue
                failed |= status != 0  # a respawned node's failure is handled, not the launch's
                if entry.action.shutdown_on_exit:
                    self.request_stop(f'{entry.action.label} ended (on_exit: shutdown)')
            if alive == 0:
                self.request_stop('every node ended')
        self.say(f'shutting down: {self._stop_requested}')
        return 1 if failed else 0

    def stop_all(self) -> None:
        """Stop what still runs, in reverse start order: SIGINT, SIGTERM, SIGKILL."""
        for entry in reversed(self.running):
            proc = entry.proc
            for sig, wait_s in ((signal.SIGINT, entry.action.sigterm_timeout),
                                (signal.SIGTERM, entry.action.sigkill_timeout),
                                (signal.SIGKILL, None)):
                if proc.poll() is not None:
                    break
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, sig)
                try:
                    proc.wait(timeout=wait_s)
                except subprocess.TimeoutExpired:
                    self.say(f'{entry.action.label} did not stop on {sig.name} in {wait_s:.0f} s')
            if not entry.reported and proc.returncode is not None:  # how each one stopped
                entry.reported = True
                self.say(f'{entry.action.label} (pid {proc.pid}) ended: {describe_exit(proc.returncode)}')
            # the group may hold children of the node: none outlives the launch
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(proc.pid, signal.SIGKILL)
            entry.pump.join(timeout=2.0)
