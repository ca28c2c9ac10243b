"""Soak: the simulated graph at 1 kHz in real time for MINUTES, the bench cycling and recording.

The four loop processes as ``bench_graph.py`` starts them (plant_sim, observer,
friction_estimator, controller; normal scheduling), then the bench with the test cycles zero,
step and chirp under the schemes none and lugre_freidovich, repeated to fill MINUTES (windows of
20 s after 2 s of settling; shorter for a run under 3 minutes), recording every contract topic
into one bag through its recorder process. Figures (furuta_bench.analysis.soak):

- resident memory of every process (the bench's recorder apart from the bench) at the end of the
  first minute and its largest after it: growth < 5 %;
- plant_sim's missed periods in the first and the last 10 minutes of the bench's run (half the run
  each when it is shorter than 20 minutes): the last no worse than the first + 0.05 points;
- the bag: the states it holds against the periods plant_sim counted over the same stamps (equal),
  and every planned window scored, with no problem reported;
- the pendulum held (|θ| in plant_sim's statistics below π/2 throughout) and no controller fault.

Beside them, not judged: each process's nice value (the bench's parameter, which its recorder
inherits) and how much of one core its threads ran and waited for a CPU after the first minute
(/proc schedstat): a wait near or above the run time is a machine short of CPU, where a loop
node's stall comes from.

Memory is sampled every 10 s until the bench's last END marker (the bench then reads the whole bag
to score it, which is not growth). Prints every figure and exits 1 when a criterion fails.

Run: ``. env.sh && python benchmarks/soak.py [MINUTES] [FRICTION_SYNC]`` (60, same_stamp); the bag
is written under a temporary directory and removed at the end unless ``--keep``. ``--composed``
runs the four loop nodes in one process (furuta_bench's composed_graph) instead of four.
"""

from __future__ import annotations

import dataclasses
import math
import os
import pathlib
import shutil
import sys
import tempfile
import time

import bench_graph
import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.executors import SingleThreadedExecutor

from furuta_bench.analysis import score
from furuta_bench.analysis.soak import (
    PlantSample,
    first_and_last_missed,
    rss_growth_percent,
    states_recorded,
)
from furuta_bench.bags.bagread import furuta_states, read_bag, wrench_torques
from furuta_interfaces.msg import CycleMarker
from furuta_ros_support.ros_plumbing import MARKER_QOS, stamp_ns

CYCLES, SCHEMES, SETTLE_S = ('zero', 'step', 'chirp'), ('none', 'lugre_freidovich'), 2.0
GAP_NOTE = 'states missing inside it'  # score.score_bag's note on a window with gaps
RSS_EVERY_S, BASELINE_S, RSS_LIMIT_PERCENT, MISSED_SLACK_POINTS = 10.0, 60.0, 5.0, 0.05
FALLEN_RAD = math.pi / 2  # a pendulum past horizontal has fallen


def plan(minutes: float) -> tuple[float, int]:
    """Window length [s] and repeats that fill ``minutes`` with the bench's cycles and schemes."""
    per_repeat = len(CYCLES) * len(SCHEMES)
    duration_s = min(20.0, max(1.0, minutes * 60.0 / per_repeat - SETTLE_S))
    return duration_s, max(1, round(minutes * 60.0 / (per_repeat * (duration_s + SETTLE_S))))


def rss_kib(pid: int) -> int | None:
    """Resident set of ``pid`` [KiB] (/proc/PID/status VmRSS); None once it has ended."""
    try:
        with open(f'/proc/{pid}/status') as f:
            return next(int(line.split()[1]) for line in f if line.startswith('VmRSS:'))
    except (FileNotFoundError, ProcessLookupError, StopIteration):
        return None


def nice_of(pid: int) -> int | None:
    """Nice value of ``pid``'s main thread (/proc/PID/stat); None once it has ended."""
    try:
        with open(f'/proc/{pid}/stat') as f:
            return int(f.read().rsplit(')', 1)[1].split()[16])
    except (FileNotFoundError, ProcessLookupError, IndexError, ValueError):
        return None


