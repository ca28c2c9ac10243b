"""The recorder as a child process of another node (the bench's ``record_bag``): start, stop.

A process of its own, so the bag stays crash-safe whatever happens to the node that started it;
stopped by SIGINT, which closes the bag as ``furuta bag record`` does on Ctrl-C.
"""

from __future__ import annotations

import signal
import subprocess
import sys


def reader_node_name(recorder_name: str) -> str:
    """The node that holds a recorder's subscriptions (hidden: it is taken by polls, never spun)."""
    return f'_{recorder_name}_reader'


def start_recorder(output: str, topics: list[str] | tuple[str, ...], node_name: str) -> subprocess.Popen:
    """``furuta bag record`` of ``topics`` into ``output`` as node ``node_name``, a child process."""
    return subprocess.Popen([sys.executable, '-m', 'furuta_bench.bags.recorder_node', '-o', output,
                             '--node-name', node_name, *topics])


def stop_recorder(process: subprocess.Popen | None, timeout_s: float = 20.0) -> None:
    """SIGINT the recorder and wait for it to close the bag (killed after ``timeout_s``)."""
    if process is not None and process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            process.kill()
