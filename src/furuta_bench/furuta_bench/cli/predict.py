r"""Predict recorded runs in closed loop: `furuta predict EPISODE... --rig DIR` or `RUN... --plant F`.

Each episode is simulated whole from its initial condition (the sample after the rig's
``skip_samples``, velocities from the next few samples), with the rig's controller in the loop
driven by the recorded targets and feedforward only, and scored against the measurement:
%NRMSE (RMSE / max|measured| × 100, mean over the two angles) and R², the closed-loop Koopman
paper's score (arXiv:2303.15318). ``--out DIR`` writes ``DIR/<name>.csv`` per episode with the
file's own time and angle columns (its units and signs; every sample, the ones before the start
as recorded, since the prediction starts there); ``--plot DIR`` draws predicted against measured.

    furuta predict data/qube_koopman/qube_20230828T164508_818_190_982.csv.gz \
        --rig examples/qube_servo_v1 --out out/predict --json
    furuta predict EPISODE.csv.gz --rig examples/qube_servo_v1 --plant out/plant.yaml

Without ``--rig``, each RUN is a bag of the project's own loop (the node graph's recorder or
``furuta sim --bag``), predicted on the plant file ``--plant`` with the run's own loop: the
scenario in the bag's metadata (``furuta sim`` writes it) or ``--scenario FILE``
(furuta_bench.analysis.loop_predict). The loop is first replayed on the recorded states; the
JSON says how far its commands are from the recorded ones.

    furuta predict out/run.bag --plant out/plant.yaml --json
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys

import numpy as np


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``furuta predict``."""
    parser.add_argument('episodes', nargs='+', metavar='EPISODE', help='.csv or .csv.gz episode files')
    parser.add_argument('--rig', metavar='DIR',
                        help='the rig folder (rig.yaml); without it, each EPISODE is a bag of this '
                             "project's loop")
    parser.add_argument('--plant', metavar='FILE', help="plant file (with --rig, default: the rig's own)")
    parser.add_argument('--scenario', metavar='FILE',
                        help="a bag's loop (scenario YAML; default: the bag's own metadata)")
    parser.add_argument('--out', metavar='DIR', help='write DIR/<name>.csv of the predicted angles')
    parser.add_argument('--plot', metavar='DIR', help='write DIR/<name>.png, predicted vs measured')
    parser.add_argument('--json', action='store_true', help='print the scores as JSON')


def episode_name(path: str) -> str:
    """File name without .csv / .csv.gz."""
    name = pathlib.Path(path).name
    for suffix in ('.csv.gz', '.csv'):
        if name.lower().endswith(suffix):
            return name[:-len(suffix)]
    return name


def write_prediction(path: pathlib.Path, header: list[str], data: np.ndarray, index: dict[str, int],
                     start: int, predicted: np.ndarray) -> None:
    """The file's own time and angle columns with the prediction from ``start`` on."""
    names = [header[index['t']], header[index['arm']], header[index['pendulum']]]
    out = data[:, [index['t'], index['arm'], index['pendulum']]].copy()
    out[start:, 1:] = predicted
    np.savetxt(path, out, delimiter=',', header=','.join(names), comments='', fmt='%.17g')


