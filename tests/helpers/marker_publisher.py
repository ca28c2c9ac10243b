"""Publish one START and one END on /furuta/cycle with the bench's QoS, then idle until stopped.

Both are published before any reader can exist; a recorder started afterwards must still get
them (transient local), as the bench relies on when its first START races the recorder's match.
"""

import rclpy
from rclpy.executors import ExternalShutdownException

from furuta_interfaces.msg import CycleMarker
from furuta_ros_support.ros_plumbing import MARKER_QOS, cycle_marker_message


def main() -> None:
    """Publish the pair, say so on stdout, spin until SIGINT."""
    rclpy.init()
    node = rclpy.create_node('marker_publisher')
    publisher = node.create_publisher(CycleMarker, '/furuta/cycle', MARKER_QOS)
    for event, stamp_ns in ((0, 1_000_000_000), (1, 3_000_000_000)):
        publisher.publish(cycle_marker_message(stamp_ns, event, 'zero', 'none', 0, 2.0))
    print('published', flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
