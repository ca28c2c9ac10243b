"""SCHED_FIFO for a node's process: what the OS reports after the call, and refusals."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

from furuta_ros_support import realtime


@pytest.mark.parametrize('bad', [-1, 100, 1.5, True, '50', None])
def test_a_bad_priority_is_refused_naming_the_parameter_and_value(bad: object) -> None:
    """Only integers 0-99 are priorities."""
    with pytest.raises(ValueError, match=f'realtime_priority = {bad!r}'):
        realtime.check_priority(bad)


CHILD = textwrap.dedent('''
    import json, os, sys, threading
    from furuta_ros_support import realtime
    stop = threading.Event()
    helpers = [threading.Thread(target=stop.wait) for _ in range(3)]  # as the DDS threads
    for t in helpers:
        t.start()
    report = realtime.set_fifo_priority(int(sys.argv[1]))
    tids = realtime.process_threads()
    late = []  # a thread started afterwards inherits the policy of its creator
    t = threading.Thread(target=lambda: late.append(os.sched_getscheduler(0)))
    t.start()
    t.join()
    stop.set()
    print(json.dumps({'threads': report.threads, 'refused': report.refused,
                      'policies': sorted({os.sched_getscheduler(t) for t in tids}),
                      'priorities': sorted({os.sched_getparam(t).sched_priority for t in tids}),
                      'late': late[0]}))
''')


def run_child(priority: int) -> dict:
    """Set ``priority`` in a fresh process (the test's own threads stay as they are)."""
    out = subprocess.run([sys.executable, '-c', CHILD, str(priority)], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


@pytest.mark.skipif(not hasattr(os, 'sched_setscheduler'), reason='Linux scheduling API')
def test_every_thread_gets_the_policy_or_the_refusal_is_reported() -> None:
    """The report is the truth, whichever this machine allows.

    Either every thread, later ones included, is at SCHED_FIFO 10, or the OS refused, the report
    says so and nothing changed.
    """
    got = run_child(10)
    if got['refused'] is None:
        assert got['threads'] >= 4  # main and three helpers
        assert got['policies'] == [os.SCHED_FIFO] and got['priorities'] == [10]
        assert got['late'] == os.SCHED_FIFO
    else:
        assert got['threads'] == 0 and got['policies'] == [os.SCHED_OTHER]
        assert got['late'] == os.SCHED_OTHER


@pytest.mark.skipif(not hasattr(os, 'sched_setscheduler'), reason='Linux scheduling API')
def test_priority_zero_is_normal_scheduling() -> None:
    """0 leaves (or puts) every thread on SCHED_OTHER, which any user may do."""
    got = run_child(0)
    assert got['refused'] is None and got['threads'] >= 4
    assert got['policies'] == [os.SCHED_OTHER] and got['late'] == os.SCHED_OTHER


def test_a_refusal_by_the_os_is_reported_not_raised(monkeypatch: pytest.MonkeyPatch) -> None:
    """An unprivileged user: the node runs on, and its log line says why and what to do."""
    def refuse(tid: int, policy: int, param: object) -> None:
        raise PermissionError(1, 'Operation not permitted')
    monkeypatch.setattr(os, 'sched_setscheduler', refuse, raising=False)
    report = realtime.set_fifo_priority(50)
    assert report.refused == 'Operation not permitted' and report.threads == 0
    assert 'realtime_priority = 50 refused' in report.message()
    assert 'rtprio' in report.message()
