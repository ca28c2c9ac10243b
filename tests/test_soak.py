"""A 1-minute run of the soak (``benchmarks/soak.py``): the bag is complete, every window scores.

The loop at 500 Hz in real time, as four processes and composed in one, with the bench cycling
and its recorder on. Asserted: the bag
holds every state and every applied torque plant_sim published over the recorded span (its own
period count says how many), it reads without a problem, and every planned window is scored;
memory was sampled for every process. Not asserted: missed periods and memory growth, which the
60-minute benchmark judges (timing on a shared 2-core machine is not a test's to judge).
"""

from __future__ import annotations

import math
import pathlib
import sys

import pytest

pytest.importorskip('rclpy')

from conftest import WORKSPACE  # noqa: E402

sys.path.insert(0, str(WORKSPACE / 'benchmarks'))
import soak  # noqa: E402

#: at 1 kHz the recorder (6000 messages a second into one Python process) fell over a second
#: behind on a loaded CI run and lost 844 of 100519 states, its writers' 1 s history overrun: a
#: test of the bag's completeness runs where the machine keeps up (the benchmark runs 1 kHz)
RATE_HZ = 500.0
LOOP_PROCESSES = {False: {'plant_sim', 'observer', 'friction_estimator', 'controller'},
                  True: {'composed_graph'}}  # by ``composed``


@pytest.mark.parametrize('composed', [False, True], ids=['four_processes', 'composed'])
def test_a_one_minute_soak_leaves_a_complete_bag_whose_windows_all_score(
        ros_env: dict[str, str], tmp_path: pathlib.Path, composed: bool) -> None:
    """Completeness and scoring from a short soak; its figures printed, not judged."""
    # memory and CPU from 30 s on: the benchmark's first minute is the whole of this run
    result = soak.run_soak(1.0, domain=int(ros_env['ROS_DOMAIN_ID']), workdir=tmp_path,
                           rate_hz=RATE_HZ, composed=composed, baseline_s=30.0)
    processes = LOOP_PROCESSES[composed] | {'bench', 'bench_recorder'}
    print(soak.report(result))
    assert not result.incomplete, soak.report(result)
    assert set(result.recorded) == {'/furuta/measured_state', '/furuta/applied_torque'}
    for topic, (in_bag, published) in result.recorded.items():
        # 1 min at up to 500 Hz, less what the plant's late timer skipped
        assert in_bag == published > 15_000, (topic, in_bag, published)
    assert result.windows_scored == result.windows_planned == 6
    assert result.composed is composed
    assert set(result.rss) == processes
    assert all(math.isfinite(growth) for _, _, growth in result.rss.values()), result.rss
    # the bench's default nice, inherited by the recorder it starts; the loop's nodes at 0
    assert result.nice == {name: 5 if name.startswith('bench') else 0 for name in processes}, result.nice
    assert set(result.sched) == processes and all(ran > 0 for ran, _ in result.sched.values()), result.sched
