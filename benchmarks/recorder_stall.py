"""Benchmark: what a recorder stopped for a while loses, and whether it records on afterwards.

    . env.sh && python benchmarks/recorder_stall.py [STALL_S ...]    # 2.5 4 6: about 2 min

``benchmarks/loop_publisher.py`` publishes the loop's five 1 kHz topics with the loop writers' QoS
(PUBLISHER_QOS, 3 s of history), stamped by a period counter, and ``furuta bag record`` records
them. After 10 s the recorder is stopped (SIGSTOP) for STALL_S, as a loaded machine stops it for
seconds in the soak, continued, and stopped with SIGINT 12 s later. One publisher and recorder
pair per stall, one after the other on one ROS domain, as a user records again on the same graph.

Printed per stall and topic (all five recorded): the messages in the bag, those missing between
its first and last (a gap in the counted stamps), and how many were recorded from after the
stall: 0 there means the recorder stopped receiving for good.
"""

from __future__ import annotations

import os
import pathlib
import signal
import subprocess
import sys
import tempfile
import time

import loop_publisher
import numpy as np

from furuta_bench.bags import bagread

BEFORE_S, AFTER_S = 10.0, 12.0


def stall_once(stall_s: float, env: dict[str, str], bag: pathlib.Path) -> float:
    """Publisher and recorder; the recorder stopped for ``stall_s`` after BEFORE_S. When it resumed [s]."""
    publisher = subprocess.Popen([sys.executable, loop_publisher.__file__], env=env, start_new_session=True)
    topics = [topic for topic, _ in loop_publisher.TOPICS]
    recorder = subprocess.Popen([sys.executable, '-m', 'furuta_bench.bags.recorder_node', '-o', str(bag),
                                 *topics], env=env, start_new_session=True, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
    try:
        time.sleep(BEFORE_S)
        os.kill(recorder.pid, signal.SIGSTOP)
        time.sleep(stall_s)
        os.kill(recorder.pid, signal.SIGCONT)
        resumed = time.time()
        time.sleep(AFTER_S)
    finally:
        for proc in (recorder, publisher):
            os.killpg(proc.pid, signal.SIGCONT)
            os.killpg(proc.pid, signal.SIGINT)
            proc.wait(timeout=30)
    return resumed


def main() -> int:
    """Every stall in turn, each topic's figures printed."""
    stalls = [float(a) for a in sys.argv[1:]] or [2.5, 4.0, 6.0]
    env = dict(os.environ, ROS_DOMAIN_ID='88', ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    with tempfile.TemporaryDirectory(prefix='recorder_stall_') as tmp:
        for k, stall_s in enumerate(stalls):
            bag = pathlib.Path(tmp) / f'bag{k}'
            resumed = stall_once(stall_s, env, bag)
            got = bagread.read_bag(bag)
            figures = []
            for topic, stamps in loop_publisher.recorded_stamps(got).items():
                lost = int(np.sum(np.diff(stamps) // 1_000_000 - 1)) if len(stamps) > 1 else 0
                after = int(np.sum(got.topics[topic].times() > (resumed + 1.0) * 1e9))
                figures.append(f'{topic}: {len(stamps)} recorded, {lost} missing, '
                               f'{after} from 1 s after the stall')
            print(f'stall {k + 1}, {stall_s:g} s: ' + '; '.join(figures), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
