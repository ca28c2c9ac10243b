"""Fuzz the bag reader and scorer with damaged MCAP bags (docs/runs_bags_scores.md#checksums).

    . env.sh && python benchmarks/fuzz_bags.py [N] [--seed S]

Writes one 3.8 s bag of three windows (16 KiB chunks), then N times: damages a copy (random
bytes changed, the file cut short, or a run of bytes zeroed; the kinds in turn), scores it and
checks that nothing raised and that every scored window equals its value from the undamaged
bag. Prints the tally per kind and every failing case; exits 1 if there was one.
"""

from __future__ import annotations

import argparse
import pathlib
import shutil
import sys
import tempfile
import time
import traceback

import numpy as np

from furuta_bench.analysis import score
from furuta_bench.bags import damage, mcap_storage


def scored(path: pathlib.Path) -> tuple[dict[tuple, np.ndarray], list[str]]:
    """Q per window key, and the problems."""
    problems: list[str] = []
    return {(w.cycle, w.scheme, w.repeat): w.Q for w in score.score_bag(path, problems=problems)}, problems


def main() -> int:
    """Run the fuzz and print the tally."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('n', nargs='?', type=int, default=10_000)
    parser.add_argument('--seed', type=int, default=0)
    args = parser.parse_args()
    mcap_storage.CHUNK_BYTES = 16 << 10
    rng = np.random.default_rng(args.seed)
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        whole = damage.write_three_window_bag(pathlib.Path(tmp) / 'whole')
        reference, problems = scored(whole)
        if problems or len(reference) != len(damage.WINDOWS):
            print(f'the undamaged bag does not score cleanly: {problems}')
            return 1
        original = (whole / 'whole.mcap').read_bytes()
        bag = pathlib.Path(tmp) / 'damaged'
        shutil.copytree(whole, bag)
        target = bag / 'whole.mcap'
        tally = {kind: {'bags': 0, 'all scored': 0, 'windows lost': 0, 'failures': 0}
                 for kind in damage.KINDS}
        failures = []
        for case in range(args.n):
            kind = damage.KINDS[case % len(damage.KINDS)]
            target.write_bytes(damage.damage(original, kind, rng))
            row = tally[kind]
            row['bags'] += 1
            try:
                got, problems = scored(bag)
            except Exception:  # noqa: BLE001 (the point: nothing may raise)
                failures.append(f'case {case} ({kind}): raised\n{traceback.format_exc()}')
                row['failures'] += 1
                continue
            wrong = [k for k, q in got.items() if k not in reference or not np.array_equal(q, reference[k])]
            if wrong or (len(got) < len(reference) and not problems):
                failures.append(f'case {case} ({kind}): windows {wrong} differ from the undamaged bag'
                                if wrong else f'case {case} ({kind}): windows lost without a problem')
                row['failures'] += 1
            elif len(got) == len(reference):
                row['all scored'] += 1
            else:
                row['windows lost'] += 1
    print(f'{args.n} damaged bags (seed {args.seed}) in {time.perf_counter() - started:.0f} s')
    print(f'{"damage":<10} {"bags":>6} {"all scored":>11} {"windows lost":>13} {"failures":>9}')
    for kind, row in tally.items():
        print(f'{kind:<10} {row["bags"]:>6} {row["all scored"]:>11} {row["windows lost"]:>13} '
              f'{row["failures"]:>9}')
    for f in failures[:20]:
        print(f)
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
