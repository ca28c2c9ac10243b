"""``furuta view``: the running graph, live, in the Foxglove app over a localhost WebSocket.

Where neither robot_state_publisher nor rviz2 runs, this node does their part for the Foxglove
app (foxglove-sdk's WebSocket server, subprotocol ``foxglove.sdk.v1``, on 127.0.0.1 only). At
``rate_hz`` (50, steady clock) it takes the newest /furuta/measured_state, /furuta/arm_torque,
/furuta/applied_torque and /furuta/friction_estimate (:class:`NewestSample`: no callback per loop
period) and serves, stamped with the state's stamp (:mod:`furuta_bench.display.foxglove_messages`):

* ``/tf`` (foxglove.FrameTransforms): base_link → arm_link → pendulum_link;
* ``/furuta/scene`` (foxglove.SceneUpdate): the drawn bodies, again every second for a client
  that connects late;
* ``/furuta/signals`` (JSON): φ, θ, the commanded and applied torques, the friction estimate.

In the app: Open connection, ``ws://localhost:8765``; a 3D panel on base_link, a Plot panel on
``/furuta/signals.phi_rad`` and the others.
"""

from __future__ import annotations

import math
import time

import foxglove
from foxglove.channels import FrameTransformsChannel, SceneUpdateChannel
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from furuta_bench.display.foxglove_messages import (
    SIGNALS_SCHEMA,
    frame_transforms,
    scene_update,
    signals_record,
)
from furuta_bench.display.pendulum_geometry import PendulumGeometry
from furuta_ros_support.ros_newest_sample import NewestSample, reader_node
from furuta_ros_support.ros_plumbing import display_topic

SCENE_EVERY_S = 1.0  # the scene again for a client that connected since [s]
TOPICS = (('state', 'state', '/furuta/measured_state'), ('command', 'torque', '/furuta/arm_torque'),
          ('applied', 'torque', '/furuta/applied_torque'),
          ('friction', 'friction', '/furuta/friction_estimate'))


class FoxgloveViewNode(Node):
    """Adapter: the newest loop samples in, Foxglove channels out, at the display rate."""

    def __init__(self, *, port: int, rate_hz: float, geometry: PendulumGeometry | None = None) -> None:
        super().__init__('furuta_view')
        self.geometry = geometry or PendulumGeometry()
        # the readers' node is never spun: they are taken on the timer
        self._reader_node = reader_node('_furuta_view_reader')
        self._samples = {key: NewestSample(self._reader_node, kind, display_topic(topic))
                         for key, kind, topic in TOPICS}
        self.server = foxglove.start_server(name='furuta_ws', host='127.0.0.1', port=port)
        self._tf = FrameTransformsChannel('/tf')
        self._scene = SceneUpdateChannel('/furuta/scene')
        self._signals = foxglove.Channel('/furuta/signals', schema=SIGNALS_SCHEMA)
        self._scene_sent = -math.inf
        self.get_logger().info(f'Foxglove WebSocket on ws://127.0.0.1:{self.server.port} '
                               f'(channels /tf, /furuta/scene, /furuta/signals, {rate_hz:g} Hz)')
        self.create_timer(1.0 / rate_hz, self._tick, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _tick(self) -> None:
        for sample in self._samples.values():
            sample.take()
        state = self._samples['state'].latest
        if state is None:
            return
        ns, x = state
        if time.monotonic() - self._scene_sent >= SCENE_EVERY_S:
            self._scene.log(scene_update(self.geometry, ns), log_time=ns)
            self._scene_sent = time.monotonic()
        self._tf.log(frame_transforms(self.geometry, ns, x[0], x[2]), log_time=ns)
        self._signals.log(signals_record(ns, x, self._samples['command'].latest,
                                         self._samples['applied'].latest,
                                         self._samples['friction'].latest), log_time=ns)

    def destroy_node(self) -> None:
        """Stop the server and destroy the readers' node with this one."""
        self.server.stop()
        self._reader_node.destroy_node()
        super().destroy_node()
