"""Peer process of the two-process interface test: publish or receive the contract's messages.

``python contract_peer.py publish`` publishes a FurutaState, a FrictionEstimate and a
WrenchStamped with known values until it is stopped; ``python contract_peer.py receive`` prints
one JSON line with the first message of each type it got, then exits.
"""

import json
import sys
import time

import rclpy
from contract_values import VALUES
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import ExternalShutdownException

from furuta_interfaces.msg import FrictionEstimate, FurutaState


def publish() -> None:
    """Publish the three messages every 20 ms."""
    node = rclpy.create_node('contract_publisher')
    pubs = (node.create_publisher(FurutaState, '/furuta/measured_state', 10),
            node.create_publisher(FrictionEstimate, '/furuta/friction_estimate', 10),
            node.create_publisher(WrenchStamped, '/furuta/arm_torque', 10))

    def tick() -> None:
        stamp = node.get_clock().now().to_msg()
        state = FurutaState(**VALUES['state'])
        state.header.stamp = stamp
        friction = FrictionEstimate(**VALUES['friction'])
        friction.header.stamp = stamp
        wrench = WrenchStamped()
        wrench.header.stamp = stamp
        wrench.wrench.torque.z = VALUES['torque_z']
        for pub, msg in zip(pubs, (state, friction, wrench), strict=True):
            pub.publish(msg)

    node.create_timer(0.02, tick)
    try:
        rclpy.spin(node)
    finally:
        node.destroy_node()


def receive() -> None:
    """Print the first message of each type as JSON and exit (or time out after 20 s)."""
    node = rclpy.create_node('contract_receiver')
    got: dict[str, object] = {}
    node.create_subscription(FurutaState, '/furuta/measured_state', lambda m: got.setdefault(
        'state', {k: getattr(m, k) for k in VALUES['state']}), 10)
    node.create_subscription(FrictionEstimate, '/furuta/friction_estimate', lambda m: got.setdefault(
        'friction', {k: getattr(m, k) for k in VALUES['friction']}), 10)
    node.create_subscription(WrenchStamped, '/furuta/arm_torque', lambda m: got.setdefault(
        'torque_z', m.wrench.torque.z), 10)
    deadline = time.monotonic() + 20.0
    while len(got) < 3 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    print(json.dumps(got), flush=True)
    node.destroy_node()


if __name__ == '__main__':
    rclpy.init()
    try:
        publish() if sys.argv[1] == 'publish' else receive()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()
