r"""Predict a rig's recorded episodes in closed loop: `furuta predict EPISODE... --rig DIR`.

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
    parser.add_argument('--rig', required=True, metavar='DIR', help='the rig folder (rig.yaml)')
    parser.add_argument('--plant', metavar='FILE', help="plant file (default: the rig's own)")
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


def main(args: argparse.Namespace) -> int:
    """Run ``furuta predict``; 2 on bad input (one line naming it)."""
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
    total = ri.summary(scores)
    if args.json:
        print(json.dumps({'plant': str(plant), 'episodes': scores, 'summary': total}, indent=1))
    else:
        for s in scores:
            flag = '  DIVERGED' if s['diverged'] else ''
            print(f'{episode_name(s["episode"])}: %NRMSE {s["nrmse_pct"]:.2f} (arm '
                  f'{s["nrmse_arm_pct"]:.2f}, pendulum {s["nrmse_pendulum_pct"]:.2f}), R² '
                  f'{s["r2"]:.4f}{flag}')
        print(f'{total["episodes"]} episodes: %NRMSE {total["nrmse_pct_mean"]:.2f} ± '
              f'{total["nrmse_pct_std"]:.2f}, R² {total["r2_mean"]:.4f}, '
              f'{total["diverged"]} diverged')
    return 0
