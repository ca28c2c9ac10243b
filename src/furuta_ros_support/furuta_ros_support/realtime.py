"""Scheduling of a node's process: real time for the loop, a lower share for what serves it.

Real time is Linux SCHED_FIFO, what ros2_control does for its loop; the lower share is a nice
value (the bench and its recorder, :func:`lower_priority`).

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
#: highest (weakest) nice value on Linux
MAX_NICE = 19
AUTOGROUP = '/proc/self/autogroup'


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


def _check_level(name: str, value: object, highest: int, zero: str) -> int:
    """``value`` as an int in [0, ``highest``], or ValueError naming ``name`` and the value."""
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= highest:
        raise ValueError(f'{name} = {value!r}: must be an integer in [0, {highest}] (0: {zero})')
    return value


def check_priority(priority: object) -> int:
    """``priority`` as an int in [0, 99], or ValueError naming the value."""
    return _check_level('realtime_priority', priority, MAX_PRIORITY, 'normal scheduling')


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


@dataclasses.dataclass(frozen=True)
class NiceReport:
    """What :func:`lower_priority` did."""

    nice: int
    threads: int
    session: bool  # the session's scheduling group was set too
    refused: str | None = None

    def message(self) -> str:
        """One line for the node's log."""
        if self.refused:
            return (f'nice = {self.nice} refused by the OS ({self.refused}): running at the '
                    'nice value it was started with')
        where = ' and its session\'s scheduling group' if self.session else ''
        return f'nice {self.nice} on {self.threads} threads{where}'


def check_nice(nice: object) -> int:
    """``nice`` as an int in [0, 19], or ValueError naming the value."""
    return _check_level('nice', nice, MAX_NICE, 'as the loop')


def lower_priority(nice: int, autogroup: str = AUTOGROUP) -> NiceReport:
    """Give this process ``nice``: a smaller share of the CPU than the loop's nodes when it is short.

    Linux's nice is per thread: every thread the process has is set, and a thread or process
    started later inherits its creator's (the bench's recorder). Under autogroup scheduling
    (``kernel.sched_autogroup_enabled``, on by default) the CPU is shared between sessions first,
    and a thread's nice weighs only against the threads of its own session; a process that leads
    its own session (as ``furuta launch`` and the benchmarks start every node) sets its session's
    group too (``/proc/self/autogroup``), so the weight holds against the loop's nodes beside it.
    Any user may raise a nice value; lowering one needs privilege, and a refusal is reported.

    Parameters
    ----------
    nice : int
        0-19; each step is about 1.25 times less CPU against a process at 0 when both want it
        (weight 1024 at 0, 335 at 5, 110 at 10).
    autogroup : str
        The session group's control file (for tests).

    Returns
    -------
    NiceReport
        The value, how many threads were set, whether the session's group was, the OS's reason
        if it refused.
    """
    nice = check_nice(nice)
    done = 0
    try:
        for tid in process_threads():
            try:
                os.setpriority(os.PRIO_PROCESS, tid, nice)
            except ProcessLookupError:
                continue  # the thread ended meanwhile
            done += 1
        session = os.getsid(0) == os.getpid() and os.path.exists(autogroup)
        if session:
            with open(autogroup, 'w') as f:
                f.write(str(nice))
    except PermissionError as exc:
        return NiceReport(nice, done, False, exc.strerror or str(exc))
    return NiceReport(nice, done, session)
