"""lugre_adaptive on the node graph: adapted forces on /furuta/status, written to a file, resumed."""

from __future__ import annotations

import pathlib

import pytest
import yaml

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from graph import Graph, spin_until  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from furuta_friction.params import FrictionParams  # noqa: E402

NOMINAL = FrictionParams()
FORCES = ('F_c_pos', 'F_c_neg', 'F_s_pos', 'F_s_neg')


def test_adapted_forces_are_reported_written_and_resumed_after_a_switch(
        ros_env: dict[str, str], monitor, tmp_path: pathlib.Path) -> None:
    """The lockstep graph on a plant with 1.3x the nominal forces, the estimator adapting.

    The forces on /furuta/status rise from nominal; ``~/write_adapted`` writes a parameters file
    that rebuilds them; a switch to lugre_freidovich and back resumes from them, not nominal.
    """
    plant = tmp_path / 'plant.yaml'
    plant.write_text(yaml.safe_dump({'plant_friction': {
        k: v for k, v in NOMINAL.scaled_forces(1.3).as_dict().items() if k in FORCES}}))
    reports: list[dict[str, str]] = []
    monitor.create_subscription(DiagnosticArray, '/furuta/status', lambda m: reports.extend(
        {p.key: p.value for p in s.values} for s in m.status if s.name == 'friction_estimator'), 10)

    def ratio(values: dict[str, str], name: str) -> float:
        return float(values[name]) / getattr(NOMINAL, name)
    adapted = tmp_path / 'adapted.yaml'
    with Graph(ros_env, tmp_path) as graph:
        graph.start('furuta_plant_sim', 'plant_sim', 'clock_mode:=lockstep', f'params_file:={plant}')
        graph.start('furuta_controller', 'observer')
        graph.start('furuta_friction', 'friction_estimator', 'model:=lugre_adaptive',
                    f'adapted_file:={adapted}')
        graph.start('furuta_controller', 'controller', 'use_sim_time:=true')
        assert spin_until(monitor, lambda: bool(reports) and ratio(reports[-1], 'F_s_pos') > 1.05
                          and ratio(reports[-1], 'F_s_neg') > 1.05, 180), graph.logs()
        assert reports[-1]['model'] == 'lugre_adaptive' and 'eq. 1.5' in reports[-1]['checks']
        client = monitor.create_client(Trigger, '/friction_estimator/write_adapted')
        assert client.wait_for_service(timeout_sec=30)
        future = client.call_async(Trigger.Request())
        assert spin_until(monitor, future.done, 30) and future.result().success, future.result()
        values = yaml.safe_load(adapted.read_text())['friction_estimator']['ros__parameters']
        assert values.pop('model') == 'lugre_adaptive'
        written = FrictionParams.from_mapping(values)
        assert written.F_s_pos > 1.05 * NOMINAL.F_s_pos and written.sigma_0 == NOMINAL.sigma_0
        for model in ('lugre_freidovich', 'lugre_adaptive'):
            switched = graph.param('set', '/friction_estimator', 'model', model)
            assert switched.returncode == 0, switched.stderr
            reports.clear()
            assert spin_until(monitor, lambda m=model: bool(reports) and reports[-1]['model'] == m,
                              60), graph.logs()
        # resumed: at least what was written (the adaptation goes on), nowhere near nominal
        assert ratio(reports[-1], 'F_s_pos') > 0.99 * written.F_s_pos / NOMINAL.F_s_pos
