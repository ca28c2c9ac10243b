"""Closing the loop on the lockstep node graph: plant_sim, friction_estimator, controller, bench, recorder."""

from __future__ import annotations

import pathlib

import pytest

pytest.importorskip('rclpy')

from furuta_bench.analysis.closeloop import close_the_loop  # noqa: E402
from furuta_bench.analysis.compensation import ESTIMATOR  # noqa: E402


def test_the_graph_finds_a_ripple_loads_it_into_the_estimator_and_q11_falls(
        ros_env: dict[str, str], tmp_path: pathlib.Path) -> None:
    """A 4 mNm, 12/rev ripple in plant_sim's effects, nobody told: found, compensated, scored.

    Every step on the graph: a 20 s chirp and a 20 s step recorded by the bench's recorder
    (angles quantised to 2π/4096, 1 kHz), the residual search on those bags, the extended model
    given to friction_estimator and controller with --params-file, 5 s cycles before and after.
    Measured with 20 s cycles: Q11 +3 to +16 % over the clean plant before, within 1 % after;
    with this one chirp the ripple came out 4.25 mNm at phase 1.02 rad.
    """
    result = close_the_loop(effects={'ripple_amplitude': 4e-3, 'ripple_harmonic': 12.0,
                                     'ripple_phase': 1.0},
                            out_dir=tmp_path, runner='graph', fit_chirps=1, cycle_s=5.0,
                            labels=('before', 'after'), env=ros_env)
    comp = result['extended_model']['compensation']
    assert comp and comp[0]['effect'] == 'torque_ripple' and comp[0]['part'] == ESTIMATOR, comp
    found = comp[0]['parameters']
    assert found['ripple_nm'] == pytest.approx(4e-3, rel=0.2)
    assert found['ripple_harmonic'] == 12.0
    assert abs((found['ripple_phase'] - 1.0 + 3.14159) % 6.28319 - 3.14159) < 0.3
    q = result['q11']
    assert sum(c['after'] for c in q.values()) < sum(c['before'] for c in q.values()), q
    assert q['zero']['after'] < q['zero']['before'], q
