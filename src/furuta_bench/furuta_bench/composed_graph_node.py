"""composed_graph: plant_sim, observer, friction_estimator and controller in one process.

The same four nodes as their own executables (same names, topics, parameters and services:
``ros2 param set /friction_estimator model ...`` works alike), spun by one EventsExecutor in
one process. Fast DDS then delivers between them inside the process, without a shared-memory
hop and a thread switch per message; docs/graph_cost.md gives what that saves. Separate
processes stay the default graph (a node that dies takes only itself down); this is the option
beside it for a machine that cannot spare four processes' overhead.

    furuta run furuta_bench composed_graph --ros-args --params-file loop.yaml

Node parameters go in a parameters file with a section per node name; a ``-p name:=value``
applies to every node that declares ``name`` (use_sim_time, sample_time).
"""

from __future__ import annotations

from furuta_controller.controller_node import ControllerNode
from furuta_controller.observer_node import ObserverNode
from furuta_friction.friction_estimator_node import FrictionEstimatorNode
from furuta_plant_sim.plant_sim_node import PlantSimNode
from furuta_ros_support.ros_plumbing import spin_nodes

#: the loop's nodes in the order they are built (and destroyed in reverse)
NODES = (PlantSimNode, ObserverNode, FrictionEstimatorNode, ControllerNode)


def main(args: list[str] | None = None) -> None:
    """Console entry ``composed_graph``."""
    spin_nodes(NODES, args)
