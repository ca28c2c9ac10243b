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


@pytest.fixture
def loop_input(context):
    """``loop_input(kind, topic, field, publish_on, cli_args)``: a loop node's NewestBefore and a publisher.

    The node (``observer``, with ``cli_args``) reads ``topic`` as ``kind`` through its reader node;
    the publisher writes on ``publish_on`` (``topic`` by default). Every node is destroyed after the
    test.
    """
    nodes = []

    def make(kind: str, topic: str, field: int, publish_on: str | None = None,
             cli_args: list[str] | None = None):
        msg_type = {'torque': WrenchStamped, 'friction': FrictionEstimate}[kind]
        node = rclpy.create_node('observer', context=context, cli_args=cli_args,
                                 start_parameter_services=False)
        reader = input_reader_node(node)
        publisher = rclpy.create_node('publisher', context=context, start_parameter_services=False)
        nodes.extend([publisher, reader, node])
        value = NewestBefore(node, reader, kind, topic, field=field)
        pub = publisher.create_publisher(msg_type, publish_on or topic, PUBLISHER_QOS)
        assert eventually(lambda: pub.get_subscription_count() > 0)
        return value, pub

    yield make
    for node in nodes:
        node.destroy_node()


def test_each_sample_gets_the_newest_value_stamped_before_it(loop_input) -> None:
    """Stamps 1, 2, 3 ms come before the sample of 3 ms: it gets 2 ms's; 3 ms's waits for the next."""
    torque, pub = loop_input('torque', '/furuta/arm_torque', 1)
    assert torque.value_before(5_000_000) == 0.0  # nothing came yet: the initial value
    for k, value in ((1, 0.1), (2, 0.2), (3, 0.3)):
        pub.publish(cdr.encode_torque(k * 1_000_000, value))
    assert eventually(lambda: torque.value_before(3_000_000) == 0.2)
    assert torque.value_before(3_000_000) == 0.2
    assert torque.value_before(4_000_000) == 0.3  # kept for the next sample
    assert torque.value_before(9_000_000) == 0.3  # none since: the one before


def test_stamps_that_start_again_drop_what_was_kept(loop_input) -> None:
    """A plant restarted in lockstep stamps from 0 again: the old timeline's values go."""
    torque, pub = loop_input('torque', '/furuta/arm_torque', 1)
    pub.publish(cdr.encode_torque(100_000_000, 1.0))
    pub.publish(cdr.encode_torque(200_000_000, 2.0))
    assert eventually(lambda: torque.value_before(150_000_000) == 1.0)
    pub.publish(cdr.encode_torque(5_000_000, -0.5))  # the restarted timeline
    assert eventually(lambda: torque.value_before(6_000_000) == -0.5)
    assert torque.value_before(300_000_000) == -0.5  # 200 ms's value was dropped


def test_a_payload_that_does_not_decode_is_skipped(loop_input) -> None:
    """Garbage on the topic is dropped with a warning; the next good value is taken."""
    torque, pub = loop_input('torque', '/furuta/arm_torque', 1)
    pub.publish(b'\x00\x01\x00\x00garbage')
    pub.publish(cdr.encode_torque(2_000_000, 0.7))
    assert eventually(lambda: torque.value_before(3_000_000) == 0.7)


def test_the_node_s_remapping_names_the_input(loop_input) -> None:
    """A launch file's ``-r /furuta/arm_torque:=...`` on the node applies to its reader too."""
    torque, pub = loop_input('torque', '/furuta/arm_torque', 1, '/rig2/arm_torque',
                             ['--ros-args', '-r', '/furuta/arm_torque:=/rig2/arm_torque'])
    pub.publish(cdr.encode_torque(1_000_000, 0.25))
    assert eventually(lambda: torque.value_before(2_000_000) == 0.25)


def test_a_friction_estimate_gives_its_torque(loop_input) -> None:
    """Field 2 of a FrictionEstimate is its torque [Nm]."""
    friction, pub = loop_input('friction', '/furuta/friction_estimate', 2)
    pub.publish(cdr.encode_friction(1_000_000, 'lugre', 0.031, -0.002, 1.5))
    assert eventually(lambda: friction.value_before(2_000_000) == 0.031)
