"""composed_graph: the plant (plant_sim or hw_bridge) and the three loop nodes in one process.

The same four nodes as their own executables (same names, topics, parameters and services:
``ros2 param set /friction_estimator model ...`` works alike), spun by one EventsExecutor in
one process. Fast DDS then delivers between them inside the process, without a shared-memory
hop and a thread switch per message; docs/graph_cost.md gives what that saves. Separate
processes stay a choice of their own (a node that dies takes only itself down); this one is for
a machine that cannot spare four processes' overhead. ``composed:=true`` of sim_graph, hw_graph
and bench launch files starts it.

    furuta run furuta_bench composed_graph [--plant sim|hw] --ros-args --params-file loop.yaml

Node parameters go in a parameters file with a section per node name; a ``-p name:=value``
applies to every node that declares ``name`` (sample_time, realtime_priority). ``use_sim_time``
reaches the controller alone, as in the separate lockstep graph: plant_sim publishes the /clock
(on it, it would wait for itself), observer and friction_estimator stamp what they publish with
the stamps of what they read and keep the wall clock for their status.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.utilities import remove_ros_args

from furuta_controller.controller_node import ControllerNode
from furuta_controller.observer_node import ObserverNode
from furuta_friction.friction_estimator_node import FrictionEstimatorNode
from furuta_hw_bridge.hw_bridge_node import HwBridgeNode
from furuta_plant_sim.plant_sim_node import PlantSimNode
from furuta_ros_support.ros_plumbing import spin_nodes


def on_wall_clock(node_class: type[Node]) -> Callable[[], Node]:
    """A factory of ``node_class`` whose ``use_sim_time`` is false whatever the process was given."""
    def build() -> Node:
        return node_class(parameter_overrides=[Parameter('use_sim_time', Parameter.Type.BOOL, False)])
    return build


#: the loop's nodes after the plant, in the order they are built (and destroyed in reverse)
LOOP = (on_wall_clock(ObserverNode), on_wall_clock(FrictionEstimatorNode), ControllerNode)
PLANTS = {'sim': on_wall_clock(PlantSimNode), 'hw': on_wall_clock(HwBridgeNode)}


def main(args: list[str] | None = None) -> None:
    """Console entry ``composed_graph``."""
    argv = sys.argv if args is None else args
    parser = argparse.ArgumentParser(prog='composed_graph', description=__doc__.split('\n\n')[0])
    parser.add_argument('--plant', choices=sorted(PLANTS), default='sim',
                        help='sim: plant_sim; hw: hw_bridge on the board\'s serial port')
    options = parser.parse_args(remove_ros_args(argv)[1:])
    spin_nodes((PLANTS[options.plant], *LOOP), argv)
