"""`make demo`: the friction-compensation comparison of chapters 5 and 6.2.1 on the simulated plant.

Runs the zero, step and chirp cycles (section 3.2.2) for no compensation, Coulomb, Dahl, LuGre
(Freidovich-discretised) and friction observer 2 (the closed-loop LuGre observer of section
3.1.5, `lugre_observer_freidovich`), each repeated with its own sensor-noise seed, on the fast
lockstep runner (10 kHz, plant with continuous Table C.2 LuGre friction), with state feedback and
with high-gain-observer feedback. Every run is recorded as a bag; the bags are then scored by the
same offline scorer as `furuta score` (Q11 of eq. 3.20, mean and sample std over repeats, eq.
3.21, Welch's t-test against no compensation), the comparison table is printed and the bar
charts written (like Figs. 6.8-6.13). The thesis's two findings are checked against the numbers.

Then the node graph does the same work: `furuta launch furuta_bench bench.launch.yaml` starts
plant_sim in lockstep, observer, friction_estimator, controller and the bench, which runs zero,
step and chirp for no compensation and LuGre (Freidovich) at 1 kHz, records the bag and scores
it. The demo scores that bag with the same code and prints the same table, and beside it the
lockstep runner's Q11 for each window (furuta_bench.sim.runner_twin: the same scenario at the
same control rate, no sensor noise); it exits 1 if a window that must agree differs by more than
5 %.

    . env.sh && python tools/demo.py [-o OUT] [--repeats N] [--graph-window S | --no-graph]
"""

from __future__ import annotations

import argparse
import concurrent.futures
import pathlib
import re
import subprocess
import sys
import time

import numpy as np

from furuta_bench.analysis import score
from furuta_bench.cli.sweep import progress_bar
from furuta_bench.sim import runner_twin
from furuta_bench.sim.lockstep import simulate
from furuta_bench.sim.scenario import Scenario
from furuta_bench.sim.sweep import Sweep, SweepRun, repeated, run_sweep

SCHEMES = ('none', 'coulomb', 'dahl', 'lugre_freidovich', 'lugre_observer_freidovich')
CYCLES = ('zero', 'step', 'chirp')
FEEDBACK = ('state', 'observer')
OPEN_LOOP, OBSERVER = 'lugre_freidovich', 'lugre_observer_freidovich'
#: white sensor noise per state [rad, rad/s]: gives the repeats their scatter (about an encoder
#: count on the angles, a few mrad/s on the velocities)
NOISE_STD = (1e-4, 5e-3, 1e-4, 5e-3)
GRAPH_SCHEMES = ('none', 'lugre_freidovich')
#: zero reference before each graph window [s]
GRAPH_SETTLE_S = 1.0


def limit_cycle(feedback: str) -> tuple[float, float]:
    """Peak-to-peak [rad] and frequency [Hz] of φ over the last 10 s of 40 s, no compensation."""
    tape = simulate(scenario=Scenario(duration=40.0).with_changes(**{
        'cycle.duration': 40.0, 'controller.feedback': feedback}))
    phi, v = tape.true_state[-100_000:, 0], tape.true_state[-100_000:, 1]
    signs = np.sign(v[np.abs(v) > 1e-3])
    return float(np.ptp(phi)), float(np.sum(signs[1:] != signs[:-1]) / 2 / 10.0)


def findings(groups: list[score.GroupScore]) -> list[str]:
    """The two findings of section 6.2.1, checked on these numbers."""
    q = {(g.cycle, g.scheme): float(g.Q_mean[0, 0]) for g in groups}
    out = []
    for cycle in CYCLES:
        worse = [s for s in SCHEMES[1:] if q[(cycle, s)] >= q[(cycle, 'none')]]
        out.append(f'  {cycle:<6} compensation lowers Q11 for every scheme: '
                   + ('yes' if not worse else f'NO ({", ".join(worse)} not below none)'))
    by = {(g.cycle, g.scheme): g for g in groups}
    for cycle in ('step', 'chirp'):
        c = score.compare(by[(cycle, OBSERVER)], by[(cycle, OPEN_LOOP)])
        out.append(f'  {cycle:<6} closed-loop observer 2 vs open-loop LuGre: {c.ratio:.2f}x, '
                   f'p = {c.p_value:.2g} ' + ('(worse, as in the thesis)' if c.ratio > 1 else '(NOT worse)'))
    return out


def run_comparison(out: pathlib.Path, repeats: int, feedback: tuple[str, ...] = FEEDBACK,
                   duration: float = 20.0) -> dict[str, list[score.GroupScore]]:
    """Run and record every (feedback, cycle, scheme, repeat); score the bags per feedback."""
    runs = repeated([SweepRun(f'{fb}/{cycle}/{scheme}', {'estimator.model': scheme,
                                                        'cycle.kind': cycle,
                                                        'controller.feedback': fb})
                     for fb in feedback for cycle in CYCLES for scheme in SCHEMES], repeats, 0)
    base = Scenario(duration=duration).with_changes(**{'sensor.noise_std': NOISE_STD,
                                                       'cycle.duration': duration})
    sweep = Sweep(base=base, runs=tuple(runs), decimate=10)
    print(f'demo: {len(runs)} runs of {duration:g} s at 10 kHz on the lockstep runner, recorded at '
          f'1 kHz -> {out}', file=sys.stderr)
    results = run_sweep(sweep, out, progress=progress_bar)
    groups = {}
    for fb in feedback:
        problems: list[str] = []
        windows = [w for r in results if r['name'].startswith(f'{fb}/')
                   for w in score.score_bag(r['bag'], problems=problems)]
        for p in problems:
            print(f'demo: {p}', file=sys.stderr)
        groups[fb] = score.group_scores(windows)
    return groups


