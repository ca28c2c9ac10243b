"""The floor under the node graph: the same four processes, topics and QoS, doing no work.

    . env.sh && python benchmarks/bench_graph_floor.py [SECONDS] [RATE] [RUNS]    # ~1 min a run

Four bare rclpy processes stand in for plant_sim, observer, friction_estimator and controller:
each has the loop node's subscriptions and publishers (topics, message types, QoS of
furuta_ros_support.ros_plumbing; the observer's and the estimator's inputs that the real ones take
at each state, ros_newest_sample.NewestBefore, taken so) and spins as
:func:`furuta_ros_support.ros_plumbing.spin` does, but its callbacks only pass a prebuilt CDR
payload on, restamped. The plant's 1 kHz timer
publishes the state and the applied torque and counts a period missed when the command for the
previous state had not come by the tick, as plant_sim does; the controller answers a state
once its friction estimate is in (``friction_sync: same_stamp``) or at once (``latest``).
In lockstep the plant has no timer: it answers each command for its newest state with the next
step at once (/clock, the applied torque and the state, as plant_sim publishes them), and the
controller runs on /clock (``use_sim_time``): the steps per second of a chain that does nothing.

Printed per run and setting, as four processes and as one process holding the four bare nodes on
one executor: achieved rate, missed periods, and the CPU of each process in % of a core and µs
per period: what rclpy and Fast DDS cost on this machine before any node does anything.
benchmarks/bench_graph.py prints these rows beside the real nodes' figures in one run.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable

ROLES = ('plant', 'observer', 'estimator', 'controller')


def bare_node(role: str, rate: float, sync: str, stats: dict, lockstep: bool = False):
    """A node with the subscriptions and publishers of ``role``'s loop node, doing no work.

    ``lockstep``: the plant answers each command at once instead of on a timer, publishing
    /clock as plant_sim does, and the controller runs on it (``use_sim_time``).
    """
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.parameter import Parameter

    from furuta_interfaces.msg import FrictionEstimate, FurutaState
    from furuta_ros_support import cdr
    from furuta_ros_support.ros_newest_sample import NewestBefore, input_reader_node
    from furuta_ros_support.ros_plumbing import CONTRACT_QOS, PUBLISHER_QOS, SAMPLE_QOS

    node = rclpy.create_node(f'floor_{role}', parameter_overrides=[
        Parameter('use_sim_time', value=lockstep and role == 'controller')])
    pubs = {}

    def publisher(msg_type, topic):
        pubs[topic] = node.create_publisher(msg_type, topic, PUBLISHER_QOS)
        return pubs[topic]

    def sub(msg_type, topic, callback, qos):
        node.create_subscription(msg_type, topic, callback, qos, raw=True)

    if role == 'plant' and lockstep:
        from rosgraph_msgs.msg import Clock

        state_pub = publisher(FurutaState, '/furuta/measured_state')
        applied_pub = publisher(WrenchStamped, '/furuta/applied_torque')
        clock_pub = node.create_publisher(Clock, '/clock', 10)
        last = {'sent': 0, 'seen': -1}
        period_ns = round(1e9 / rate)  # stamps one period apart, as plant_sim's simulated time

        def step() -> None:  # what plant_sim publishes per step, in its order
            last['sent'] += period_ns
            clock_pub.publish(cdr.encode_clock(last['sent']))
            state_pub.publish(cdr.encode_state(last['sent'], (0.0, 0.0, 0.0, 0.0)))
            applied_pub.publish(cdr.encode_torque(last['sent'] - period_ns, 0.0))

        def on_step_command(payload: bytes) -> None:
            if cdr.decode_torque(payload)[0] == last['sent']:
                stats['periods'] += 1
                step()

        def republish_if_idle() -> None:  # the first states go out before discovery ends
            if stats['periods'] == last['seen']:
                state_pub.publish(cdr.encode_state(last['sent'], (0.0, 0.0, 0.0, 0.0)))
            last['seen'] = stats['periods']
        sub(WrenchStamped, '/furuta/arm_torque', on_step_command, CONTRACT_QOS)
        node.create_timer(0.2, republish_if_idle)
        step()
    elif role == 'plant':
        state_pub = publisher(FurutaState, '/furuta/measured_state')
        applied_pub = publisher(WrenchStamped, '/furuta/applied_torque')
        last = {'sent': -1, 'answered': -1, 'seq': 0}

        def on_command(payload: bytes) -> None:
            last['answered'] = cdr.decode_torque(payload)[0]

        def tick() -> None:
            if last['answered'] >= 0:
                stats['periods'] += 1
                stats['missed'] += last['answered'] != last['sent']
            last['seq'] += 1
            last['sent'] = last['seq']
            state_pub.publish(cdr.encode_state(last['seq'], (0.0, 0.0, 0.0, 0.0)))
            applied_pub.publish(cdr.encode_torque(last['seq'] - 1, 0.0))
        sub(WrenchStamped, '/furuta/arm_torque', on_command, CONTRACT_QOS)
        node.create_timer(1.0 / rate, tick)
    elif role == 'observer':  # its torque and estimate taken at each state, as the observer's
        est_pub = publisher(FurutaState, '/furuta/estimated_state')
        node.floor_reader_node = input_reader_node(node)
        inputs = [NewestBefore(node, node.floor_reader_node, 'torque', '/furuta/arm_torque', 1),
                  NewestBefore(node, node.floor_reader_node, 'friction', '/furuta/friction_estimate', 2)]

        def on_state(payload: bytes) -> None:
            ns = cdr.decode_state(payload)[0]
            for taken in inputs:
                taken.value_before(ns)
            est_pub.publish(cdr.encode_state(ns, (0.0,) * 4))
        sub(FurutaState, '/furuta/measured_state', on_state, SAMPLE_QOS)
    elif role == 'estimator':  # its torque taken at each state, as the estimator's
        fr_pub = publisher(FrictionEstimate, '/furuta/friction_estimate')
        node.floor_reader_node = input_reader_node(node)
        torque = NewestBefore(node, node.floor_reader_node, 'torque', '/furuta/arm_torque', 1)

        def on_estimator_state(payload: bytes) -> None:
            ns = cdr.decode_state(payload)[0]
            torque.value_before(ns)
            fr_pub.publish(cdr.encode_friction(ns, 'none', 0.0, 0.0, 0.0))
        sub(FurutaState, '/furuta/measured_state', on_estimator_state, SAMPLE_QOS)
        sub(FurutaState, '/furuta/reference', lambda p: cdr.decode_state(p), CONTRACT_QOS)
    else:
        cmd_pub = publisher(WrenchStamped, '/furuta/arm_torque')
        pending: dict[int, int] = {}

        def on_any(ns: int, need: int) -> None:
            pending[ns] = pending.get(ns, 0) + 1
            if pending[ns] >= need:
                del pending[ns]
                for old in [k for k in pending if k < ns]:
                    del pending[old]
                cmd_pub.publish(cdr.encode_torque(ns, 0.0))
                stats['commands'] += 1
        need = 2 if sync == 'same_stamp' else 1
        sub(FurutaState, '/furuta/measured_state', lambda p: on_any(cdr.decode_state(p)[0], need),
            CONTRACT_QOS)
        sub(FrictionEstimate, '/furuta/friction_estimate', lambda p: on_any(
            cdr.decode_friction(p)[0], need) if need == 2 else None, CONTRACT_QOS)
        sub(FurutaState, '/furuta/reference', lambda p: cdr.decode_state(p), CONTRACT_QOS)
    return node


def role_main(roles: list[str], rate: float, sync: str, seconds: float, out: str,
              lockstep: bool = False) -> None:
    """One bare process holding the nodes of ``roles`` on one executor, as the loop nodes spin."""
    import rclpy
    from rclpy.experimental import EventsExecutor

    rclpy.init()
    stats = {'periods': 0, 'missed': 0, 'commands': 0}
    nodes = [bare_node(role, rate, sync, stats, lockstep) for role in roles]
    executor = EventsExecutor()
    for node in nodes:
        executor.add_node(node)
    deadline = time.monotonic() + seconds
    marks = []
    # the plant counts the periods; without it (a real plant_sim beside bare nodes) the
    # controller's commands do, one a step in lockstep
    counted = 'periods' if 'plant' in roles else 'commands' if 'controller' in roles else None
    while rclpy.ok() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
        if counted and not marks and stats[counted] > 0:
            marks.append((dict(stats), time.monotonic()))
    if counted and marks:
        (s0, t0) = marks[0]
        with open(out, 'w') as f:
            f.write(f"{stats[counted] - s0[counted]} {stats['missed'] - s0['missed']} "
                    f'{time.monotonic() - t0}\n')
    for node in nodes:
        if hasattr(node, 'floor_reader_node'):
            node.floor_reader_node.destroy_node()
        node.destroy_node()
    rclpy.try_shutdown()


def read_stat(path: str) -> tuple[str, float]:
    """(name, user + system CPU time [s]) of a /proc stat file: a process's or one of its threads'.

    FileNotFoundError once the process or thread has ended.
    """
    with open(path) as f:
        head, rest = f.read().rsplit(')', 1)
    fields = rest.split()
    return head.split('(', 1)[1], (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def cpu_seconds(pid: int) -> float:
    """User + system CPU time [s] of a process and its threads (/proc/PID/stat)."""
    try:
        return read_stat(f'/proc/{pid}/stat')[1]
    except FileNotFoundError:
        return float('nan')


def run(seconds: float, rate: float, sync: str, domain: int, composed: bool = False,
        lockstep: bool = False, real: dict[str, Callable[[dict], subprocess.Popen]] | None = None,
        startup_s: float = 5.0) -> dict:
    """The four bare nodes for ``seconds`` (after ``startup_s`` of start-up); figures of the window.

    Four processes, or with ``composed`` one process holding all four on one executor;
    ``lockstep``: steps as fast as the chain answers (``rate_hz`` is then steps per second).
    ``real``: roles whose loop node runs instead of the bare one, each started by its function
    of the environment (benchmarks/bench_lockstep_swap.py); stopped with SIGINT after the window.
    """
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)
    real = real or {}
    out = tempfile.mktemp(prefix='floor_')
    groups = [','.join(ROLES)] if composed else list(ROLES)
    procs = [real[group](env) if group in real else subprocess.Popen(
        [sys.executable, __file__, '--role', group, str(rate), sync,
         str(seconds + startup_s + (0.0 if 'plant' in group else 2.0)), out,
         'lockstep' if lockstep else 'realtime'], env=env, start_new_session=True) for group in groups]
    try:
        time.sleep(startup_s)
        cpu0, t0 = [cpu_seconds(p.pid) for p in procs], time.monotonic()
        time.sleep(seconds - 0.5)
        cpu = [(cpu_seconds(p.pid) - c) / (time.monotonic() - t0) for p, c in zip(procs, cpu0, strict=True)]
        for group, p in zip(groups, procs, strict=True):
            if group not in real:
                p.wait(timeout=60)
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGINT)
                p.wait(timeout=30)
    with open(out) as f:
        periods, missed, wall = (float(v) for v in f.read().split())
    os.unlink(out)
    return {'rate_hz': periods / wall, 'missed_percent': 100.0 * missed / max(1.0, periods),
            'cpu': dict(zip(['composed'] if composed else ROLES, cpu, strict=True))}


def main() -> int:
    """Print every run for both friction_sync settings."""
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 20.0
    rate = float(sys.argv[2]) if len(sys.argv) > 2 else 1000.0
    runs = int(sys.argv[3]) if len(sys.argv) > 3 else 1
    domain = 40
    for k in range(runs):
        for composed in (False, True):
            for sync in ('same_stamp', 'latest'):
                r = run(seconds, rate, sync, domain, composed)
                domain += 1
                cpu = ', '.join(f'{n} {100 * c:.0f} % ({1e6 * c / rate:.0f} µs)'
                                for n, c in r['cpu'].items())
                print(f'floor run {k + 1}, {"1 process" if composed else "4 processes"}, '
                      f'{rate:.0f} Hz, {seconds:.0f} s, friction_sync {sync}: {r["rate_hz"]:.0f} Hz, '
                      f'missed {r["missed_percent"]:.2f} %; CPU {cpu}', flush=True)
            for sync in ('same_stamp', 'latest'):
                r = run(seconds, rate, sync, domain, composed, lockstep=True)
                domain += 1
                print(f'floor run {k + 1}, {"1 process" if composed else "4 processes"}, lockstep, '
                      f'friction_sync {sync}: {r["rate_hz"]:.0f} steps/s', flush=True)
    return 0


if __name__ == '__main__':
    if len(sys.argv) > 1 and sys.argv[1] == '--role':
        role_main(sys.argv[2].split(','), float(sys.argv[3]), sys.argv[4], float(sys.argv[5]),
                  sys.argv[6], sys.argv[7] == 'lockstep')
        sys.exit(0)
    sys.exit(main())
