"""SCHED_FIFO for a node's process: what the OS reports after the call, and refusals."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

from furuta_ros_support import realtime


@pytest.mark.parametrize(('check', 'name', 'bad'), [
    *[(realtime.check_priority, 'realtime_priority', bad) for bad in (-1, 100, 1.5, True, '50', None)],
    *[(realtime.check_nice, 'nice', bad) for bad in (-1, 20, 2.5, True, '5', None)]])
def test_a_bad_level_is_refused_naming_the_parameter_and_value(check, name: str, bad: object) -> None:
    """Only integers 0-99 are priorities, 0-19 nice values a process may take without privilege."""
    with pytest.raises(ValueError, match=f'{name} = {bad!r}'):
        check(bad)


#: a child's start: three helper threads stand in for the DDS threads
HELPERS = textwrap.dedent('''
    import json, os, subprocess, sys, threading
    from furuta_ros_support import realtime
    stop = threading.Event()
    helpers = [threading.Thread(target=stop.wait) for _ in range(3)]  # as the DDS threads
    for t in helpers:
        t.start()
''')

CHILD = HELPERS + textwrap.dedent('''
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


NICE_CHILD = HELPERS + textwrap.dedent('''
    report = realtime.lower_priority(int(sys.argv[1]))
    nices = sorted({os.getpriority(os.PRIO_PROCESS, t) for t in realtime.process_threads()})
    late = []  # a thread started afterwards inherits the value of its creator
    t = threading.Thread(target=lambda: late.append(os.getpriority(os.PRIO_PROCESS, 0)))
    t.start()
    t.join()
    child = subprocess.run([sys.executable, '-c', 'import os; print(os.getpriority(os.PRIO_PROCESS, 0))'],
                           capture_output=True, text=True, check=True)  # as the bench's recorder
    stop.set()
    group = open(realtime.AUTOGROUP).read() if os.path.exists(realtime.AUTOGROUP) else None
    print(json.dumps({'threads': report.threads, 'session': report.session, 'refused': report.refused,
                      'nices': nices, 'late': late[0], 'child': int(child.stdout), 'group': group}))
''')


@pytest.mark.skipif(not hasattr(os, 'setpriority'), reason='POSIX scheduling API')
@pytest.mark.parametrize('own_session', [True, False])
def test_every_thread_and_later_child_gets_the_nice_value(own_session: bool) -> None:
    """Every thread, a later one and a later child process run at the value.

    A session leader's scheduling group too (Linux autogroup); any other process leaves its
    session's group as it is.
    """
    out = subprocess.run([sys.executable, '-c', NICE_CHILD, '7'], capture_output=True, text=True,
                         timeout=60, start_new_session=own_session)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout)
    assert got['refused'] is None and got['threads'] >= 4
    assert got['nices'] == [7] and got['late'] == 7 and got['child'] == 7
    assert got['session'] == (own_session and got['group'] is not None)
    if got['session']:
        assert got['group'].split()[-2:] == ['nice', '7']
    elif got['group'] is not None:  # the test's own session: untouched
        assert got['group'] == open(realtime.AUTOGROUP).read()


def test_a_nice_refusal_by_the_os_is_reported_not_raised(monkeypatch: pytest.MonkeyPatch) -> None:
    """Lowering a value needs privilege: the node runs on at the value it had, and says so."""
    def refuse(which: int, who: int, value: int) -> None:
        raise PermissionError(13, 'Permission denied')
    monkeypatch.setattr(os, 'setpriority', refuse, raising=False)
    report = realtime.lower_priority(5)
    assert report.refused == 'Permission denied' and report.threads == 0 and not report.session
    assert 'nice = 5 refused' in report.message()
