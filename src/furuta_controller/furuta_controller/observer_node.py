"""observer node: the high-gain observer (section 3.1.3) -> /furuta/estimated_state.

On each /furuta/measured_state it advances the estimate by one period with the previous sample's
angles and the previous control torque without compensation (arm_torque minus the friction
estimate of that sample, as the thesis feeds the observer: the newest of each stamped before the
new state, taken when it comes, ros_newest_sample.NewestBefore), then publishes the estimate with
the new state's stamp. The per-state choice measured/observed is the controller's (``observed``).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from rclpy.node import Node

from furuta_plant_sim.config import plant_of_params_file
from furuta_plant_sim.model import FurutaParams
from furuta_ros_support.ros_newest_sample import NewestBefore, input_reader_node
from furuta_ros_support.ros_plumbing import (
    REALTIME_PRIORITY,
    SAMPLE_QOS,
    ParameterSnapshot,
    ParamSpec,
    StatePublisher,
    spin,
    subscribe_raw,
)

from .observer import HighGainObserver, high_gain_matrix, load_kernels

SPECS = [
    ParamSpec('sample_time', 1e-3, 'observer period T [s] (the graph period)', 1e-5, 1.0),
    ParamSpec('roots_arm', [-1.0, -1.0], 'roots of s² + α1 s + α2 (Table C.2)'),
    ParamSpec('roots_pendulum', [-1.0, -1.0], 'roots of s² + β1 s + β2 (Table C.2)'),
    ParamSpec('eps_arm', 1e-2, 'ε1 of the arm chain', 1e-6, 10.0),
    ParamSpec('eps_pendulum', 1e-2, 'ε2 of the pendulum chain', 1e-6, 10.0),
    ParamSpec('params_file', '', "plant_sim's parameters file: the observer's model is its plant "
              '(empty: Table C.2)', read_only=True),
    REALTIME_PRIORITY,
]


#: the shortest interval between two log lines about measured jumps [s]
JUMP_LOG_EVERY_S = 1.0


@dataclasses.dataclass(frozen=True)
class ObserverSettings:
    """Parameter snapshot."""

    sample_time: float
    H: tuple
    plant: FurutaParams = dataclasses.field(default_factory=FurutaParams)


def build_settings(v: dict) -> ObserverSettings:
    """Gain matrix from the roots and ε, the model from ``params_file``; refusals name the parameter."""
    H = high_gain_matrix(tuple(v['roots_arm']), tuple(v['roots_pendulum']),
                         float(v['eps_arm']), float(v['eps_pendulum']))
    return ObserverSettings(float(v['sample_time']), tuple(map(tuple, H)),
                            plant_of_params_file(v.get('params_file', '')))


class ObserverNode(Node):
    """Thin adapter over HighGainObserver."""

    def __init__(self, **node_options: object) -> None:
        super().__init__('observer', **node_options)
        self.settings = ParameterSnapshot(self, SPECS, build_settings)
        load_kernels()  # numba's first call (0.12 s) before the first state, not on it
        self._observer: HighGainObserver | None = None
        self._built_from: ObserverSettings | None = None
        self._previous: tuple[float, float] | None = None
        self._pub = StatePublisher(self, '/furuta/estimated_state')
        subscribe_raw(self, 'state', '/furuta/measured_state', self._on_state, SAMPLE_QOS)
        # the previous sample's torque and estimate, taken at each state (no dispatch of their own)
        self._reader = input_reader_node(self)
        self._torque = NewestBefore(self, self._reader, 'torque', '/furuta/arm_torque', field=1)
        self._friction = NewestBefore(self, self._reader, 'friction', '/furuta/friction_estimate',
                                      field=2)

    def _on_state(self, ns: int, x: tuple[float, float, float, float]) -> None:
        phi, _, theta, _ = x
        s = self.settings.current
        # a new snapshot is a change of T or H (the snapshot is swapped only when values change):
        # compared by identity, not element by element on every state
        if self._observer is None or s is not self._built_from:
            # (re)start from the measured angles, velocities unknown (zero)
            self._observer = HighGainObserver(s.plant, s.sample_time, np.array(s.H),
                                              x0=(phi, 0.0, theta, 0.0))
            self._built_from = s
        elif self._previous is not None:
            control = self._torque.value_before(ns) - self._friction.value_before(ns)
            self._observer.update(*self._previous, control)
            if self._observer.restart_on_jump(phi, theta):
                # at most one line a second: an arm spinning away after a fall jumps every period,
                # and a line per period (24 MB of log in 20 min) loads the machine the loop runs on
                self.get_logger().warning(f'measured angles jumped to φ = {phi:.3f}, θ = {theta:.3f} rad: '
                                          f'estimate restarted there ({self._observer.restarts} so far)',
                                          throttle_duration_sec=JUMP_LOG_EVERY_S)
        self._previous = (phi, theta)
        self._pub.publish(ns, self._observer.x_hat)

    def destroy_node(self) -> None:
        """Destroy the readers' node with this one."""
        self._reader.destroy_node()
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run furuta_controller observer``."""
    spin(ObserverNode, args)