def run_graph(out: pathlib.Path, window_s: float) -> list[score.WindowScore]:
    """bench.launch.yaml on the lockstep graph; the windows of the bag it recorded."""
    out.mkdir(parents=True)
    bag = out / 'bag'
    cmd = [sys.executable, '-m', 'furuta_bench.cli', 'launch', 'furuta_bench', 'bench.launch.yaml',
           'lockstep:=true', f'cycles:=[{", ".join(CYCLES)}]', f'schemes:=[{", ".join(GRAPH_SCHEMES)}]',
           f'duration_s:={window_s}', f'settle_s:={GRAPH_SETTLE_S}', f'record_bag:={bag}',
           '--log-dir', str(out / 'logs')]
    print(f'demo: {" ".join(cmd[3:])}', file=sys.stderr)
    with open(out / 'launch.log', 'w') as log:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        for line in proc.stdout:
            log.write(line)
            if re.search(r'\[bench\]: (START|END|bench: plan done)|\[launch\] .*(ended|shutting)', line):
                print(f'demo: {line.rstrip()}', file=sys.stderr)
        code = proc.wait()
    if code != 0:
        raise SystemExit(f'demo: the graph launch ended with exit code {code}; its output is in '
                         f'{out / "launch.log"}')
    problems: list[str] = []
    windows = score.score_bag(bag, problems=problems)
    for p in problems:
        print(f'demo: {p}', file=sys.stderr)
    if len(windows) != len(CYCLES) * len(GRAPH_SCHEMES):
        raise SystemExit(f'demo: {bag} holds {len(windows)} scored windows, not '
                         f'{len(CYCLES) * len(GRAPH_SCHEMES)}')
    return windows


def graph_section(out: pathlib.Path, window_s: float) -> bool:
    """Run the graph, print its table and the runner beside it; True when they agree."""
    started = time.perf_counter()
    windows = run_graph(out / 'graph', window_s)
    groups = score.group_scores(windows)
    print(f'\n=== node graph (lockstep, 1 kHz, state feedback, no sensor noise), {window_s:g} s '
          f'windows after {GRAPH_SETTLE_S:g} s settle (scored from its bag) ===')
    print(score.format_table(groups, score.comparisons(groups)))
    twins = runner_twin.twin_scores(windows, out / 'graph_runner', settle_s=GRAPH_SETTLE_S)
    rows = runner_twin.agreement(windows, twins)
    print('\nnode graph vs lockstep runner, the same scenario at 1 kHz (Q11 [rad²]):')
    print(runner_twin.format_agreement(rows))
    ok = all(r.agrees for r in rows)
    print(f'  {"every compared window agrees within" if ok else "NOT every compared window within"} '
          f'{runner_twin.TOLERANCE:.0%}; graph part {time.perf_counter() - started:.0f} s')
    return ok


def main() -> int:
    """Run, record, score, print, plot."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('-o', '--output', default=f'out/demo-{time.strftime("%Y%m%d-%H%M%S")}')
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--graph-window', type=float, default=2.0, metavar='S',
                        help='length of each window on the node graph [s] (default 2)')
    parser.add_argument('--no-graph', action='store_true', help='the runner part only')
    args = parser.parse_args()
    if not args.graph_window > 0:
        parser.error(f'--graph-window {args.graph_window}: must be > 0')
    out = pathlib.Path(args.output)
    out.mkdir(parents=True, exist_ok=False)
    started = time.perf_counter()
    groups = run_comparison(out, args.repeats)
    for fb, gs in groups.items():
        print(f'\n=== {fb} feedback, {args.repeats} repeats (scored from the bags) ===')
        print(score.format_table(gs, score.comparisons(gs)))
        print('findings of section 6.2.1:')
        print('\n'.join(findings(gs)))
        score.plot_groups(gs, out / f'q11_{fb}.png')
    print('\nLimit cycle without compensation (last 10 s of 40 s, no noise):')
    with concurrent.futures.ProcessPoolExecutor(max_workers=len(FEEDBACK)) as pool:
        for fb, (p2p, freq) in zip(FEEDBACK, pool.map(limit_cycle, FEEDBACK), strict=True):
            print(f'  {fb} feedback: φ peak-to-peak {p2p:.3f} rad at {freq:.2f} Hz')
    agree = args.no_graph or graph_section(out, args.graph_window)
    print(f'\nbags in {out}/<feedback>/<cycle>/<scheme>/r<k>/bag' + ('' if args.no_graph else
          f' and {out}/graph/bag') + f'; plots q11_state.png, q11_observer.png; wall time '
          f'{time.perf_counter() - started:.0f} s')
    return 0 if agree else 1


if __name__ == '__main__':
    sys.exit(main())