def plot_prediction(path: pathlib.Path, t: np.ndarray, measured: np.ndarray, predicted: np.ndarray,
                    labels: tuple[str, str], title: str) -> None:
    """Two panels, measured and predicted, per angle."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 1, figsize=(11, 6), sharex=True)
    for ax, i in zip(axes, (0, 1), strict=True):
        ax.plot(t, measured[:, i], lw=0.8, label='measured')
        ax.plot(t, predicted[:, i], lw=0.8, label='predicted')
        ax.set_ylabel(f'{labels[i]} [rad]')
        ax.legend(loc='upper right')
    axes[0].set_title(title)
    axes[1].set_xlabel('t from the start of the prediction [s]')
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def read_loop_run(path: str):  # -> tuple[LoopRun, Scenario | None]
    """A bag's measured states, the reference and the command at each, and its scenario if any.

    A damaged or incomplete bag is refused (its first problem named), as is one without
    measured states or reference.
    """
    import yaml

    from furuta_bench.analysis.dataio import DataError
    from furuta_bench.analysis.loop_predict import LoopRun
    from furuta_bench.bags.bagread import BagError, furuta_states, read_bag, wrench_torques
    from furuta_bench.sim.scenario import ScenarioError, scenario_from_mapping
    try:
        bag = read_bag(path, topics=['/furuta/measured_state', '/furuta/reference', '/furuta/arm_torque'])
    except BagError as exc:
        raise DataError(f'{path}: {exc}') from exc
    if bag.problems:
        raise DataError(f'{path}: damaged or incomplete, not predicted: {bag.problems[0]}')
    for topic in ('/furuta/measured_state', '/furuta/reference'):
        if topic not in bag.topics or bag.topics[topic].count == 0:
            raise DataError(f'{path}: no {topic} in the bag')
    t_ns, measured = furuta_states(bag.topics['/furuta/measured_state'])
    t_ns, first = np.unique(t_ns, return_index=True)  # a lockstep plant re-sends an idle state
    measured = measured[first]
    r_ns, reference = furuta_states(bag.topics['/furuta/reference'])
    held = np.searchsorted(r_ns, t_ns, side='right') - 1
    if held[0] < 0:
        raise DataError(f'{path}: no /furuta/reference at or before the first measured state')
    torque = np.full(len(t_ns), np.nan)
    if '/furuta/arm_torque' in bag.topics and bag.topics['/furuta/arm_torque'].count:
        c_ns, commands = wrench_torques(bag.topics['/furuta/arm_torque'])
        c_ns, last = np.unique(c_ns[::-1], return_index=True)  # the last command of a stamp
        commands = commands[::-1][last]
        at = np.clip(np.searchsorted(c_ns, t_ns), 0, len(c_ns) - 1)
        found = c_ns[at] == t_ns
        torque[found] = commands[at[found]]
    scenario = None
    if 'furuta.scenario' in bag.custom_data:
        try:
            scenario = scenario_from_mapping(yaml.safe_load(bag.custom_data['furuta.scenario']) or {})
        except (yaml.YAMLError, ScenarioError) as exc:
            raise DataError(f'{path}: metadata furuta.scenario: {exc}') from exc
    run = LoopRun(str(path), (t_ns - t_ns[0]) * 1e-9, measured, reference[held], torque)
    return run, scenario


def main_loop_runs(args: argparse.Namespace) -> int:
    """``furuta predict RUN... --plant F``: bags of the project's own loop."""
    from furuta_bench.analysis import loop_predict as lp
    from furuta_bench.analysis import rig_identify as ri
    from furuta_bench.analysis.dataio import DataError
    from furuta_bench.sim.scenario import Scenario, load_scenario, with_plant_file
    from furuta_friction.config import ConfigError
    try:
        if not args.plant:
            raise DataError('--plant FILE is needed without --rig (the plant to predict with)')
        plant = with_plant_file(Scenario(), args.plant)
        given = load_scenario(args.scenario) if args.scenario else None
        loaded = []
        for path in args.episodes:
            run, own = read_loop_run(path)
            loop = given or own
            if loop is None:
                raise DataError(f'{path}: no scenario in its metadata: give the loop that ran as '
                                '--scenario FILE')
            lp.loop_samples(run, loop.sample_time)
            loaded.append((path, run, loop))
    except (DataError, ConfigError, ValueError) as exc:
        print(f'furuta predict: {exc}', file=sys.stderr)
        return 2
    for d in (args.out, args.plot):
        if d:
            pathlib.Path(d).mkdir(parents=True, exist_ok=True)
    scores = []
    for path, run, loop in loaded:
        replay = lp.replay_error(loop, run)
        predicted, score = lp.predict_loop_run(loop=loop, plant=plant, run=run)
        score = {'episode': path, **score, 'replay': replay}
        name = pathlib.Path(path).name
        if args.out:
            out = pathlib.Path(args.out) / f'{name}.csv'
            np.savetxt(out, np.column_stack([run.t, predicted]), delimiter=',', fmt='%.17g',
                       header='t,phi,phi_dot,theta,theta_dot', comments='')
            score['prediction_csv'] = str(out)
        if args.plot:
            plot_prediction(pathlib.Path(args.plot) / f'{name}.png', run.t, run.measured[:, [0, 2]],
                            predicted[:, [0, 2]], ('phi', 'theta'),
                            f'{name}: %NRMSE {score["nrmse_pct"]:.2f}, R² {score["r2"]:.4f}')
        if replay is not None and replay['replay_max_abs_nm'] > 1e-9:
            print(f'furuta predict: {path}: the loop replayed on the recorded states is '
                  f'{replay["replay_max_abs_nm"]:.3g} Nm off the recorded command at t = '
                  f'{replay["replay_max_at_s"]:.4f} s: this is not the loop that ran', file=sys.stderr)
        scores.append(score)
    report(args, str(args.plant), scores, ri.summary(scores))
    return 0


