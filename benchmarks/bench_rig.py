"""What identifying a rig and predicting its episodes cost: `python benchmarks/bench_rig.py`.

The QUBE-Servo v1 of examples/qube_servo_v1 with its 28 training episodes (data/): the wall and
CPU time of one `identify_rig` on all 28 (equation-error start plus closed-loop output error), and
of one closed-loop prediction of a 20 s episode (kernel compiled beforehand, as `furuta predict`
has it after its first call). The issue's budget: ≤ 60 s and ≤ 1 s, one core; BLAS is held to one
thread here so that the figure is a one-core figure.
"""

from __future__ import annotations

import os

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
os.environ.setdefault('OMP_NUM_THREADS', '1')

import pathlib  # noqa: E402
import time  # noqa: E402

from furuta_bench.analysis import rig as rg  # noqa: E402
from furuta_bench.analysis import rig_identify as ri  # noqa: E402
from furuta_bench.analysis import rig_loop as rl  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]


def timed(fn):
    """(result, wall s, CPU s of this process)."""
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w, time.process_time() - c


def main() -> None:
    """Print the two figures and the identified plant's training score."""
    rig = rg.load_rig(ROOT / 'examples' / 'qube_servo_v1')
    files = sorted((ROOT / 'data' / 'qube_koopman_train').glob('qube_*.csv.gz'))
    episodes, w_load, _ = timed(lambda: [rg.load_episode(p, rig) for p in files])
    p = rg.plant_vector(rig.plant_file)
    rl.simulate_episode(p, episodes[0], rig.law, rig.signs)  # compile (or load the cache)
    fit, w_id, c_id = timed(lambda: ri.identify_rig(episodes, rig))
    runs = 20
    _, w_pred, c_pred = timed(lambda: [rl.simulate_episode(p, episodes[i % len(episodes)], rig.law,
                                                           rig.signs) for i in range(runs)])
    s = ri.summary(fit['scores'])
    print(f'load 28 episodes: {w_load:.2f} s wall')
    print(f'identify from 28 episodes: {w_id:.1f} s wall, {c_id:.1f} s CPU, '
          f'{fit["evaluations"]} closed-loop evaluations (budget 60 s)')
    print(f'predict one 19 s episode (9500 samples): {1e3 * w_pred / runs:.1f} ms wall, '
          f'{1e3 * c_pred / runs:.1f} ms CPU (budget 1 s)')
    print(f'training %NRMSE {s["nrmse_pct_mean"]:.2f} ± {s["nrmse_pct_std"]:.2f}, R² {s["r2_mean"]:.4f}')


if __name__ == '__main__':
    main()
