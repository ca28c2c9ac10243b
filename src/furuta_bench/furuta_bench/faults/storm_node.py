"""The storm's client: a node that sends a storm's calls at a fixed rate and feeds the judge.

One ``SetParameters`` call per storm entry to ``<target>/set_parameters``, sent on a timer at
``rate_hz`` whether or not the previous one has been answered (a storm does not wait); each
answer, and every /furuta/measured_state and /furuta/friction_estimate, goes to the
:class:`~furuta_bench.faults.param_storm.StormJudge`. :func:`run_storm` spins it in the
caller's process (rclpy initialised) until every call is answered.
"""

from __future__ import annotations

import time

import rclpy
from rcl_interfaces.srv import SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_parameters

from furuta_ros_support.ros_plumbing import SAMPLE_QOS, subscribe_raw

from .param_storm import StormCall, StormJudge


class StormNode(Node):
    """Sends ``calls`` to ``target`` at ``rate_hz``; ``judge`` hears the answers and the loop."""

    def __init__(self, calls: list[StormCall], judge: StormJudge, *, target: str = '/friction_estimator',
                 rate_hz: float = 100.0, context: rclpy.Context | None = None) -> None:
        super().__init__('param_storm', context=context)
        self.calls, self.judge = list(calls), judge
        self.sent = self.answered = 0
        self.pending: set[int] = set()  # indices of the calls sent and not yet answered
        # as deep as rclpy's parameter services (1000): with the default 10, a burst of calls
        # that the busy estimator had not yet acknowledged was dropped from the history
        self._client = self.create_client(SetParameters, f'{target}/set_parameters',
                                          qos_profile=qos_profile_parameters)
        # every sample: the judge needs the estimates on both sides of each switch
        subscribe_raw(self, 'state', '/furuta/measured_state', judge.on_state, SAMPLE_QOS)
        subscribe_raw(self, 'friction', '/furuta/friction_estimate', judge.on_estimate, SAMPLE_QOS)
        self._period_s = 1.0 / rate_hz
        self._timer = None

    def start(self, executor: SingleThreadedExecutor, timeout_s: float = 60.0) -> None:
        """Wait until the loop runs (estimates come) and the service answers; then one call a period.

        The service being ready means the requests reach it, not that its answers reach here:
        the first answer was lost that way (the server had not yet matched this client's
        response reader). So an empty set, which changes nothing, is sent until one is answered.
        """
        deadline = time.monotonic() + timeout_s
        while self.judge.estimates_seen == 0:
            executor.spin_once(timeout_sec=0.1)
            if time.monotonic() > deadline:
                raise TimeoutError(f'no /furuta/friction_estimate after {timeout_s} s: is the loop running?')
        if not self._client.wait_for_service(timeout_sec=timeout_s):
            raise TimeoutError(f'{self._client.srv_name}: no service after {timeout_s} s')
        while True:
            future = self._client.call_async(SetParameters.Request())
            executor.spin_until_future_complete(future, timeout_sec=0.5)
            if future.done():
                break
            if time.monotonic() > deadline:
                raise TimeoutError(f'{self._client.srv_name}: no answer after {timeout_s} s')
        self._timer = self.create_timer(self._period_s, self._send)

    def _send(self) -> None:
        if self.sent == len(self.calls):
            self._timer.cancel()
            return
        index, call = self.sent, self.calls[self.sent]
        self.sent += 1
        self.pending.add(index)
        self.judge.on_sent(call)
        message = Parameter(call.name, value=call.value).to_parameter_msg()
        request = SetParameters.Request(parameters=[message])

        def done(future) -> None:
            self.answered += 1
            self.pending.discard(index)
            response = future.result()
            result = response.results[0] if response and response.results else None
            self.judge.on_answer(index, call, bool(result and result.successful),
                                 result.reason if result else 'no answer', time.time_ns())
        self._client.call_async(request).add_done_callback(done)

    @property
    def done(self) -> bool:
        """Every call sent and answered."""
        return self.answered == len(self.calls)


def run_storm(calls: list[StormCall], judge: StormJudge, *, rate_hz: float = 100.0,
              target: str = '/friction_estimator', timeout_s: float = 120.0,
              context: rclpy.Context | None = None) -> float:
    """Send the storm and wait for every answer; its wall time [s].

    ``context``: an initialised rclpy context (default: the global one, ``rclpy.init()``).
    """
    node = StormNode(calls, judge, target=target, rate_hz=rate_hz, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        node.start(executor)
        started = time.monotonic()
        deadline = started + timeout_s
        while not node.done and time.monotonic() < deadline and rclpy.ok(context=context):
            executor.spin_once(timeout_sec=0.05)
        if not node.done:
            lost = ', '.join(f'#{i} {calls[i].name} = {calls[i].value!r}' for i in sorted(node.pending)[:5])
            raise TimeoutError(f'param storm: {node.answered} of {len(calls)} calls answered after '
                               f'{timeout_s} s; {node.sent - node.answered} sent and not answered: {lost}')
        return time.monotonic() - started
    finally:
        executor.remove_node(node)
        node.destroy_node()
