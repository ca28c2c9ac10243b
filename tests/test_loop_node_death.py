"""A node of the real-time loop dies (SIGKILL) and comes back: what the others do, and the bag.

Two loops, each with a recorder of every topic beside it:

- plant_sim at 1 kHz (and at 250 Hz: the suite's, its nodes stopped by SIGTERM, a clean stop;
  on demand by SIGKILL too), observer, friction_estimator (LuGre), controller;
- device_emulator at 500 Hz behind a pty, hw_bridge, observer, friction_estimator, controller.

The controller waits for the estimate of each state (``friction_sync: same_stamp``), and the
estimator takes its velocity from the observer (``velocity_source: estimated``), so both are on
the controller's path. (Feeding the observer's velocities back to the controller as well,
``observed``, lost the pendulum after resets at 1 kHz under normal scheduling: answering every
second state, the controller mixed the reset state's angles with velocities the observer had
estimated before the reset.) plant_sim's loop runs with normal scheduling, as the README starts
it; the device's at SCHED_FIFO 50 (the observer 40, the emulator 60, as a device keeps its own
time) where the machine allows it, as its closed-loop test does. In turn the friction estimator, the observer
and the controller are killed and started again:

- estimator or observer killed: the controller latches a fault naming the input that stopped
  (the estimate), at the first measured state more than ``stale_periods`` = 10 periods after that input's last
  message (its log gives the input's age then, and the end of the controller's own stall when
  one deferred the verdict; asserted: within a period and ARRIVAL_JITTER_MS of the later);
- controller killed: plant_sim zeroes the torque after its watchdog's 10 periods (counted in
  the bag) and says so on /furuta/status; the emulated device zeroes its output at its first
  period more than 10 periods after the last command (its stdout says when) and hw_bridge says
  on /furuta/status that commands stopped;
- back: ``~/clear_fault`` is called, then the plant is put at its initial state (plant_sim's
  ``~/reset``, the emulator's SIGUSR1: simulation only; the observer restarts at the jump), and
  the loop holds the pendulum again;
- the recorder records all along, and its bag shows each dead node's gap from its kill.

The controller's ``stale_periods`` is 10 only from just before each kill until its fault: at 10
periods it also latched on the ordinary stalls of this 2-core machine (an estimate 10-20 ms
late: 2 of 4 start-ups at 500 Hz, and in 2 of 5 runs at 100 periods while a node restarted beside
the loop), so it holds the pendulum at its default (1000) in between.

In lockstep (the last test) a dead node stops simulated time with the loop, so the watchdogs,
which count simulated periods, have nothing to judge: there the loop is shown to stand still
while each node is dead and to run on from where it stopped once the node is back.
"""

from __future__ import annotations

import dataclasses
import os
import pathlib
import re
import signal
import subprocess
import time
from collections.abc import Callable

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

#: at the issue's rates (plant_sim 1 kHz, the device 500 Hz) on demand (``python -m pytest -m
#: realtime tests/test_loop_node_death.py``), not in ``make test``: on this 2-core machine a
#: stall of the loop makes a latch late (76.7 ms after the input's last against 21 ms, once in
#: the latest three 1 kHz runs) and Fast DDS's shared-memory transport misbehaves after a SIGKILL
#: (a service unanswered for 30 s, a hang; docs/node_graph.md). plant_sim's loop at 250 Hz,
#: where this machine keeps up, is in the suite with its nodes stopped by SIGTERM (a clean stop,
#: restarted alike); with SIGKILL on demand too: of 14 runs of it here, 5 failed on what Fast
#: DDS does after the kill (docs/node_graph.md: processes beside the dead one stalled up to
#: 1.02 s, a restarted estimator never received the observer's states, a recorder had a
#: restarted node's messages 21 s late or never).
ON_DEMAND = pytest.mark.realtime

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from graph import Graph, read_lines_in_background, wait_for_nodes  # noqa: E402
from rcl_interfaces.srv import GetParameters, SetParameters  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from furuta_bench.bags.bagread import friction_estimates, furuta_states, read_bag, wrench_torques  # noqa: E402
from furuta_controller.ros_parameters import SPECS as CONTROLLER_SPECS  # noqa: E402

