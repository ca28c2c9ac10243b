"""NodeClock reads what the node's rclpy clock reads, on the system clock and on /clock."""

from __future__ import annotations

import os
import time

import pytest

rclpy = pytest.importorskip('rclpy')

from rclpy.parameter import Parameter  # noqa: E402
from rclpy.time import Time  # noqa: E402

from furuta_ros_support.ros_plumbing import NodeClock  # noqa: E402

#: a domain of this test process's own, above the graph tests' 1-100 (its nodes send nothing of use)
DOMAIN_ID = 101 + os.getpid() % 100


@pytest.fixture
def node():
    """A node of its own context (no discovery needed: nothing is sent)."""
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=DOMAIN_ID)
    node = rclpy.create_node('node_clock_test', context=context, start_parameter_services=False)
    yield node
    node.destroy_node()
    rclpy.shutdown(context=context)


def test_it_reads_the_system_clock_while_ros_time_is_off(node) -> None:
    """Between two reads of rclpy's clock, and of the system clock, as rclpy's is."""
    clock = NodeClock(node)
    before = node.get_clock().now().nanoseconds
    ours = clock.now_ns()
    after = node.get_clock().now().nanoseconds
    assert before <= ours <= after
    assert abs(ours - time.time_ns()) < 50_000_000


def test_it_follows_use_sim_time_set_on_and_off_while_it_runs(node) -> None:
    """use_sim_time on: the /clock time rclpy holds (set here as /clock would); off: the system clock."""
    clock = NodeClock(node)
    node.set_parameters([Parameter('use_sim_time', value=True)])
    node.get_clock().set_ros_time_override(Time(seconds=12, nanoseconds=345))
    assert clock.now_ns() == 12_000_000_345 == node.get_clock().now().nanoseconds
    node.set_parameters([Parameter('use_sim_time', value=False)])
    assert abs(clock.now_ns() - time.time_ns()) < 50_000_000


def test_a_node_started_on_sim_time_reads_ros_time_from_the_start() -> None:
    """Built after the node's clock was switched to ROS time (``-p use_sim_time:=true``)."""
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=DOMAIN_ID)
    node = rclpy.create_node('node_clock_sim', context=context, start_parameter_services=False,
                             parameter_overrides=[Parameter('use_sim_time', value=True)])
    try:
        clock = NodeClock(node)
        assert clock.now_ns() == 0  # no /clock yet
        node.get_clock().set_ros_time_override(Time(nanoseconds=7))
        assert clock.now_ns() == 7
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
