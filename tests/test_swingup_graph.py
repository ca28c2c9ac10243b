"""Swing-up from rest on the lockstep node graph: plant_sim hanging still, the controller's swing_up mode."""

from __future__ import annotations

import math
import pathlib

import numpy as np
import pytest

pytest.importorskip('rclpy')

from furuta_bench.analysis.score import score_bag  # noqa: E402
from furuta_bench.bags import bagio, bagread  # noqa: E402
from furuta_bench.sim.graph_runs import bench_on_graph  # noqa: E402


@pytest.mark.parametrize('scheme', ['lugre_freidovich', 'lugre_observer_freidovich'])
def test_the_graph_swings_up_from_rest_catches_and_holds(ros_env: dict[str, str],
                                                         tmp_path: pathlib.Path, scheme: str) -> None:
    """θ = π at rest, 2π/4096 encoders: caught within 10 s, held, and the window after the catch.

    The bench waits for the controller's balance phase (``wait_for_catch``), settles 1 s, then a
    4 s zero window; the observer (5.3) gets no tracking error until the catch, told by the
    status. The fast runner catches these cases at 3.51 and 3.60 s; the graph at the same times.
    """
    bag = bench_on_graph(
        tmp_path / 'swing', cycles=['zero'], scheme=scheme, duration_s=4.0,
        settle_s=1.0, quantization_rad=2 * math.pi / 4096, env=ros_env,
        node_params={'plant_sim': {'initial_state': f'[0.0,0.0,{math.pi!r},0.0]'},
                     'controller': {'swing_up': 'true'}, 'bench': {'wait_for_catch': 'true'}})
    b = bagread.read_bag(bag)
    t, x = bagread.furuta_states(b.topics['/furuta/measured_state'])
    theta = np.arctan2(np.sin(x[:, 2]), np.cos(x[:, 2]))
    t = t * 1e-9  # lockstep stamps: simulated time since plant_sim started, hanging at rest
    outside = np.flatnonzero(np.abs(theta) >= 0.1)
    # the recorder joins when it has matched the topics, at 2-4 s of simulated time here, which
    # may be after the catch: the catch was at the last sample outside, or before the first
    catch_s = t[outside[-1]] if outside.size else t[0]
    assert catch_s < 10.0, catch_s  # caught within 10 s and held to the end
    assert np.max(np.abs(x[:, 0])) < 2.0
    (window,) = score_bag(bag)
    if outside.size:  # the recorder saw the swing-up: the window starts settle_s after the catch
        balance_s = t[np.flatnonzero(np.abs(theta) < 0.3)[0]]  # the controller's catch_angle
        assert window.start_s >= balance_s + 1.0 - 1e-3, (window.start_s, balance_s)
    in_window = (t >= window.start_s) & (t < window.end_s)
    assert np.max(np.abs(theta[in_window])) < 0.1
    assert window.cycle == 'zero' and window.Q11 < 0.05
    store = bagio.typestore()
    messages = [store.deserialize_cdr(raw, 'diagnostic_msgs/msg/DiagnosticArray')
                for raw in b.topics['/furuta/status'].raw()]
    phases = [kv.value for msg in messages for st in msg.status if 'controller' in st.name
              for kv in st.values if kv.key == 'phase']
    # the recorder may join /furuta/status after the catch: the phases before it are the cores'
    # tests' (test_control_loop); here, that the node reports one, and balance at the end
    assert phases and set(phases) <= {'excite', 'pump', 'balance'} and phases[-1] == 'balance'