#: [periods]; between the kills the controller's default (1000): a restarted node's start-up
#: beside the loop can stall plant_sim and the estimator for 500 ms at 1 kHz, and a shorter hold
#: latches again right after the clear and drops the pendulum
WATCHDOG, STALE_KILL = 10, 10
STALE_HOLD = next(spec.default for spec in CONTROLLER_SPECS if spec.name == 'stale_periods')
#: the latch comes with the first measured state more than STALE_KILL periods after the input's
#: last message: within a period of that, plus how late that state is itself (up to 6.5 ms in a
#: loaded CI run at 1 kHz, 2.6 ms on the device path; at 250 Hz in the suite's setting up to
#: 10.9 ms in 5 runs, so 20 there: a watchdog counting 16 periods instead of 10 still fails it)
ARRIVAL_JITTER_MS, SUITE_ARRIVAL_JITTER_MS = 10.0, 20.0
#: [s] right after a SIGKILL the processes beside the dead one can stall (Fast DDS 2.14's
#: shared-memory transport): plant_sim published 1 state in the second after an estimator's
#: kill once here, the controller judged nothing for 1024 ms in the same run
STALL_AFTER_KILL_S = 1.1
#: the plants' initial (and reset) θ [rad]: from 0.1 the LQ, saturated at u_max and fed the
#: observer's velocities, caught the pendulum at one reset and lost it at the next; and held:
#: |θ| stays below HELD_RAD afterwards (a pendulum that falls passes π/2)
THETA0, HELD_RAD = 0.05, 0.5
RT, RT_OBSERVER = 'realtime_priority:=50', 'realtime_priority:=40'
#: what each killed node publishes, and the input the controller then names: the estimate either
#: way, since the estimator takes its velocity from the observer (velocity_source: estimated)
TOPIC_OF = {'friction_estimator': '/furuta/friction_estimate', 'observer': '/furuta/estimated_state'}
NAMED = '/furuta/friction_estimate'


def loop_nodes(period_s: float, realtime: bool) -> dict[str, tuple[str, ...]]:
    """Observer, friction estimator and controller at ``period_s``: name -> start arguments."""
    t = f'sample_time:={period_s}'
    rt, rt_observer = (RT, RT_OBSERVER) if realtime else ('realtime_priority:=0',) * 2
    return {'observer': ('furuta_controller', 'observer', t, rt_observer),
            'friction_estimator': ('furuta_friction', 'friction_estimator', t, 'model:=lugre_freidovich',
                                   'velocity_source:=estimated', rt),
            'controller': ('furuta_controller', 'controller', t, f'stale_periods:={STALE_HOLD}',
                           'friction_sync:=same_stamp', rt)}