def schedstat_ns(pid: int) -> tuple[int, int] | None:
    """Time ``pid``'s threads have run and waited for a CPU, summed [ns] (/proc/PID/task/*/schedstat).

    The wait is time runnable but not running: on a machine short of CPU it is where a loop
    node's stall goes (threads that ended are not counted, so read it as a rate between samples).
    """
    run = wait = 0
    try:
        tasks = os.listdir(f'/proc/{pid}/task')
    except (FileNotFoundError, ProcessLookupError):
        return None
    for tid in tasks:
        try:
            with open(f'/proc/{pid}/task/{tid}/schedstat') as f:
                fields = f.read().split()
        except (FileNotFoundError, ProcessLookupError):
            continue
        run, wait = run + int(fields[0]), wait + int(fields[1])
    return run, wait


def group_members(pgid: int) -> list[int]:
    """Processes of process group ``pgid`` (a node and the children it started, e.g. a recorder)."""
    members = []
    for entry in os.listdir('/proc'):
        if entry.isdigit():
            try:
                with open(f'/proc/{entry}/stat') as f:
                    if int(f.read().rsplit(')', 1)[1].split()[2]) == pgid:
                        members.append(int(entry))
            except (FileNotFoundError, ProcessLookupError, IndexError, ValueError):
                continue
    return members


