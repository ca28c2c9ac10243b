"""Every node's shipped parameters YAML names exactly its declared parameters, with the defaults."""

import pathlib

import pytest
import yaml
from ament_index_python.packages import get_package_share_directory

pytest.importorskip('rclpy')

from furuta_bench.display.joint_state_node import SPECS as JOINT_STATES
from furuta_bench.sequencer import BENCH_SPECS as BENCH
from furuta_controller.observer_node import SPECS as OBSERVER
from furuta_controller.ros_parameters import SPECS as CONTROLLER
from furuta_friction.ros_parameters import parameter_specs
from furuta_hw_bridge.ros_parameters import SPECS as HW_BRIDGE
from furuta_plant_sim.plant_sim_node import SPECS as PLANT_SIM


@pytest.mark.parametrize(('package', 'node', 'specs'), [
    ('furuta_friction', 'friction_estimator', parameter_specs()),
    ('furuta_controller', 'controller', CONTROLLER),
    ('furuta_controller', 'observer', OBSERVER),
    ('furuta_plant_sim', 'plant_sim', PLANT_SIM),
    ('furuta_hw_bridge', 'hw_bridge', HW_BRIDGE),
    ('furuta_bench', 'bench', BENCH),
    ('furuta_bench', 'joint_states', JOINT_STATES),
])
def test_parameter_file_matches_the_declarations(package: str, node: str, specs: list) -> None:
    """Installed share/<pkg>/config/<node>.yaml in ros__parameters form."""
    path = pathlib.Path(get_package_share_directory(package)) / 'config' / f'{node}.yaml'
    values = yaml.safe_load(path.read_text())[node]['ros__parameters']
    assert list(values) == [s.name for s in specs]
    for spec in specs:
        numeric = isinstance(spec.default, (int, float)) and not isinstance(spec.default, bool)
        assert values[spec.name] == (pytest.approx(spec.default) if numeric else spec.default), spec.name
        assert spec.description  # one declaration each, with a description