class Watcher:
    """The test's own node: /furuta/status (θ from the plant's), service calls.

    No subscription at the loop rate: this process runs with normal scheduling beside nodes at
    SCHED_FIFO, and one that fell behind 1 kHz of states would starve its own service calls.
    """

    def __init__(self, domain_id: int, plant: str) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node('test_node_death', context=self.context)
        self.plant = plant
        #: received (monotonic), node, level, message, values, stamped (the node's system time)
        self.statuses: list[tuple[float, str, int, str, dict[str, str], float]] = []
        self._clients: dict[str, object] = {}
        self.node.create_subscription(DiagnosticArray, '/furuta/status', self._on_status, 100)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _on_status(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            self.statuses.append((time.monotonic(), s.name, s.level, s.message,
                                  {kv.key: kv.value for kv in s.values},
                                  msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec))

    def spin(self, seconds: float) -> None:
        """Spin for ``seconds`` of wall time."""
        self.until(lambda: False, seconds)

    def until(self, condition, seconds: float) -> bool:
        """Spin until ``condition()`` holds, for up to ``seconds``."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.02)
            if condition():
                return True
        return False

    def latest(self, name: str) -> dict[str, str]:
        """The values of the newest status of node ``name`` (empty before the first)."""
        return next((s[4] for s in reversed(self.statuses) if s[1] == name), {})

    def published_after(self, name: str, wall_s: float) -> dict[str, str] | None:
        """The values of the first status of ``name`` stamped after ``wall_s`` (system time), if in."""
        return next((s[4] for s in self.statuses if s[1] == name and s[5] > wall_s), None)

    def error_since(self, name: str, since: float, text: str) -> bool:
        """True once ``name`` reported an ERROR containing ``text`` after ``since``."""
        return any(s[1] == name and s[0] > since and s[2] == DiagnosticStatus.ERROR and text in s[3]
                   for s in self.statuses)

    def _answer(self, srv_type, service: str, request, timeout_s: float = 30.0):
        """Call a service and return its response.

        One client per service, kept: a new client's first answer can be lost while its reader
        is still being matched, so a call unanswered after 2 s is sent again and whichever
        answer comes first is taken (every call here may be repeated: reset, clear, a set).
        """
        if service not in self._clients:
            self._clients[service] = self.node.create_client(srv_type, service)
        client = self._clients[service]
        assert client.wait_for_service(timeout_sec=timeout_s), service
        futures = []
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            futures.append(client.call_async(request))
            self.until(lambda: any(f.done() for f in futures), 2.0)
            done = [f for f in futures if f.done()]
            if done:
                return done[0].result()
        raise AssertionError(f'{service}: no answer to {len(futures)} calls in {timeout_s} s')

    def trigger(self, service: str) -> Trigger.Response:
        """Call a Trigger service (repeating one is harmless: reset, clear)."""
        return self._answer(Trigger, service, Trigger.Request())

    def until_answers(self, name: str) -> None:
        """Until node ``name`` answers a parameter query: a node started again is spinning.

        Not the graph's node names: a killed node's participant stays listed until its lease
        runs out, so its name is there before the new process has even imported rclpy.
        """
        self._answer(GetParameters, f'/{name}/get_parameters', GetParameters.Request(names=['use_sim_time']),
                     timeout_s=90.0)

    def probe_parameters(self) -> None:
        """An empty set of the controller's parameters, answered: the client is matched for the next."""
        self._answer(SetParameters, '/controller/set_parameters', SetParameters.Request())

    def set_stale_periods(self, periods: int) -> None:
        """The controller's ``stale_periods``, as ``ros2 param set`` does; asserted accepted."""
        value = Parameter('stale_periods', value=periods).to_parameter_msg()
        request = SetParameters.Request(parameters=[value])
        result = self._answer(SetParameters, '/controller/set_parameters', request).results[0]
        assert result.successful, result.reason

    def held(self, seconds: float) -> float:
        """Spin ``seconds``; the largest |θ| on the plant's status meanwhile (1-2 Hz) [rad].

        Spun on until one status has come (at most 5 s more): plant_sim's comes once a second of
        wall time, so a window of one second can fall between two (a fresh clone's graph pass got
        none in its 1.0 s).
        """
        since = time.monotonic()
        self.spin(seconds)

        def thetas() -> list[float]:
            return [abs(float(s[4]['theta'])) for s in self.statuses if s[1] == self.plant and s[0] > since]
        self.until(lambda: bool(thetas()), 5.0)
        assert thetas(), f'no {self.plant} status'
        return max(thetas())

    def close(self) -> None:
        """Destroy the node and shut its context down."""
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


#: an input's age at its latch and, when the controller stalled itself meanwhile, how long before
#: the latch that stall ended [ms] (the verdict waits for it: docs/node_graph.md)
Latch = tuple[float, float | None]


def latched_after_ms(log: pathlib.Path, topic: str) -> Latch:
    """The controller's log line of the latch for ``topic``: the input's age then, its stall [ms]."""
    found = re.findall(rf'no {re.escape(topic)} for {STALE_KILL} periods \(its last ([\d.]+) ms before'
                       r'(?:; stalled meanwhile: no verdict for [\d.]+ ms until ([\d.]+) ms before)?\)',
                       log.read_text())
    assert found, log.read_text()[-2000:]
    age, stall_until = found[-1]
    return float(age), float(stall_until) if stall_until else None


@dataclasses.dataclass
class Loop:
    """The loop under test: its processes by name, the controller's log, how to put the plant back.

    ``reset`` puts the plant at its initial state; ``until_released`` waits until a reset plant
    is in the loop's hands again (the emulator holds it for 500 commands; plant_sim at once).
    """

    graph: Graph
    watcher: Watcher
    period_s: float
    reset: Callable[[], None]
    until_released: Callable[[], None]
    realtime: bool
    procs: dict[str, subprocess.Popen] = dataclasses.field(default_factory=dict)
    controller_log: str = 'controller.log'
    #: how each node is stopped: SIGKILL (a crash), or SIGTERM (a clean stop: its participant
    #: leaves the graph and closes its Fast DDS shared-memory ports)
    stop_signal: int = signal.SIGKILL
    #: when each node was stopped and started again (system time [ns], the clock the real-time
    #: loop stamps with)
    killed_ns: dict[str, int] = dataclasses.field(default_factory=dict)
    restarted_ns: dict[str, int] = dataclasses.field(default_factory=dict)

    def nodes(self) -> dict[str, tuple[str, ...]]:
        """The start arguments of the observer, estimator and controller."""
        return loop_nodes(self.period_s, self.realtime)

    def start(self, tmp_path: pathlib.Path) -> None:
        """Observer, estimator, controller and a recorder of every topic."""
        self.procs = {name: self.graph.start(*args) for name, args in self.nodes().items()}
        self.procs['recorder'] = self.graph.start_tool('furuta_bench', 'recorder', '-o',
                                                       str(tmp_path / 'bag'))

    def back_up(self) -> str:
        """Clear the controller's fault, reset the plant, held again for 3 s; what was cleared.

        In this order: a latched controller still sends zero torque, and a reset plant_sim
        runs on with the first command that comes, so a reset before the clear lets the
        pendulum fall away under zero torque again while the clear is on its way.
        """
        cleared = self.watcher.trigger('/controller/clear_fault').message
        self.reset()
        self.until_released()
        assert self.watcher.held(3.0) < HELD_RAD, (cleared, self.graph.logs())
        return cleared

    def _stop(self, name: str) -> float:
        """Send ``name`` the stop signal; when, on the test's monotonic clock (its statuses')."""
        os.kill(self.procs[name].pid, self.stop_signal)
        self.killed_ns[name] = time.time_ns()
        return time.monotonic()

    def _start_again(self, name: str) -> None:
        """Once ``name`` has exited, start it again: until it answers, then a second's spin."""
        self.procs[name].wait(timeout=30)
        self.restarted_ns[name] = time.time_ns()
        self.procs[name] = self.graph.start(*self.nodes()[name], log_name=f'{name}_restarted')
        self.watcher.until_answers(name)
        self.watcher.spin(1.0)

    def kill_an_input(self, name: str) -> Latch:
        """Kill ``name`` (estimator or observer): the latch, the restart, held again.

        Returns the input's age at the latch from the controller's log, and its stall [ms].
        """
        watcher, graph = self.watcher, self.graph
        watcher.probe_parameters()
        watcher.set_stale_periods(STALE_KILL)
        killed = self._stop(name)
        fault = f'no {NAMED} for {STALE_KILL} periods'
        assert watcher.until(lambda: watcher.error_since('controller', killed, fault), 5), graph.logs()
        age_ms = latched_after_ms(graph.logdir / self.controller_log, NAMED)
        watcher.set_stale_periods(STALE_HOLD)
        watcher.spin(1.0)  # the pendulum falls under zero torque meanwhile
        self._start_again(name)
        assert fault in self.back_up()
        return age_ms

    def kill_the_controller(self, plant: str, zero_text: str) -> None:
        """Kill the controller: the plant's status says torque zero; restart, held again."""
        watcher = self.watcher
        killed = self._stop('controller')
        assert watcher.until(lambda: watcher.error_since(plant, killed, zero_text), 5), self.graph.logs()
        watcher.spin(1.0)
        self.controller_log = 'controller_restarted.log'
        self._start_again('controller')
        self.back_up()  # the clear: a start-up stall may have tripped the new controller


def assert_latched_in_time(latches: dict[str, Latch], period_s: float,
                           jitter_ms: float = ARRIVAL_JITTER_MS) -> None:
    """Each input's age at its latch: over STALE_KILL periods, within a period and the jitter after.

    After, that is, the later of the STALE_KILL periods and the end of the controller's own
    stall, when it stalled meanwhile: a process stalled judges nothing until it runs again and
    its queue drained (right after a SIGKILL beside it the controller's status, 10 Hz, was
    missing for 410 ms once here; once in a CI run the estimate was named 1001 ms after its last).
    """
    limit_ms = STALE_KILL * period_s * 1e3
    for name, (age, stall_until) in latches.items():
        judgeable = max(limit_ms, age - stall_until) if stall_until is not None else limit_ms
        # over the limit; the log rounds to 0.1 ms (40.0 for an age of 40.04 ms)
        assert limit_ms - 0.05 < age <= judgeable + period_s * 1e3 + jitter_ms, (name, latches)


def check_the_bag(tmp_path: pathlib.Path, period_s: float, loop: Loop) -> None:
    """Each dead input's gap in the bag, with the states recorded all through it.

    Dead from its stop to its restart (the latch, a 1 s spin, its exit: kill_an_input): its
    messages up to the stop and none after, the plant's states all through, but for the
    plant's own stall right after a SIGKILL (STALL_AFTER_KILL_S). How soon the bag has the
    restarted node's messages is printed, not asserted: after a SIGKILL, Fast DDS 2.14's
    shared-memory transport can keep the recorder from a restarted node's messages for long
    (eProsima/Fast-DDS#5469; a restarted observer's after 13.4 s once here, and a restarted
    controller's never in the 13 s left).
    """
    bag = read_bag(tmp_path / 'bag')
    assert bag.problems == [], bag.problems
    t_state, _ = furuta_states(bag.topics['/furuta/measured_state'])
    t_state = t_state[t_state > 0]  # the state plant_sim publishes as it starts is stamped 0
    for name, topic in TOPIC_OF.items():
        stamps = friction_estimates if topic == '/furuta/friction_estimate' else furuta_states
        t = np.sort(stamps(bag.topics[topic])[0])
        dead_from, dead_until = loop.killed_ns[name], loop.restarted_ns[name]
        before, after = t[t < dead_until], t[t > dead_until]
        # alive until its stop, and no more: its last message within 0.5 s of the signal (before
        # a SIGKILL, as the states it answers come late on a loaded machine; after a SIGTERM,
        # which ends its spin at the next callback, with states still queued), none after that
        assert before.size and abs(before[-1] - dead_from) < 500_000_000, \
            (topic, (before[-1:] - dead_from) * 1e-9)
        inside = np.count_nonzero((t_state > before[-1]) & (t_state < dead_until))
        # recorded through it (the plant's timer under normal scheduling ran at 48 % of the rate)
        stalled_s = STALL_AFTER_KILL_S if loop.stop_signal == signal.SIGKILL else 0.0
        assert inside > 0.25 * ((dead_until - before[-1]) * 1e-9 - stalled_s) / period_s, (topic, inside)
        print(f'{topic}: in the bag again {(after[0] - before[-1]) * 1e-9:.2f} s after its last'
              if after.size else f'{topic}: not in the bag after the restart of {name}')


@pytest.mark.parametrize(('rate_hz', 'jitter_ms', 'stop_signal'), [
    pytest.param(1000.0, ARRIVAL_JITTER_MS, signal.SIGKILL, marks=ON_DEMAND),
    pytest.param(250.0, SUITE_ARRIVAL_JITTER_MS, signal.SIGKILL, marks=ON_DEMAND),
    (250.0, SUITE_ARRIVAL_JITTER_MS, signal.SIGTERM)],
    ids=['1kHz', '250Hz', '250Hz-SIGTERM'])
def test_plant_sim_loop_survives_each_node_killed_in_turn(ros_env: dict[str, str], tmp_path: pathlib.Path,
                                                         rate_hz: float, jitter_ms: float,
                                                         stop_signal: int) -> None:
    """plant_sim at ``rate_hz``: estimator, observer, controller stopped, caught, named and recovered."""
    period = 1.0 / rate_hz
    watcher = Watcher(int(ros_env['ROS_DOMAIN_ID']), 'plant_sim')
    try:
        with Graph(ros_env, tmp_path) as graph:
            loop = Loop(graph, watcher, period,
                        reset=lambda: watcher.trigger('/plant_sim/reset'), until_released=lambda: None,
                        realtime=False, stop_signal=stop_signal)
            graph.start('furuta_plant_sim', 'plant_sim', f'rate_hz:={rate_hz}',
                        f'watchdog_periods:={WATCHDOG}', f'initial_state:=[0.0,0.0,{THETA0},0.0]')
            loop.start(tmp_path)
            assert wait_for_nodes(ros_env, {'plant_sim', *TOPIC_OF, 'controller', 'recorder'}, 90), \
                graph.logs()
            assert watcher.until(lambda: float(watcher.latest('plant_sim').get('periods', 0)) > 1000, 90), \
                graph.logs()
            loop.back_up()  # start clean: a start-up stall may have tripped a watchdog
            latches = {name: loop.kill_an_input(name) for name in TOPIC_OF}
            loop.kill_the_controller('plant_sim', 'torque zero')
            assert loop.procs['recorder'].poll() is None, graph.logs()  # recording all along
    finally:
        watcher.close()
    check_the_bag(tmp_path, period, loop)
    bag = read_bag(tmp_path / 'bag', topics=['/furuta/arm_torque', '/furuta/applied_torque'])
    t_cmd, u_cmd = wrench_torques(bag.topics['/furuta/arm_torque'])
    t_applied, applied = wrench_torques(bag.topics['/furuta/applied_torque'])
    # the controller's last command before it died (stamped with the state it answers; one
    # stopped by SIGTERM may answer a state or two after the signal)
    final = int(np.flatnonzero(t_cmd < loop.restarted_ns['controller'])[-1])
    zero_ns = t_applied[(t_applied > t_cmd[final]) & (applied == 0.0)][0]
    last = applied[t_applied < zero_ns][-1]  # the torque the plant held until it zeroed it
    # the dead controller's last command, or the one before it when the last died with the
    # process (a SIGKILL inside its publish: the recorder's reader had it, the plant's not)
    held_k = next((k for k in (final, final - 1) if u_cmd[k] == last), None)
    assert held_k is not None, (last, u_cmd[final - 1:final + 1])
    # the periods the plant applied that command before zeroing it (before it arrived, as late
    # as 5 periods after the state it answers, the plant applied the one before)
    applied_after = applied[(t_applied > t_cmd[held_k]) & (t_applied < zero_ns)]
    held = len(applied_after) - next((k + 1 for k in range(len(applied_after) - 1, -1, -1)
                                      if applied_after[k] != last), 0)
    print(f'latched (age, the end of a controller stall before it; ms): {latches}; '
          f'the plant held the dead controller\'s '
          f'{"last" if held_k == final else "last but one (its last was lost)"} command {held} '
          'periods, then zero')
    assert 0 < held <= WATCHDOG, (held, u_cmd[final - 1:final + 1], applied_after)
    assert_latched_in_time(latches, period, jitter_ms)


@ON_DEMAND
def test_device_loop_survives_each_node_killed_in_turn(ros_env: dict[str, str],
                                                      tmp_path: pathlib.Path) -> None:
    """device_emulator + hw_bridge at 500 Hz: the same kills, the device's own watchdog zeroing."""
    period, link = 0.002, tmp_path / 'tty'
    watcher = Watcher(int(ros_env['ROS_DOMAIN_ID']), 'hw_bridge')
    try:
        with Graph(ros_env, tmp_path) as graph:
            emulator = graph.start_tool('furuta_hw_bridge', 'device_emulator', '--rate', '500',
                                        '--theta0', str(THETA0), '--release-after', '500',
                                        '--watchdog', str(WATCHDOG * period), '--link', str(link),
                                        '--realtime-priority', '60')
            assert emulator.stdout.readline().startswith('/dev/pts/'), graph.logs()
            lines = read_lines_in_background(emulator.stdout)
            releases: list[int] = []

            def reset() -> None:  # the pendulum back up, held by the device until 500 more commands
                releases.append(lines.count('released'))
                os.kill(emulator.pid, signal.SIGUSR1)

            def until_released() -> None:
                released = watcher.until(lambda: lines.count('released') > releases[-1], 30)
                assert released, (lines, graph.logs())

            loop = Loop(graph, watcher, period, reset=reset, until_released=until_released, realtime=True)
            loop.start(tmp_path)
            graph.start('furuta_hw_bridge', 'hw_bridge', f'port:={link}', RT)
            assert wait_for_nodes(ros_env, {'hw_bridge', *TOPIC_OF, 'controller', 'recorder'}, 90), \
                graph.logs()
            assert watcher.until(lambda: 'released' in lines, 90), (lines, graph.logs())
            loop.back_up()
            latches = {name: loop.kill_an_input(name) for name in TOPIC_OF}
            before_kill = len(lines)
            loop.kill_the_controller('hw_bridge', 'no /furuta/arm_torque')
            assert loop.procs['recorder'].poll() is None, graph.logs()
    finally:
        watcher.close()
    zeroed = [float(m[1]) for x in lines[before_kill:] if (m := re.search(r'output zero ([\d.]+) ms', x))]
    check_the_bag(tmp_path, period, loop)
    print(f'latched (age, the end of a controller stall before it; ms): {latches}; '
          f'device output zero '
          f'{zeroed[:1]} ms after the dead controller\'s last command')
    # the first trip after the kill: the device's first period more than 10 periods after it
    assert zeroed and WATCHDOG * period * 1e3 - 0.5 < zeroed[0] <= (WATCHDOG + 1) * period * 1e3 + 0.5, lines
    assert_latched_in_time(latches, period)


def test_lockstep_loop_stops_while_a_node_is_dead_and_runs_on_from_where_it_stopped(
        ros_env: dict[str, str], tmp_path: pathlib.Path) -> None:
    """Lockstep: a dead node stops simulated time with the loop; started again, the loop runs on.

    plant_sim advances a period only on the command answering its state, and the controller's
    time is /clock, so while any node of the chain is dead no simulated time passes: no
    watchdog (each counts simulated periods) has anything to judge, and the pendulum stays where
    it was. In turn the estimator, the observer and the controller are killed (SIGKILL), left
    dead for 3.5 s and started again: plant_sim's period count stands still meanwhile (but for
    one period, below) and moves on after, the controller latches nothing, the pendulum is
    held, and the recorder's bag holds every period's state once, one period apart, and an
    estimate of each but those before the recorder matched an estimator's writer (below).
    """
    period_ns = 1_000_000
    watcher = Watcher(int(ros_env['ROS_DOMAIN_ID']), 'plant_sim')
    nodes = loop_nodes(period_ns * 1e-9, realtime=False)
    nodes['controller'] += ('use_sim_time:=true',)
    started = time.monotonic()

    def periods() -> int:
        return int(float(watcher.latest('plant_sim').get('periods', 0)))

    def periods_after(wall_s: float) -> int:
        """plant_sim's count in its first status stamped after ``wall_s``, whenever it arrives.

        By plant_sim's own clock (its status, 1 Hz of wall time): after a SIGKILL beside it a
        reader can get it over 0.5 s late (a run in which plant_sim's status of 17.06 s, 5515
        periods, had not reached this test at 17.57 s, which then took the one before, 5513).
        """
        assert watcher.until(lambda: watcher.published_after('plant_sim', wall_s) is not None, 30)
        return int(float(watcher.published_after('plant_sim', wall_s)['periods']))

    try:
        with Graph(ros_env, tmp_path) as graph:
            graph.start('furuta_plant_sim', 'plant_sim', 'clock_mode:=lockstep',
                        f'initial_state:=[0.0,0.0,{THETA0},0.0]')
            procs = {name: graph.start(*args) for name, args in nodes.items()}
            recorder = graph.start_tool('furuta_bench', 'recorder', '-o', str(tmp_path / 'bag'))
            assert wait_for_nodes(ros_env, {'plant_sim', *nodes, 'recorder'}, 90), graph.logs()
            assert watcher.until(lambda: periods() > 2000, 90), graph.logs()
            stood: dict[str, tuple[int, int]] = {}
            for name in ('friction_estimator', 'observer', 'controller'):
                os.kill(procs[name].pid, signal.SIGKILL)
                procs[name].wait()
                killed = time.time()
                stood[name] = (periods_after(killed + 1.5), periods_after(killed + 3.5))
                dead_from = stood[name][0]
                procs[name] = graph.start(*nodes[name], log_name=f'{name}_restarted')
                assert watcher.until(lambda target=dead_from + 1000: periods() > target, 90), \
                    (name, graph.logs())
            assert watcher.held(1.0) < HELD_RAD, graph.logs()
            assert recorder.poll() is None, graph.logs()
    finally:
        watcher.close()
    faults = [s[3] for s in watcher.statuses if s[1] == 'controller' and s[0] > started
              and s[2] == DiagnosticStatus.ERROR]
    print(f'plant_sim periods while each node was dead (1.5 s and 3.5 s after the kill): {stood}')
    # stopped: a running loop would have gone a thousand periods or more in those 2 s. One more
    # period is the dead node's last message, sent but delivered late: its process died between
    # writing it into the reader's shared-memory port and waking that reader, which then reads it
    # at its next wake-up (seen once in 8 runs, the controller's last command 1.5-3.5 s after)
    assert all(0 < a <= b <= a + 1 for a, b in stood.values()), stood
    assert faults == [], faults
    bag = read_bag(tmp_path / 'bag')
    assert bag.problems == [], bag.problems
    t_state = np.unique(furuta_states(bag.topics['/furuta/measured_state'])[0])
    t_state = t_state[t_state > 0]  # from the first state the loop answered
    # simulated time as round(t * 1e9) of a sum of periods: a ns either way
    np.testing.assert_allclose(np.diff(t_state), period_ns, atol=2)
    assert t_state[-1] * 1e-9 > 4.0  # through all three deaths
    t_estimate = np.unique(friction_estimates(bag.topics['/furuta/friction_estimate'])[0])
    unanswered = t_state[:-2][~np.isin(t_state[:-2], t_estimate)]  # the last may be so at the stop
    # every loop topic is volatile, and the recorder may match an estimator's writer later than
    # the controller does: the estimates published meanwhile are not in the bag. So the states
    # without one are at most two runs: from the first (the recorder, started after the loop's
    # nodes, matched the first estimator's writer 1.44 s of periods late once in the suite) and
    # from the one the estimator died at (its restart; possibly to the end: check_the_bag)
    died_at_ns = stood['friction_estimator'][0] * period_ns
    # the run starts at the state the loop stood at, or one period after it: the estimator may die
    # between writing its estimate of that state to the recorder and to the controller (Fast DDS
    # delivers to each reader in turn), so the bag holds it and the loop still waits for it (seen
    # once, beside two busy loops: the run from 2112 ms, the loop standing at 2111)
    def from_the_death(run: np.ndarray) -> bool:
        return any(abs(run[0] - (died_at_ns + k * period_ns)) <= 2 for k in (0, 1))
    runs = [run for run in np.split(unanswered, np.flatnonzero(np.diff(unanswered) > period_ns + 2) + 1)
            if run.size]
    print(f'states without an estimate in the bag: {len(unanswered)} of {len(t_state)}, in runs '
          f'(first ms, periods) {[(round(run[0] * 1e-6), run.size) for run in runs]}')
    late_start = bool(runs) and abs(runs[0][0] - t_state[0]) <= 2
    restart = runs[1:] if late_start else runs
    assert len(restart) <= 1 and all(from_the_death(run) for run in restart), \
        ([(int(run[0]), run.size) for run in runs], died_at_ns)
    if late_start:  # the first estimator's estimates recorded before it died
        assert runs[0][-1] < died_at_ns - period_ns, (int(runs[0][-1]), died_at_ns)
