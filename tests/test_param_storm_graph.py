"""A parameter storm on the running lockstep loop: 1000 sets at 100 Hz from one in-process client.

Model switches over every model, valid friction parameter changes and bad values of each kind
(furuta_bench.faults.param_storm). The lockstep graph (plant_sim, friction_estimator,
controller) runs through it; what real-time scheduling makes of it is the benchmark's
(``python benchmarks/param_storm.py``, docs/benchmarks.md).
"""

from __future__ import annotations

import pathlib

import pytest

rclpy = pytest.importorskip('rclpy')

from graph import Graph  # noqa: E402

from furuta_bench.faults.param_storm import StormJudge, storm_plan  # noqa: E402
from furuta_bench.faults.storm_node import run_storm  # noqa: E402


def test_a_storm_of_parameter_sets_is_answered_and_the_loop_holds(ros_env: dict[str, str],
                                                                  tmp_path: pathlib.Path) -> None:
    """Every bad value refused naming itself, every valid one taken, every switch within bounds.

    The loop runs all along (states keep coming) and holds the pendulum: |θ| stays under 0.2 rad
    (it starts at 0.1 rad; a switch that kicked the estimate by its stiction level would not
    drop it either, which is why the bound is judged on the estimates themselves).
    """
    plan = storm_plan(1000, seed=17)
    judge = StormJudge()
    with Graph(ros_env, tmp_path) as graph:
        graph.start('furuta_plant_sim', 'plant_sim', 'clock_mode:=lockstep')
        graph.start('furuta_friction', 'friction_estimator')
        graph.start('furuta_controller', 'controller', 'use_sim_time:=true')
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=int(ros_env['ROS_DOMAIN_ID']))
        try:
            wall_s = run_storm(plan, judge, rate_hz=100.0, context=context, timeout_s=180.0)
        finally:
            rclpy.shutdown(context=context)
        logs = graph.logs()
    bad = sum(1 for c in plan if c.bad)
    print(f'storm: {len(plan)} calls in {wall_s:.1f} s, {judge.answers}, {judge.switches} switches '
          f'({judge.unseen_switches} unseen), largest |F|/bound {judge.largest_share:.3f}, '
          f'{judge.states_seen} states, largest |θ| {judge.largest_theta:.4f} rad')
    assert judge.failures == [], judge.failures[:10]
    assert judge.answers == {'accepted': len(plan) - bad, 'refused': bad}
    # two model calls within one stall of the loop are seen as one switch: 248-330 seen of 320
    assert judge.switches >= 150 and judge.unseen_switches == 0, logs  # depth 1000: nothing lost
    assert judge.states_seen > 1000 and judge.largest_theta < 0.2, logs
    assert 'Traceback' not in logs, logs
