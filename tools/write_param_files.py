"""Write each node's parameters YAML (src/<pkg>/config/<node>.yaml) from its declarations.

Run after changing a node's parameters: ``. env.sh && python tools/write_param_files.py``;
tests/test_node_parameter_files.py fails while a file and its node disagree.
"""

from __future__ import annotations

import pathlib

import yaml

from furuta_bench.display.joint_state_node import SPECS as JOINT_STATES
from furuta_bench.sequencer import BENCH_SPECS as BENCH
from furuta_controller.observer_node import SPECS as OBSERVER
from furuta_controller.ros_parameters import SPECS as CONTROLLER
from furuta_friction.ros_parameters import parameter_specs
from furuta_hw_bridge.ros_parameters import SPECS as HW_BRIDGE
from furuta_plant_sim.plant_sim_node import SPECS as PLANT_SIM

SRC = pathlib.Path(__file__).resolve().parents[1] / 'src'
NODES = [('furuta_friction', 'friction_estimator', parameter_specs()),
         ('furuta_controller', 'controller', CONTROLLER),
         ('furuta_controller', 'observer', OBSERVER),
         ('furuta_plant_sim', 'plant_sim', PLANT_SIM),
         ('furuta_hw_bridge', 'hw_bridge', HW_BRIDGE),
         ('furuta_bench', 'bench', BENCH),
         ('furuta_bench', 'joint_states', JOINT_STATES)]


def main() -> None:
    """Write the seven files."""
    for package, node, specs in NODES:
        lines = [f'# Parameters of the {node} node, written by tools/write_param_files.py from its',
                 '# declarations (the defaults are the built-in ones):',
                 f'#   ros2 run {package} {node} --ros-args --params-file {node}.yaml',
                 f'{node}:', '  ros__parameters:']
        for s in specs:
            value = yaml.safe_dump(s.default, default_flow_style=True).strip()
            value = value.removesuffix('...').strip()
            bounds = (f' [{s.low} .. {s.high}]' if s.low is not None and s.high is not None
                      and not isinstance(s.default, (str, list)) else '')
            choices = f' one of: {", ".join(s.choices)}' if s.choices else ''
            lines.append(f'    {s.name}: {value}  # {s.description}{bounds}{choices}')
        path = SRC / package / 'config' / f'{node}.yaml'
        path.write_text('\n'.join(lines) + '\n')
        print(f'wrote {path.relative_to(SRC.parent)}')


if __name__ == '__main__':
    main()
