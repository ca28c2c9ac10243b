"""NewestBefore: a loop input taken at the node's samples, the newest value stamped before each."""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterator

import pytest

rclpy = pytest.importorskip('rclpy')

from geometry_msgs.msg import WrenchStamped  # noqa: E402

from furuta_interfaces.msg import FrictionEstimate  # noqa: E402
from furuta_ros_support import cdr  # noqa: E402
from furuta_ros_support.ros_newest_sample import NewestBefore, input_reader_node  # noqa: E402
from furuta_ros_support.ros_plumbing import PUBLISHER_QOS  # noqa: E402

#: a domain of this test process's own, above the graph tests' 1-100; the nodes talk in-process
DOMAIN_ID = 101 + (os.getpid() + 50) % 100


@pytest.fixture
def context() -> Iterator[rclpy.Context]:
    """A context of its own, shut down after the test."""
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=DOMAIN_ID)
    yield context
    rclpy.shutdown(context=context)


def eventually(condition: Callable[[], bool], timeout_s: float = 10.0) -> bool:
    """True once ``condition()`` is (messages between two nodes of one process come in microseconds)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.01)
    return False


def torque_input(context: rclpy.Context, topic: str = '/furuta/arm_torque',
                 cli_args: list[str] | None = None):
    """A loop node with a NewestBefore of the torque, its reader node, and a publisher on ``topic``."""
    node = rclpy.create_node('observer', context=context, cli_args=cli_args, start_parameter_services=False)
    reader = input_reader_node(node)
    torque = NewestBefore(node, reader, 'torque', '/furuta/arm_torque', field=1)
    publisher = rclpy.create_node('controller', context=context, start_parameter_services=False)
    pub = publisher.create_publisher(WrenchStamped, topic, PUBLISHER_QOS)
    assert eventually(lambda: pub.get_subscription_count() > 0)
    return torque, pub, [publisher, reader, node]


def test_each_sample_gets_the_newest_value_stamped_before_it(context) -> None:
    """Stamps 1, 2, 3 ms come before the sample of 3 ms: it gets 2 ms's; 3 ms's waits for the next."""
    torque, pub, nodes = torque_input(context)
    try:
        assert torque.value_before(5_000_000) == 0.0  # nothing came yet: the initial value
        for k, value in ((1, 0.1), (2, 0.2), (3, 0.3)):
            pub.publish(cdr.encode_torque(k * 1_000_000, value))
        assert eventually(lambda: torque.value_before(3_000_000) == 0.2)
        assert torque.value_before(3_000_000) == 0.2
        assert torque.value_before(4_000_000) == 0.3  # kept for the next sample
        assert torque.value_before(9_000_000) == 0.3  # none since: the one before
    finally:
        for node in nodes:
            node.destroy_node()


def test_stamps_that_start_again_drop_what_was_kept(context) -> None:
    """A plant restarted in lockstep stamps from 0 again: the old timeline's values go."""
    torque, pub, nodes = torque_input(context)
    try:
        pub.publish(cdr.encode_torque(100_000_000, 1.0))
        pub.publish(cdr.encode_torque(200_000_000, 2.0))
        assert eventually(lambda: torque.value_before(150_000_000) == 1.0)
        pub.publish(cdr.encode_torque(5_000_000, -0.5))  # the restarted timeline
        assert eventually(lambda: torque.value_before(6_000_000) == -0.5)
        assert torque.value_before(300_000_000) == -0.5  # 200 ms's value was dropped
    finally:
        for node in nodes:
            node.destroy_node()


def test_a_payload_that_does_not_decode_is_skipped(context) -> None:
    """Garbage on the topic is dropped with a warning; the next good value is taken."""
    torque, pub, nodes = torque_input(context)
    try:
        pub.publish(b'\x00\x01\x00\x00garbage')
        pub.publish(cdr.encode_torque(2_000_000, 0.7))
        assert eventually(lambda: torque.value_before(3_000_000) == 0.7)
    finally:
        for node in nodes:
            node.destroy_node()


def test_the_node_s_remapping_names_the_input(context) -> None:
    """A launch file's ``-r /furuta/arm_torque:=...`` on the node applies to its reader too."""
    torque, pub, nodes = torque_input(context, '/rig2/arm_torque',
                                      ['--ros-args', '-r', '/furuta/arm_torque:=/rig2/arm_torque'])
    try:
        pub.publish(cdr.encode_torque(1_000_000, 0.25))
        assert eventually(lambda: torque.value_before(2_000_000) == 0.25)
    finally:
        for node in nodes:
            node.destroy_node()


def test_a_friction_estimate_gives_its_torque(context) -> None:
    """Field 2 of a FrictionEstimate is its torque [Nm]."""
    node = rclpy.create_node('observer', context=context, start_parameter_services=False)
    reader = input_reader_node(node)
    friction = NewestBefore(node, reader, 'friction', '/furuta/friction_estimate', field=2)
    publisher = rclpy.create_node('friction_estimator', context=context, start_parameter_services=False)
    pub = publisher.create_publisher(FrictionEstimate, '/furuta/friction_estimate', PUBLISHER_QOS)
    try:
        assert eventually(lambda: pub.get_subscription_count() > 0)
        pub.publish(cdr.encode_friction(1_000_000, 'lugre', 0.031, -0.002, 1.5))
        assert eventually(lambda: friction.value_before(2_000_000) == 0.031)
    finally:
        for n in (publisher, reader, node):
            n.destroy_node()