def report(args: argparse.Namespace, plant: str, scores: list[dict], total: dict) -> None:
    """Scores as JSON or one line per run and a summary."""
    if args.json:
        print(json.dumps({'plant': plant, 'episodes': scores, 'summary': total}, indent=1))
        return
    for s in scores:
        flag = '  DIVERGED' if s['diverged'] else ''
        replay = s.get('replay', False)
        law = ('' if replay is False else '; law not replayed (not every period recorded)'
               if replay is None else f'; law replayed to {replay["replay_max_abs_nm"]:.2g} Nm')
        print(f'{episode_name(s["episode"])}: %NRMSE {s["nrmse_pct"]:.2f} (arm '
              f'{s["nrmse_arm_pct"]:.2f}, pendulum {s["nrmse_pendulum_pct"]:.2f}), R² '
              f'{s["r2"]:.4f}{flag}{law}')
    print(f'{total["episodes"]} episodes: %NRMSE {total["nrmse_pct_mean"]:.2f} ± '
          f'{total["nrmse_pct_std"]:.2f}, R² {total["r2_mean"]:.4f}, {total["diverged"]} diverged')


def main(args: argparse.Namespace) -> int:
    """Run ``furuta predict``; 2 on bad input (one line naming it)."""
    if not args.rig:
        return main_loop_runs(args)
    if args.scenario:
        print('furuta predict: --scenario is the loop of a bag of this project, not of a --rig episode',
              file=sys.stderr)
        return 2
    from furuta_bench.analysis import rig as rg
    from furuta_bench.analysis import rig_identify as ri
    from furuta_bench.analysis import rig_loop as rl
    from furuta_bench.analysis.dataio import DataError
    try:
        rig = rg.load_rig(args.rig)
        plant = args.plant or rig.plant_file
        if plant is None:
            raise DataError(f'--rig {args.rig}: rig.yaml names no plant: give --plant FILE')
        p = rg.plant_vector(plant)
        loaded = []
        for path in args.episodes:
            header, data, index = rg.read_columns(path, rig)
            loaded.append((path, header, data, index,
                           rg.episode_from_table(path, data, index, rig)))
    except DataError as exc:
        print(f'furuta predict: {exc}', file=sys.stderr)
        return 2
    scores = []
    for d in (args.out, args.plot):
        if d:
            pathlib.Path(d).mkdir(parents=True, exist_ok=True)
    for path, header, data, index, episode in loaded:
        predicted = rl.simulate_episode(p, episode, rig.law, rig.signs)[:, :2]
        score = {'episode': path, **rl.episode_scores(predicted, episode.measured),
                 'predicted_from_sample': rig.skip_samples}
        name = episode_name(path)
        if args.out:
            out = pathlib.Path(args.out) / f'{name}.csv'
            write_prediction(out, header, data, index, rig.skip_samples, predicted)
            score['prediction_csv'] = str(out)
        if args.plot:
            plot_prediction(pathlib.Path(args.plot) / f'{name}.png', episode.t, episode.measured,
                            predicted, (rig.columns['arm'], rig.columns['pendulum']),
                            f'{name}: %NRMSE {score["nrmse_pct"]:.2f}, R² {score["r2"]:.4f}')
        scores.append(score)
    report(args, str(plant), scores, ri.summary(scores))
    return 0
