"""Publish the loop's five 1 kHz topics as the loop nodes do (their writers' QoS), until stopped.

Every period one measured and one estimated state, one friction estimate, one commanded and one
applied torque, all stamped ``n`` ms for the n-th period (counted, not read from a clock, so a
late tick shifts the times but never leaves a stamp out): a bag that lost a message has a gap
(:func:`recorded_stamps`).
"""

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node

from furuta_bench.bags import bagread
from furuta_interfaces.msg import FrictionEstimate, FurutaState
from furuta_ros_support import cdr
from furuta_ros_support.ros_plumbing import PUBLISHER_QOS, spin

TOPICS = (('/furuta/measured_state', FurutaState), ('/furuta/estimated_state', FurutaState),
          ('/furuta/friction_estimate', FrictionEstimate), ('/furuta/arm_torque', WrenchStamped),
          ('/furuta/applied_torque', WrenchStamped))
#: the stamps [ns] of a recorded topic, by its message type
STAMPS_OF = {FurutaState: bagread.furuta_states, WrenchStamped: bagread.wrench_torques,
             FrictionEstimate: bagread.friction_estimates}


def recorded_stamps(bag: bagread.Bag) -> dict[str, np.ndarray]:
    """Each topic's stamps in a bag of what this publisher sent, sorted."""
    return {topic: np.asarray(STAMPS_OF[msg_type](bag.topics[topic])[0]) for topic, msg_type in TOPICS}


class LoopPublisher(Node):
    """The five topics, one message each per 1 ms timer tick."""

    def __init__(self) -> None:
        super().__init__('loop_publisher')
        self._loop_writers = [(self.create_publisher(msg_type, topic, PUBLISHER_QOS), msg_type)
                            for topic, msg_type in TOPICS]
        self._period = 0
        self.create_timer(1e-3, self._tick)

    def _tick(self) -> None:
        self._period += 1
        ns = self._period * 1_000_000
        payloads = {FurutaState: cdr.encode_state(ns, (0.1, 0.2, 0.3, 0.4)),
                    WrenchStamped: cdr.encode_torque(ns, 0.5),
                    FrictionEstimate: cdr.encode_friction(ns, 'lugre', 0.01, 0.0, 0.0)}
        for publisher, msg_type in self._loop_writers:
            publisher.publish(payloads[msg_type])


if __name__ == '__main__':
    spin(LoopPublisher)
