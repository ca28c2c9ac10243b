"""joint_states node: /joint_states (sensor_msgs/JointState) at a display rate, off the loop's path.

For ``robot_state_publisher`` with the URDF of share/furuta_bench/urdf, and rviz2 or Foxglove on
top, on a stock Jazzy. At ``rate_hz`` (50) on the steady clock it takes the newest
/furuta/measured_state and /furuta/applied_torque (:class:`NewestSample`: no callback per loop
period) and publishes, stamped with the state's stamp (sim time in lockstep):

* ``name``: arm_joint, pendulum_joint (the URDF's joints);
* ``position``: φ, θ [rad] (θ = 0 upright, eq. 2.28); ``velocity``: φ̇, θ̇ [rad/s];
* ``effort``: the torque applied to the arm [Nm], 0 for the unactuated pendulum.

Nothing is published while no new state comes: the display keeps the last pose.
"""

from __future__ import annotations

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState

from furuta_bench.display.pendulum_geometry import JOINT_NAMES
from furuta_ros_support.parameter_spec import ParamSpec
from furuta_ros_support.ros_newest_sample import NewestSample, reader_node
from furuta_ros_support.ros_plumbing import declare_read_only, display_topic, set_stamp, spin

SPECS = (
    ParamSpec('rate_hz', 50.0, 'JointState messages per second (steady clock); read at start',
              1.0, 200.0, read_only=True),
    ParamSpec('state_topic', '/furuta/measured_state',
              'FurutaState topic shown (/furuta/estimated_state: the observer\'s)', read_only=True),
)


class JointStateNode(Node):
    """Adapter: the newest state and applied torque in, JointState out, at the display rate."""

    def __init__(self) -> None:
        super().__init__('joint_states')
        values = declare_read_only(self, SPECS)
        # the readers' node is never spun: they are taken on the timer (furuta_ros_support.ros_newest_sample)
        self._reader_node = reader_node('_joint_states_reader')
        self._state = NewestSample(self._reader_node, 'state', display_topic(values['state_topic']))
        self._torque = NewestSample(self._reader_node, 'torque', display_topic('/furuta/applied_torque'))
        self._pub = self.create_publisher(JointState, '/joint_states', 10)
        self.create_timer(1.0 / values['rate_hz'], self._tick,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _tick(self) -> None:
        taken = self._state.take()
        if taken is None:
            return
        ns, (phi, phi_dot, theta, theta_dot) = taken
        self._torque.take()
        torque = self._torque.latest[1] if self._torque.latest else 0.0
        msg = JointState(name=list(JOINT_NAMES), position=[phi, theta], velocity=[phi_dot, theta_dot],
                         effort=[torque, 0.0])
        set_stamp(msg.header, ns)
        self._pub.publish(msg)

    def destroy_node(self) -> None:
        """Destroy the readers' node with this one."""
        self._reader_node.destroy_node()
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    """Console entry ``joint_states``."""
    spin(JointStateNode, args)


if __name__ == '__main__':
    main()
