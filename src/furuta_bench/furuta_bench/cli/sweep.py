"""Run a sweep of scenarios (local processes, or a Dask cluster) with a progress bar.

Each run writes OUT/<name>/bag and OUT/<name>/result.json; the sweep writes OUT/summary.json,
OUT/summary.txt (the table, also printed) and OUT/summary.png (Q11 per run). See
furuta_bench.sim.sweep for the file format; examples/sweep_section_6_1.yaml varies the estimator's
LuGre parameters as section 6.1 does.
"""

from __future__ import annotations

import argparse
import pathlib
import sys

from furuta_friction.config import ConfigError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``furuta sweep``."""
    parser.add_argument('sweep', help='sweep YAML')
    parser.add_argument('-o', '--output', default='out/sweep', help='output directory (new)')
    parser.add_argument('--engine', choices=('local', 'dask'), default='local',
                        help='local processes (default) or a Dask distributed cluster')
    parser.add_argument('--workers', type=int, help='worker processes (default: all cores)')
    parser.add_argument('--scheduler', help='address of an existing Dask scheduler')


def progress_bar(done: int, total: int, result: dict) -> None:
    """One line per finished run, with a bar."""
    bar = '#' * round(20 * done / total)
    print(f"[{bar:<20}] {done}/{total} {result['name']}: Q11 = {result['Q11']:.4e} "
          f"({result['wall_s']:.2f} s)", file=sys.stderr, flush=True)


def main(args: argparse.Namespace) -> int:
    """Load, run, summarise."""
    from furuta_bench.sim.sweep import load_sweep, run_sweep, write_summary

    try:
        sweep = load_sweep(args.sweep)
    except (ConfigError, ValueError, OSError) as exc:
        print(f'furuta sweep: {args.sweep}: {exc}', file=sys.stderr)
        return 2
    out = pathlib.Path(args.output)
    if out.exists() and any(out.iterdir()):
        print(f'furuta sweep: -o {out}: exists and is not empty', file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    results = run_sweep(sweep, out, engine=args.engine, workers=args.workers,
                        scheduler=args.scheduler, progress=progress_bar)
    files = write_summary(results, out)
    print(pathlib.Path(files['table']).read_text(), end='')
    print(f"summary: {files['json']}, plot: {files['plot']}")
    return 0
