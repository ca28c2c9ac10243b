"""Real-time scheduling of a node's process (Linux SCHED_FIFO), what ros2_control does for its loop.

On a 2-core machine, four Python node processes at 1 kHz each spend about a third of a core on
message delivery; under the normal scheduler a node whose state has just arrived waits behind
the others, and 5-18 % of periods missed their command (benchmarks/bench_graph.py). With every
loop process at SCHED_FIFO the one whose message arrived runs at once: 0.1-0.2 % missed.

Every thread the process has is set (the DDS middleware's receive threads are where a message
arrives first); threads created later inherit the policy of their creator. Refusal by the OS
(an unprivileged user without an ``rtprio`` limit) is reported, never raised: the node runs on
with normal scheduling.
"""

from __future__ import annotations

import dataclasses
import gc
import os

#: highest SCHED_FIFO priority on Linux
MAX_PRIORITY = 99


@dataclasses.dataclass(frozen=True)
class SchedulingReport:
    """What :func:`set_fifo_priority` did."""

    priority: int
    threads: int
    refused: str | None = None

    def message(self) -> str:
        """One line for the node's log."""
        if self.refused:
            return (f'realtime_priority = {self.priority} refused by the OS ({self.refused}): '
                    'running with normal scheduling, expect missed periods under load; allow it '
                    'with an rtprio limit (/etc/security/limits.d) or run as root')
        if self.priority == 0:
            return f'normal scheduling (realtime_priority = 0) on {self.threads} threads'
        return f'SCHED_FIFO priority {self.priority} on {self.threads} threads'


def freeze_startup_objects() -> int:
    """Collect once, then exempt every live object from later collections (``gc.freeze``).

    A node process holds about 150 000 objects after its imports (numpy, scipy, python-control,
    numba's dispatchers, rclpy); a full collection scans them all and took 75 ms in the
    controller's process, a stall of 37 periods at 500 Hz that came whenever the collector's
    oldest generation filled. Frozen, they are never scanned again: the collections that remain
    see only what the loop itself allocated since. Call it once start-up is done.

    Returns
    -------
    int
        How many objects are now exempt.
    """
    gc.collect()
    gc.freeze()
    return gc.get_freeze_count()


def check_priority(priority: object) -> int:
    """``priority`` as an int in [0, 99], or ValueError naming the value."""
    if isinstance(priority, bool) or not isinstance(priority, int) or not 0 <= priority <= MAX_PRIORITY:
        raise ValueError(f'realtime_priority = {priority!r}: must be an integer in [0, {MAX_PRIORITY}] '
                         '(0: normal scheduling)')
    return priority


def process_threads() -> list[int]:
    """Thread ids of this process."""
    try:
        return sorted(int(t) for t in os.listdir('/proc/self/task'))
    except FileNotFoundError:  # not Linux
        return [os.getpid()]


def set_fifo_priority(priority: int) -> SchedulingReport:
    """Put every thread of this process at SCHED_FIFO ``priority`` (0: back to SCHED_OTHER).

    Parameters
    ----------
    priority : int
        1-99 for SCHED_FIFO, 0 for the normal time-sharing scheduler.

    Returns
    -------
    SchedulingReport
        The priority, how many threads were set, and the OS's reason if it refused. The first
        refusal stops the loop; Linux decides by user and limit, so it refuses the first thread.
    """
    priority = check_priority(priority)
    if not hasattr(os, 'sched_setscheduler'):
        return SchedulingReport(priority, 0, 'sched_setscheduler is not available on this OS')
    policy = os.SCHED_FIFO if priority else os.SCHED_OTHER
    done = 0
    for tid in process_threads():
        try:
            os.sched_setscheduler(tid, policy, os.sched_param(priority))
        except ProcessLookupError:
            continue  # the thread ended meanwhile
        except PermissionError as exc:
            return SchedulingReport(priority, done, exc.strerror or str(exc))
        done += 1
    return SchedulingReport(priority, done)
