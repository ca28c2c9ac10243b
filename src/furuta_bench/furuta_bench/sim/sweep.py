"""Sweeps: many scenarios from one base, run in parallel, one bag and one JSON per run.

A sweep file::

    base: {cycle: {kind: zero}, estimator: {model: lugre_freidovich}}   # or base_file: PATH
    decimate: 10                 # samples per recorded message (1: full rate)
    repeats: 3                   # optional: every run 3 times (NAME/r0..r2), seeds base.seed + k
    runs:                        # explicit runs ...
      - {name: nominal}
      - {name: sigma0_x10, scale: {estimator.params.sigma_0: 10}}
      - {name: sigma1_0, changes: {estimator.params.sigma_1: 0.0}}
    grid:                        # ... and/or the cartesian product of value lists
      estimator.model: [none, lugre_freidovich]

``changes`` sets dotted fields, ``scale`` multiplies the base value of a dotted field. Runs go to
local worker processes by default, or to a Dask distributed cluster (a LocalCluster on this
machine, or an existing scheduler by address) with the same results.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import itertools
import json
import os
import pathlib
import time
from collections.abc import Callable, Mapping
from typing import Any

import yaml

from furuta_bench.sim.scenario import Scenario, ScenarioError, load_scenario, scenario_from_mapping


@dataclasses.dataclass(frozen=True)
class SweepRun:
    """One run of a sweep: a name, the dotted changes to the base scenario, the repeat index.

    ``repeat`` goes into the bag's cycle markers, so the scorer groups repeats (eq. 3.21).
    """

    name: str
    changes: dict[str, Any]
    repeat: int = 0


@dataclasses.dataclass(frozen=True)
class Sweep:
    """A base scenario, its runs and how to record them."""

    base: Scenario
    runs: tuple[SweepRun, ...]
    decimate: int = 10


def _get_path(obj: Any, dotted: str) -> Any:
    for part in dotted.split('.'):
        obj = getattr(obj, part)
    return obj


def sweep_from_mapping(doc: Mapping[str, Any], root: pathlib.Path = pathlib.Path('.')) -> Sweep:
    """Build a sweep from a parsed YAML document; errors name the field."""
    if not isinstance(doc, Mapping):
        raise ScenarioError('sweep', doc, 'must be a mapping')
    unknown = set(doc) - {'base', 'base_file', 'runs', 'grid', 'decimate', 'repeats'}
    for key in sorted(unknown):
        raise ScenarioError(f'sweep.{key}', doc[key], 'unknown key')
    if 'base_file' in doc:
        base = load_scenario(root / doc['base_file'])
    else:
        base = scenario_from_mapping(doc.get('base') or {})
    runs: list[SweepRun] = []
    for i, entry in enumerate(doc.get('runs') or []):
        if not isinstance(entry, Mapping) or 'name' not in entry:
            raise ScenarioError(f'sweep.runs[{i}]', entry, 'must be a mapping with a name')
        changes = dict(entry.get('changes') or {})
        for key, factor in (entry.get('scale') or {}).items():
            changes[key] = _get_path(base, key) * factor
        runs.append(SweepRun(str(entry['name']), changes))
    grid = doc.get('grid') or {}
    if grid:
        keys = list(grid)
        for values in itertools.product(*(grid[k] for k in keys)):
            changes = dict(zip(keys, values, strict=True))
            runs.append(SweepRun(','.join(f'{k.split(".")[-1]}={v}' for k, v in changes.items()),
                                 changes))
    if not runs:
        raise ScenarioError('sweep.runs', [], 'no runs: give runs or grid')
    repeats = doc.get('repeats', 1)
    if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
        raise ScenarioError('sweep.repeats', repeats, 'must be a whole number >= 1')
    if repeats > 1:
        runs = repeated(runs, repeats, base.seed)
    names = [r.name for r in runs]
    for name in names:
        if names.count(name) > 1:
            raise ScenarioError('sweep.runs', name, 'run names must be unique')
    for run in runs:  # validate every run before any starts
        base.with_changes(**run.changes)
    decimate = doc.get('decimate', 10)
    if not isinstance(decimate, int) or decimate < 1:
        raise ScenarioError('sweep.decimate', decimate, 'must be a whole number >= 1')
    return Sweep(base=base, runs=tuple(runs), decimate=decimate)


def repeated(runs: list[SweepRun], repeats: int, seed: int) -> list[SweepRun]:
    """Each run ``repeats`` times, named ``NAME/rK``, with its own noise seed (seed + K)."""
    return [SweepRun(f'{r.name}/r{k}', {**r.changes, 'seed': seed + k}, k)
            for r in runs for k in range(repeats)]


def load_sweep(path: str | pathlib.Path) -> Sweep:
    """Read a sweep YAML file (``base_file`` is relative to it)."""
    path = pathlib.Path(path)
    return sweep_from_mapping(yaml.safe_load(path.read_text()) or {}, path.parent)


def run_one(base: Scenario, run: SweepRun, out_dir: str, decimate: int) -> dict[str, Any]:
    """Simulate one run, write its bag and JSON; returns the JSON result."""
    from furuta_bench.bags.bagio import write_tape
    from furuta_bench.sim.lockstep import simulate

    scenario = base.with_changes(**run.changes, name=run.name)
    started = time.perf_counter()
    tape = simulate(scenario=scenario)
    wall = time.perf_counter() - started
    Q = tape.error_matrix()
    run_dir = pathlib.Path(out_dir) / run.name
    run_dir.mkdir(parents=True, exist_ok=True)
    bag = run_dir / 'bag'
    if bag.exists():
        raise FileExistsError(f'{bag}: exists; use a new output directory')
    write_tape(tape, bag, decimate=decimate, repeat=run.repeat)
    result = {'name': run.name, 'changes': {k: v for k, v in run.changes.items()},
              'model': scenario.estimator.model, 'cycle': scenario.cycle.kind, 'repeat': run.repeat,
              'Q': Q.tolist(), 'Q11': float(Q[0, 0]), 'wall_s': round(wall, 3),
              'bag': str(bag)}
    (run_dir / 'result.json').write_text(json.dumps(result, indent=2))
    return result


def run_sweep(sweep: Sweep, out_dir: str | pathlib.Path, *, engine: str = 'local',
              workers: int | None = None, scheduler: str | None = None,
              progress: Callable[[int, int, dict[str, Any]], None] | None = None
              ) -> list[dict[str, Any]]:
    """Run all runs; results in the order of ``sweep.runs``.

    ``engine='local'``: a process pool of ``workers`` (default: all cores). ``engine='dask'``: a
    Dask distributed Client on ``scheduler`` (address of an existing cluster) or, without one, on a
    LocalCluster of ``workers`` single-threaded processes bound to 127.0.0.1.
    """
    out = str(pathlib.Path(out_dir))
    workers = workers or os.cpu_count() or 1
    results: dict[str, dict[str, Any]] = {}
    total = len(sweep.runs)
    if engine == 'local':
        with concurrent.futures.ProcessPoolExecutor(max_workers=workers) as pool:
            futures = {pool.submit(run_one, sweep.base, run, out, sweep.decimate): run
                       for run in sweep.runs}
            for future in concurrent.futures.as_completed(futures):
                result = future.result()
                results[result['name']] = result
                if progress:
                    progress(len(results), total, result)
    elif engine == 'dask':
        from distributed import Client, LocalCluster, as_completed

        cluster = None
        if scheduler is None:
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   host='127.0.0.1', dashboard_address=None)
        try:
            with Client(scheduler or cluster) as client:
                futures = [client.submit(run_one, sweep.base, run, out, sweep.decimate,
                                         pure=False) for run in sweep.runs]
                for future in as_completed(futures):
                    result = future.result()
                    results[result['name']] = result
                    if progress:
                        progress(len(results), total, result)
        finally:
            if cluster is not None:
                cluster.close()
    else:
        raise ValueError(f"engine = {engine!r}: must be 'local' or 'dask'")
    return [results[run.name] for run in sweep.runs]


def write_summary(results: list[dict[str, Any]], out_dir: str | pathlib.Path) -> dict[str, str]:
    """summary.json, a text table and a bar chart of Q11 per run (PNG)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    out = pathlib.Path(out_dir)
    (out / 'summary.json').write_text(json.dumps(results, indent=2))
    width = max(len(r['name']) for r in results)
    lines = [f"{'run':<{width}}  {'model':<26} {'cycle':<6} {'Q11 [rad^2]':>12} {'wall [s]':>8}"]
    lines += [f"{r['name']:<{width}}  {r['model']:<26} {r['cycle']:<6} {r['Q11']:>12.4e} "
              f"{r['wall_s']:>8.2f}" for r in results]
    (out / 'summary.txt').write_text('\n'.join(lines) + '\n')
    fig, ax = plt.subplots(figsize=(max(6.0, 0.5 * len(results)), 4.0))
    ax.bar(range(len(results)), [r['Q11'] for r in results])
    ax.set_xticks(range(len(results)), [r['name'] for r in results], rotation=60, ha='right')
    ax.set_yscale('log')  # the cycles' Q11 differ by decades; every Q11 is > 0
    ax.set_ylabel('Q11 [rad²] (eq. 3.20)')
    ax.set_title('sweep: mean squared arm error over the cycle window')
    fig.tight_layout()
    fig.savefig(out / 'summary.png', dpi=100)
    plt.close(fig)
    return {'json': str(out / 'summary.json'), 'table': str(out / 'summary.txt'),
            'plot': str(out / 'summary.png')}
