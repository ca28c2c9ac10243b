"""friction_estimator node: any model of furuta_friction on the graph, switchable live.

Subscribes /furuta/measured_state or /furuta/estimated_state (``velocity_source``),
/furuta/reference and /furuta/arm_torque; publishes /furuta/friction_estimate with the stamp of
the state it used. ``ros2 param set /friction_estimator model lugre_freidovich`` switches the model
without a restart; the new model takes over the old one's internal state (a dynamic model's z, or
a static estimate clipped to the new stiction levels), so the output moves to the new model's
estimate without a transient of its own. Every friction parameter is a parameter; invalid values
are refused with a reason naming the parameter, and the running estimator is not touched.
"""

from __future__ import annotations

import dataclasses

from rclpy.node import Node

from furuta_interfaces.msg import FrictionEstimate
from furuta_ros_support import cdr
from furuta_ros_support.references_by_stamp import ReferencesByStamp
from furuta_ros_support.ros_plumbing import (
    CONTRACT_QOS,
    REALTIME_PRIORITY,
    SAMPLE_QOS,
    ParameterSnapshot,
    ParamSpec,
    RawPublisher,
    spin,
    subscribe_controller_phase,
    subscribe_raw,
)

from .estimators import MODEL_NAMES, handover_state, load_kernels, make_estimator
from .params import FrictionParams


@dataclasses.dataclass(frozen=True)
class EstimatorSettings:
    """The immutable parameter snapshot of the node."""

    model: str
    sample_time: float
    velocity_source: str
    params: FrictionParams


def parameter_specs() -> list[ParamSpec]:
    """Every parameter of the node with its description and range."""
    defaults = FrictionParams()
    specs = [
        ParamSpec('model', 'none', 'friction model (furuta_friction.MODEL_NAMES)',
                  choices=MODEL_NAMES),
        ParamSpec('sample_time', 1e-3, 'estimator sample time T [s]: the graph period', 1e-5, 1.0),
        ParamSpec('velocity_source', 'measured', 'velocity the estimator uses',
                  choices=('measured', 'estimated')),
        REALTIME_PRIORITY,
    ]
    for field in dataclasses.fields(FrictionParams):
        specs.append(ParamSpec(field.name, getattr(defaults, field.name),
                               f'{field.name} (FrictionParams; rotational units, Table C.2 default)',
                               *FrictionParams.value_range(field.name)))
    return specs


def build_settings(values: dict) -> EstimatorSettings:
    """Snapshot from parameter values; the core refuses bad combinations by name."""
    friction = {f.name: float(values[f.name]) for f in dataclasses.fields(FrictionParams)}
    return EstimatorSettings(values['model'], float(values['sample_time']), values['velocity_source'],
                             FrictionParams(**friction))


class FrictionEstimatorNode(Node):
    """Thin adapter: messages in, ``FrictionEstimator.step`` per state, estimate out."""

    def __init__(self) -> None:
        super().__init__('friction_estimator')
        self.settings = ParameterSnapshot(self, parameter_specs(), build_settings)
        self._active = self.settings.current
        load_kernels(self._active.params)  # before the first message, not during it
        self._estimator = make_estimator(self._active.model, self._active.params,
                                         self._active.sample_time)
        self._last_output = 0.0
        self._references = ReferencesByStamp()  # the one in force at each state's stamp
        self._last_torque = 0.0
        self._pub = RawPublisher(self, FrictionEstimate, '/furuta/friction_estimate')
        self._state_subscription = None
        self._subscribe(self._active.velocity_source)
        subscribe_raw(self, 'state', '/furuta/reference', self._on_reference, CONTRACT_QOS)
        subscribe_raw(self, 'torque', '/furuta/arm_torque', self._on_torque, CONTRACT_QOS)
        # a swing-up has no reference to track: the closed-loop observers get no tracking error
        # until the controller balances (as on the runner; here the status's 10 Hz later)
        self._tracking = True
        subscribe_controller_phase(self, self._on_phase)

    def _subscribe(self, source: str) -> None:
        """Listen to the state topic of the velocity source only (one message less per period)."""
        if self._state_subscription is not None:
            self.destroy_subscription(self._state_subscription)
        topic = '/furuta/measured_state' if source == 'measured' else '/furuta/estimated_state'
        self._state_subscription = subscribe_raw(
            self, 'state', topic, lambda ns, x: self._on_state(ns, x, source), SAMPLE_QOS)
        self._source = source

    def _on_reference(self, ns: int, x: tuple[float, float, float, float]) -> None:
        self._references.add(ns, x)

    def _on_torque(self, ns: int, torque: float) -> None:
        self._last_torque = torque

    def _on_phase(self, phase: str) -> None:
        self._tracking = phase == 'balance'

    def _on_state(self, ns: int, x: tuple[float, float, float, float], source: str) -> None:
        phi, phi_dot = x[0], x[1]
        settings = self.settings.current  # read once per tick
        if settings.velocity_source != self._source:
            self._subscribe(settings.velocity_source)
            return
        if settings is not self._active:
            new = make_estimator(settings.model, settings.params, settings.sample_time)
            handover_state(self._estimator, self._last_output, new)
            if settings.model != self._active.model:  # not for each parameter change
                self.get_logger().info(f'friction model now {settings.model}')
            self._estimator, self._active = new, settings
        # the controller's torque without compensation, one period old (Fig. 3.5 signs by it)
        control = self._last_torque - self._last_output
        track, x_ref = (1.0 if self._tracking else 0.0), self._references.at(ns)
        torque = self._estimator.step(phi_dot, control=control,
                                      position_error=track * (phi - x_ref[0]),
                                      velocity_error=track * (phi_dot - x_ref[1]),
                                      position=phi)
        self._last_output = torque
        self._pub.publish(ns, cdr.encode_friction(ns, settings.model, torque, self._estimator.z,
                                                   phi_dot))


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run furuta_friction friction_estimator``."""
    spin(FrictionEstimatorNode, args)