class SoakWatch:
    """The soak's own node: plant_sim's statistics and the bench's markers, as they come."""

    def __init__(self, domain: int) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node('soak', context=self.context)
        self.plant: list[PlantSample] = []
        self.theta: list[tuple[int, float]] = []  # (stamp [ns], plant_sim's θ [rad])
        self.faults: dict[str, int] = {}  # each controller fault's text: stamp it was first seen [ns]
        self.ends = 0
        self.node.create_subscription(DiagnosticArray, '/furuta/status', self._on_status, 100)
        self.node.create_subscription(CycleMarker, '/furuta/cycle', self._on_marker, MARKER_QOS)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _on_status(self, msg: DiagnosticArray) -> None:
        stamp = stamp_ns(msg.header)
        for s in msg.status:
            if s.name == 'plant_sim':
                v = {kv.key: kv.value for kv in s.values}
                self.plant.append(PlantSample(stamp, int(float(v['periods'])), int(float(v['missed']))))
                self.theta.append((stamp, float(v['theta'])))
            elif s.name == 'controller' and s.level == DiagnosticStatus.ERROR:
                self.faults.setdefault(s.message, stamp)

    def _on_marker(self, msg: CycleMarker) -> None:
        self.ends += msg.event == CycleMarker.END

    def spin(self, seconds: float) -> None:
        """Spin for ``seconds`` of wall time."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.1)

    def close(self) -> None:
        """Destroy the node and shut its context down."""
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@dataclasses.dataclass
class SoakResult:
    """What a soak measured; each criterion it missed is in ``over_limits`` or ``incomplete``."""

    minutes: float
    baseline_s: float  # memory and CPU measured from then on
    rate_hz: float
    composed: bool  # the four loop nodes in one process
    windows_planned: int
    windows_scored: int
    windows_with_gaps: int
    rss: dict[str, tuple[int, int, float]]  # name: (KiB at the baseline, largest after, growth %)
    nice: dict[str, int]  # name: its nice value (the bench and its recorder below the loop)
    sched: dict[str, tuple[float, float]]  # name: (ran, waited for a CPU) [% of one core] after the baseline
    missed_first: float
    missed_last: float
    span_s: float
    recorded: dict[str, tuple[int, int]]  # topic: (in the bag, published)
    theta_max: float
    fell_after_s: float | None  # first plant_sim status with |θ| > FALLEN_RAD, after the bench started
    faults: dict[str, float]  # the controller's faults: when each was first reported [s after the start]
    over_limits: list[str]  # memory growth, missed periods: the benchmark's to judge
    incomplete: list[str]  # the bench's windows, the bag, its scoring: the suite asserts these

    @property
    def failures(self) -> list[str]:
        """Every criterion missed."""
        return self.over_limits + self.incomplete


def run_soak(minutes: float, *, domain: int, workdir: pathlib.Path, sync: str = 'same_stamp',
             rate_hz: float = 1000.0, composed: bool = False,
             baseline_s: float = BASELINE_S) -> SoakResult:
    """Run the soak (module docstring) at ``rate_hz`` on DDS ``domain``, its bag under ``workdir``.

    ``composed``: the four loop nodes in one process (furuta_bench's composed_graph).
    ``baseline_s``: memory and CPU are measured from then on (a soak shorter than the first
    minute needs an earlier one).
    """
    duration_s, repeats = plan(minutes)
    windows = len(CYCLES) * len(SCHEMES) * repeats
    bag = workdir / 'soak_bag'
    procs, logdir = bench_graph.start_graph('realtime', rate_hz, domain, sync, 0, composed)
    names = ['composed_graph'] if composed else list(bench_graph.NODES)
    watch = SoakWatch(domain)
    samples: dict[str, list[tuple[float, int]]] = {}
    nice: dict[str, int] = {}
    sched_samples: dict[str, list[tuple[float, int, int]]] = {}
    over_limits: list[str] = []
    incomplete: list[str] = []
    try:
        while not watch.plant or watch.plant[-1].periods == 0:  # the loop closed
            watch.spin(0.5)
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
        env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)
        bench = bench_graph.start(env, logdir, 'furuta_bench', 'bench',
                                  f'cycles:=[{",".join(CYCLES)}]', f'schemes:=[{",".join(SCHEMES)}]',
                                  f'repeats:={repeats}', f'duration_s:={duration_s}',
                                  f'settle_s:={SETTLE_S}', f'record_bag:={bag}')
        procs.append(bench)
        names.append('bench')
        started = time.monotonic()
        start_ns = watch.node.get_clock().now().nanoseconds
        deadline = started + windows * (duration_s + SETTLE_S) * 1.5 + 300.0
        while watch.ends < windows and bench.poll() is None and time.monotonic() < deadline:
            elapsed = time.monotonic() - started
            for name, proc in zip(names, procs, strict=True):
                for pid in group_members(proc.pid):
                    label = name if pid == proc.pid else f'{name}_recorder'
                    if (kib := rss_kib(pid)) is not None:
                        samples.setdefault(label, []).append((elapsed, kib))
                    if (value := nice_of(pid)) is not None:
                        nice[label] = value
                    if (ns := schedstat_ns(pid)) is not None:
                        sched_samples.setdefault(label, []).append((elapsed, *ns))
            watch.spin(RSS_EVERY_S)
        end_ns = watch.node.get_clock().now().nanoseconds
        if watch.ends < windows:
            incomplete.append(f'the bench ended {watch.ends} of {windows} windows '
                            f'(exit status {bench.poll()}; log {logdir}/bench.log)')
        while bench.poll() is None and time.monotonic() < deadline:  # it scores the bag, then exits
            watch.spin(1.0)
        watch.spin(1.5)  # the statistics after the end
    finally:
        watch.close()
        bench_graph.stop_graph(procs)
    run_s = (end_ns - start_ns) * 1e-9
    span_s = min(600.0, run_s / 2)
    missed_first, missed_last = first_and_last_missed(watch.plant, start_ns, end_ns, span_s)
    if missed_last > missed_first + MISSED_SLACK_POINTS:
        over_limits.append(f'missed periods {missed_last:.3f} % in the last {span_s:.0f} s against '
                        f'{missed_first:.3f} % in the first')
    rss = {}
    for label, series in samples.items():
        growth = rss_growth_percent(series, baseline_s)
        later = [kib for t, kib in series if t >= baseline_s]
        rss[label] = (later[0] if later else 0, max(later) if later else 0, growth)
        if not growth < RSS_LIMIT_PERCENT:
            over_limits.append(f'{label}: resident memory grew {growth:.1f} % after {baseline_s:g} s')
    sched = {}
    for label, series in sched_samples.items():
        later = [x for x in series if x[0] >= baseline_s]
        if len(later) >= 2 and later[-1][0] > later[0][0]:
            wall_ns = (later[-1][0] - later[0][0]) * 1e9
            sched[label] = tuple(100.0 * (later[-1][k] - later[0][k]) / wall_ns for k in (1, 2))
    read = read_bag(bag, topics=['/furuta/measured_state', '/furuta/applied_torque'])
    incomplete += [f'bag: {p}' for p in read.problems]
    recorded = {}
    for topic, columns in (('/furuta/measured_state', furuta_states),
                           ('/furuta/applied_torque', wrench_torques)):
        stamps = columns(read.topics[topic])[0] if topic in read.topics else np.zeros(0, np.int64)
        try:
            c = states_recorded(stamps, watch.plant)
        except ValueError as exc:
            incomplete.append(f'{topic}: {exc}')
            continue
        recorded[topic] = (c.recorded, c.published)
        if not c.complete:
            incomplete.append(f'{topic}: {c.recorded} in the bag, {c.published} published '
                            f'between {c.first_ns * 1e-9:.1f} and {c.last_ns * 1e-9:.1f} s')
    problems: list[str] = []
    scored = score.score_bag(bag, problems=problems)
    good = [w for w in scored if math.isfinite(w.Q11)]
    # a window whose plant skipped ticks (its timer ran late) is scored on the states it has:
    # a figure, not a fault of the bag, whose completeness is checked above
    gaps = [p for p in problems if GAP_NOTE in p]
    others = [p for p in problems if GAP_NOTE not in p]
    if len(good) != windows or others:
        incomplete.append(f'{len(good)} of {windows} windows scored; problems: {others[:3]}')
    fell_after_s = next(((t - start_ns) * 1e-9 for t, theta in watch.theta if abs(theta) > FALLEN_RAD), None)
    if fell_after_s is not None:
        over_limits.append(f'the pendulum fell {fell_after_s:.0f} s after the start '
                           f'(|θ| > {FALLEN_RAD:.2f} rad)')
    faults = {text: (t - start_ns) * 1e-9 for text, t in watch.faults.items()}
    over_limits += [f'controller fault {t:.0f} s after the start: {text}' for text, t in faults.items()]
    theta_max = max((abs(theta) for _, theta in watch.theta), default=float('nan'))
    return SoakResult(minutes, baseline_s, rate_hz, composed, windows, len(good), len(gaps), rss, nice,
                      sched, missed_first, missed_last, span_s, recorded, theta_max, fell_after_s, faults,
                      over_limits, incomplete)


def report(r: SoakResult) -> str:
    """The figures, one per line."""
    graph = 'composed in one process' if r.composed else 'four processes'
    lines = [f'soak {r.minutes:g} min: {r.rate_hz:g} Hz real time, loop nodes {graph}, normal '
             f'scheduling, bench cycling ({r.windows_planned} windows), recorder on; '
             f'{os.cpu_count()} cores']
    for label, (base, peak, growth) in sorted(r.rss.items()):
        lines.append(f'  RSS {label:<22} {base / 1024:7.1f} MiB at {r.baseline_s:.0f} s, largest after '
                     f'{peak / 1024:7.1f} MiB: {growth:+.2f} % (limit {RSS_LIMIT_PERCENT:g} %); '
                     f'nice {r.nice.get(label, "?")}')
    for label, (ran, waited) in sorted(r.sched.items()):
        lines.append(f'  CPU {label:<22} ran {ran:5.1f} %, waited for a CPU {waited:5.1f} % of one core '
                     f'(its threads summed, after {r.baseline_s:g} s)')
    lines.append(f'  missed periods: first {r.span_s:.0f} s {r.missed_first:.3f} %, last {r.span_s:.0f} s '
                 f'{r.missed_last:.3f} % (limit first + {MISSED_SLACK_POINTS} points)')
    for topic, (got, published) in r.recorded.items():
        lines.append(f'  bag {topic}: {got} recorded of {published} published')
    lines.append(f'  windows scored {r.windows_scored} of {r.windows_planned} ({r.windows_with_gaps} with '
                 'states the plant skipped: its timer ran late); '
                 f'largest |θ| in plant_sim statistics {r.theta_max:.3f} rad')
    held = 'held' if r.fell_after_s is None else f'fell {r.fell_after_s:.0f} s after the start'
    faults = '; '.join(f'{t:.0f} s: {text}' for text, t in r.faults.items()) or 'none'
    lines.append(f'  pendulum: {held}; controller faults: {faults}')
    lines.append('  verdict: ' + ('ok' if not r.failures else '; '.join(r.failures)))
    return '\n'.join(lines)


def main() -> int:
    """Run one soak and print its figures."""
    args = [a for a in sys.argv[1:] if a not in ('--keep', '--composed')]
    minutes = float(args[0]) if args else 60.0
    sync = args[1] if len(args) > 1 else 'same_stamp'
    workdir = pathlib.Path(tempfile.mkdtemp(prefix='soak_'))
    try:
        result = run_soak(minutes, domain=30 + os.getpid() % 60, workdir=workdir, sync=sync,
                          composed='--composed' in sys.argv)
        print(report(result), flush=True)
    finally:
        if '--keep' not in sys.argv:
            shutil.rmtree(workdir, ignore_errors=True)
        else:
            print(f'bag and logs kept in {workdir}')
    return 1 if result.failures else 0


if __name__ == '__main__':
    sys.exit(main())
