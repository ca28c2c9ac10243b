"""friction_estimator node: any model of furuta_friction on the graph, switchable live.

Subscribes /furuta/measured_state or /furuta/estimated_state (``velocity_source``),
/furuta/reference and /furuta/arm_torque (the newest torque stamped before each state, taken
when the state comes: ros_newest_sample.NewestBefore); publishes /furuta/friction_estimate with
the stamp of the state it used. ``ros2 param set /friction_estimator model lugre_freidovich``
switches the model without a restart; the new model takes over the old one's internal state (a
dynamic model's z, or a static estimate clipped to the new stiction levels), so the output moves
to the new model's estimate without a transient of its own. Every friction parameter is a
parameter; invalid values are refused with a reason naming the parameter, and the running
estimator is not touched. /furuta/status (1 Hz): the forces in use (lugre_adaptive's adapted
ones, checked), which ``~/write_adapted`` (std_srvs/Trigger) writes to ``adapted_file``
(adaptation.AdaptedMemory says when a switch resumes them).
"""

from __future__ import annotations

from rclpy.node import Node
from std_srvs.srv import Trigger

from furuta_interfaces.msg import FrictionEstimate
from furuta_ros_support import cdr
from furuta_ros_support.references_by_stamp import ReferencesByStamp
from furuta_ros_support.ros_newest_sample import NewestBefore, input_reader_node
from furuta_ros_support.ros_plumbing import (
    CONTRACT_QOS,
    SAMPLE_QOS,
    ParameterSnapshot,
    RawPublisher,
    StatusPublisher,
    spin,
    subscribe_controller_phase,
    subscribe_raw,
)

from .adaptation import ArmInnovation, StatusValues, write_adapted
from .estimators import AdaptedMemory, load_kernels, make_estimator
from .ros_parameters import build_settings, parameter_specs


class FrictionEstimatorNode(Node):
    """Thin adapter: messages in, ``FrictionEstimator.step`` per state, estimate out."""

    def __init__(self, **node_options: object) -> None:
        super().__init__('friction_estimator', **node_options)
        self.settings = ParameterSnapshot(self, parameter_specs(), build_settings)
        self._active = self.settings.current
        load_kernels(self._active.params)  # before the first message, not during it
        self._estimator = make_estimator(self._active.model, self._active.params,
                                         self._active.sample_time)
        self._last_output = 0.0
        self._memory, self._status_values = AdaptedMemory(), StatusValues()
        self._status = StatusPublisher(self, 'friction_estimator', 'furuta')
        self.create_timer(1.0, lambda: self._status.publish([], self._status_values(self._estimator)))
        self.create_service(Trigger, '~/write_adapted', self._on_write_adapted)
        self._references = ReferencesByStamp()  # the one in force at each state's stamp
        self._pub = RawPublisher(self, FrictionEstimate, '/furuta/friction_estimate')
        self._state_subscriptions: list = []
        self._innovation = ArmInnovation()
        self._subscribe(self._active.velocity_source, self._active.model == 'lugre_adaptive')
        subscribe_raw(self, 'state', '/furuta/reference', self._references.add, CONTRACT_QOS)
        self._reader = input_reader_node(self)  # the torque is taken at each state, not dispatched
        self._torque = NewestBefore(self, self._reader, 'torque', '/furuta/arm_torque', field=1)
        # a swing-up has no reference to track: the closed-loop observers get no tracking error
        # until the controller balances (as on the runner; here the status's 10 Hz later)
        self._tracking = True
        subscribe_controller_phase(self, lambda phase: setattr(self, '_tracking', phase == 'balance'))

    def _subscribe(self, source: str, pairing: bool) -> None:
        """Listen to the velocity source's state, and to the other one only while adapting.

        lugre_adaptive's innovation pairs both; one message less per period otherwise.
        """
        for subscription in self._state_subscriptions:
            self.destroy_subscription(subscription)
        other = 'estimated' if source == 'measured' else 'measured'
        self._state_subscriptions = [subscribe_raw(self, 'state', f'/furuta/{source}_state',
                                                   lambda ns, x: self._on_state(ns, x, source),
                                                   SAMPLE_QOS)]
        if pairing:
            self._state_subscriptions.append(subscribe_raw(
                self, 'state', f'/furuta/{other}_state',
                lambda ns, x: self._innovation.add(other, ns, x[0]), SAMPLE_QOS))
        self._source, self._pairing = source, pairing

    def _on_write_adapted(self, request: Trigger.Request,
                          response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = write_adapted(self._estimator,
                                                           self._active.adapted_file)
        return response

    def _on_state(self, ns: int, x: tuple[float, float, float, float], source: str) -> None:
        phi, phi_dot = x[0], x[1]
        settings = self.settings.current  # read once per tick
        if settings.velocity_source != self._source:
            self._subscribe(settings.velocity_source, self._pairing)
            return
        if (settings.model == 'lugre_adaptive') != self._pairing:
            self._subscribe(settings.velocity_source, not self._pairing)
        if self._pairing:
            self._innovation.add(source, ns, phi)
        if settings is not self._active:
            new = make_estimator(settings.model, settings.params, settings.sample_time)
            self._memory.switch(self._estimator, self._last_output, new)
            if settings.model != self._active.model:  # not for each parameter change
                self.get_logger().info(f'friction model now {settings.model}')
            self._estimator, self._active = new, settings
        # the controller's torque without compensation, one period old (Fig. 3.5 signs by it)
        control = self._torque.value_before(ns) - self._last_output
        track, x_ref = (1.0 if self._tracking else 0.0), self._references.at(ns)
        torque = self._estimator.step(phi_dot, control=control,
                                      position_error=track * (phi - x_ref[0]),
                                      velocity_error=track * (phi_dot - x_ref[1]),
                                      position=phi, innovation=self._innovation.value)
        self._last_output = torque
        self._pub.publish(ns, cdr.encode_friction(ns, settings.model, torque, self._estimator.z,
                                                   phi_dot))

    def destroy_node(self) -> None:
        """Destroy the readers' node with this one."""
        self._reader.destroy_node()
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run furuta_friction friction_estimator``."""
    spin(FrictionEstimatorNode, args)
