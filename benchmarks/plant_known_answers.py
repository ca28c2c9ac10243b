"""The weak-form identification's known answers: `python benchmarks/plant_known_answers.py`.

The plants of src/furuta_bench/test/test_plant_identify.py (Table C.2 and its scalings), each run
40 s in closed loop on the lockstep runner at 1 kHz and at 500 Hz, identified, and the error of
(I0, C1, C2R, g C2) and of the largest LQ gain's change printed as a Markdown table.
"""

from __future__ import annotations

import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / 'src' / 'furuta_bench' / 'test'))
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / 'tests'))

from test_plant_identify import CASES, closed_loop_run  # noqa: E402

from furuta_bench.analysis import plant_identify as pid  # noqa: E402
from furuta_controller.lq import design_lq  # noqa: E402


def main() -> None:
    """One row per plant, one column per rate."""
    print('| plant (Table C.2 scaled) | 1 kHz: I0, C1, C2R, g C2 [%]; LQ gains [%] | '
          '500 Hz: the same |')
    print('|---|---|---|')
    for case, scales in {'Table C.2': {}, **CASES}.items():
        cells = []
        for sample_time in (1e-3, 2e-3):
            run, sc = closed_loop_run(scales, sample_time)
            p = sc.plant
            truth = np.array([p.C3 + p.J, p.C1, p.C2 * p.R, p.g * p.C2])
            got = pid.identify_torque_runs([run])['values']
            err = 100 * (np.array([got[k] for k in ('I0', 'C1', 'C2R', 'GC2')]) / truth - 1)
            k_true = design_lq(p, sample_time=sample_time).K
            k_id = design_lq(pid.furuta_params(got), sample_time=sample_time).K
            gain = 100 * np.max(np.abs(k_id / k_true - 1))
            cells.append(', '.join(f'{e:+.2f}' for e in err) + f'; {gain:.2f}')
        print(f'| {case} | {cells[0]} | {cells[1]} |')


if __name__ == '__main__':
    main()
