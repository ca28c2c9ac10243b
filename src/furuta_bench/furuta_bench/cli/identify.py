r"""Identify friction from recorded runs (chapter 4): `furuta identify DATA... [--json] [--plots DIR]`.

DATA are bags (their ``furuta.experiment`` metadata says what experiment each is), CSV or MAT
files (give ``--kind`` and a column mapping). Estimates come with their uncertainty (spread over
repeats, or the fit's standard error), the passivity and dissipativity verdict of eq. 1.5 for
the assembled LuGre set, and ``--yaml OUT`` writes it as a parameters file for the friction
estimator node. ``--simulate DIR`` first runs the chapter 4 experiments on the simulated arm and
records them as bags into DIR (then identifies them).

    furuta identify --simulate out/id --plots out/id/plots --yaml out/id/friction.yaml
    furuta identify DATA_EMPS.mat --kind idim --columns t=t q=qm input=vir --set force_gain=35.15 \\
        --validate DATA_EMPS_PULSES.mat
    furuta identify qube_*.csv --kind dc_motor --columns t=t phi=theta theta=alpha voltage=plant_input \\
        --set R_m=8.4 k_t=0.042 k_m=0.042
    furuta identify sysid_pd_swingup_measured.csv --kind gravity_joint \\
        --columns t=time q=position q_dot=velocity torque=torque --validate energy_shaping_measured.csv
    furuta identify data/qube_koopman_train/*.csv.gz --kind furuta --rig examples/qube_servo_v1 \\
        --plant-out out/qube_plant.yaml --folds 4

``--kind furuta`` identifies a rig's whole plant (eqs. 2.25/2.26, arm and pendulum friction) from
closed-loop runs: with ``--rig DIR``, voltage-driven episodes with the rig's controller in the
loop (the drive too); without it, runs carrying the arm torque (bags of the topic contract), in
the weak form. ``--plant-out`` writes a plant_sim parameters file (docs/rig_identification.md).

    furuta identify out/run1 --kind furuta --plant-out out/plant.yaml     # a bag of the graph
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys

import numpy as np

from furuta_bench.analysis.dataio import DataError, load_run, load_runs, parse_mapping, parse_values


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``furuta identify``."""
    from furuta_bench.analysis.identification import KINDS
    parser.add_argument('data', nargs='*', metavar='DATA', help='bags, .csv, .csv.gz or .mat files')
    parser.add_argument('--kind', choices=(*KINDS, 'furuta'),
                        help='experiment kind of all DATA (bags say it); furuta: the whole plant')
    parser.add_argument('--rig', metavar='DIR', help='--kind furuta: the rig folder (rig.yaml); '
                        'without it the runs must carry the arm torque (bags, or a torque column)')
    parser.add_argument('--plant-out', metavar='FILE', help='--kind furuta: write the plant file')
    parser.add_argument('--folds', type=int, default=0, metavar='K',
                        help='--kind furuta: also K-fold cross-validation by episode')
    parser.add_argument('--columns', nargs='+', metavar='NAME=COL', help='column mapping for CSV/MAT')
    parser.add_argument('--units', nargs='+', metavar='NAME=UNIT', help='e.g. phi=deg torque=mNm')
    parser.add_argument('--set', nargs='+', metavar='KEY=VALUE', dest='meta',
                        help='experiment facts, e.g. K_p=5 or force_gain=35.15')
    parser.add_argument('--validate', nargs='+', metavar='DATA', help='validation runs (idim)')
    parser.add_argument('--J-arm', type=float, default=0.0014, help='arm inertia [kg m²] (0.0014)')
    parser.add_argument('--quantization', type=float, default=1e-4, help='encoder step [rad] (1e-4)')
    parser.add_argument('--simulate', metavar='DIR', help='record the chapter 4 experiments on the '
                        'simulated arm into DIR first, and identify them')
    parser.add_argument('--json', action='store_true', help='print the full result as JSON')
    parser.add_argument('--plots', metavar='DIR', help='write φ̇-vs-M and steady-state-map plots')
    parser.add_argument('--yaml', metavar='OUT', help='write a friction_estimator parameters YAML')


def _format(result: dict) -> str:
    lines = []
    for name, e in result['estimates'].items():
        std = '' if e['std'] is None else f' ± {e["std"]:.3g}'
        lines.append(f'  {name:<26} {e["value"]:.5g}{std}  (n = {e["n"]}; {e["method"]})')
    if 'verdict' in result:
        v = result['verdict']
        lines.append(f'  passivity (1.5): {"holds" if v["passive_1_5"] else "violated"} on '
                     f'{100 * v["passive_fraction"]:.0f} % of the velocity grid; dissipative: '
                     f'{"yes" if v["dissipative"] else "no"}')
    for run in result.get('idim', {}).get('runs', []):
        fit = ', '.join(f'{k} = {p["value"]:.4g} ± {p["std"]:.2g}' for k, p in run['fit'].items())
        lines.append(f'  IDIM-LS {pathlib.Path(run["source"]).name}: {fit}')
        for v in [run] + run['validation']:
            lines.append(f'    {"estimation" if v is run else "validation"} '
                         f'{pathlib.Path(v["source"]).name}: relative error '
                         f'{100 * v["relative_error"]:.2f} % '
                         f'({100 * v["relative_error_filtered"]:.2f} % against the filtered force)')
    dc = result.get('dc_motor')
    if dc:
        for r in dc['runs']:
            lines.append(f'  {pathlib.Path(r["source"]).name}: F_c = {r["F_c_nm"]:.3e} ± '
                         f'{r["F_c_std_nm"]:.1e} Nm, back-EMF+viscous '
                         f'{r["back_emf_plus_viscous_v_s_per_rad"]:.4f} V s/rad, '
                         f'fit error {100 * r["relative_error"]:.1f} % '
                         f'({100 * r["relative_error_without_coulomb"]:.1f} % without F_c)')
        f = dc['F_c']
        lines.append(f'  F_c over {f["n"]} runs: {f["value"]:.3e} ± {f["std"] or math.nan:.1e} Nm')
    gj = result.get('gravity_joint')
    if gj:
        lines.append(f'  gravity-loaded joint: {gj["model"]}')
        for run in gj['runs']:
            values = ', '.join(f'{k} = {v["value"]:.4g} ± {v["std"]:.1g}' for k, v in run['fit'].items())
            lines.append(f'  {pathlib.Path(run["source"]).name}: {values}; fit error '
                         f'{100 * run["relative_error"]:.1f} %')
            for v in run['validation']:
                lines.append(f'    validation {pathlib.Path(v["source"]).name}: relative error '
                             f'{100 * v["relative_error"]:.1f} %')
    return '\n'.join(lines)


def identify_furuta_torque(args: argparse.Namespace) -> int:
    """``--kind furuta`` on torque-driven runs (bags, or files mapped onto phi, theta, torque)."""
    import yaml

    from furuta_bench.analysis import plant_identify as pid
    try:
        columns, units = parse_mapping(args.columns, '--columns'), parse_mapping(args.units, '--units')
        runs = [load_run(p, columns=columns, units=units) for p in args.data]
        result = pid.identify_torque_runs(runs)
        doc = pid.plant_document(result['values'])
    except DataError as exc:
        print(f'furuta identify: {exc}', file=sys.stderr)
        return 2
    if args.plant_out:
        try:
            pathlib.Path(args.plant_out).write_text(
                f'# Identified by `furuta identify --kind furuta` from {len(runs)} torque-driven runs\n'
                '# (docs/rig_identification.md). A plant_sim parameters file.\n'
                + yaml.safe_dump(doc, sort_keys=False))
        except OSError as exc:
            print(f'furuta identify: --plant-out {args.plant_out}: {exc.strerror}', file=sys.stderr)
            return 1
        print(f'furuta identify: plant written to {args.plant_out}', file=sys.stderr)
    if args.json:
        print(json.dumps({**result, 'plant': doc}, indent=1, default=float))
        return 0
    print(f'identified from {len(runs)} torque-driven runs ({result["windows"][0]} arm, '
          f'{result["windows"][1]} pendulum windows):')
    for name, unit in pid.NAMES:
        print(f'  {name:<8} {result["values"][name]:.5g} ± {result["std"][name]:.2g} {unit}')
    return 0


def identify_furuta(args: argparse.Namespace) -> int:
    """``--kind furuta``: the rig's plant from its episodes; 2 on bad input (one line)."""
    import yaml

    from furuta_bench.analysis import rig as rg
    from furuta_bench.analysis import rig_identify as ri
    from furuta_bench.analysis import rig_loop as rl
    if not args.rig:
        return identify_furuta_torque(args)
    try:
        if args.folds < 0 or args.folds == 1:
            raise DataError(f'--folds {args.folds}: 0 (none) or at least 2')
        rig = rg.load_rig(args.rig)
        episodes = [rg.load_episode(path, rig) for path in args.data]
        if not episodes:
            raise DataError('no DATA: give the episode files')
        fit = ri.identify_rig(episodes, rig)
        doc = rg.plant_document(fit['vector'], rig)
        cv = ri.cross_validate(episodes, rig, args.folds) if args.folds else None
    except DataError as exc:
        print(f'furuta identify: {exc}', file=sys.stderr)
        return 2
    names = [n for n, _, _ in rl.PARAMETERS]
    result = {'parameters': {n: {'value': float(v), 'std': float(s), 'unit': u}
                             for (n, u, _), v, s in zip(rl.PARAMETERS, fit['vector'], fit['std'],
                                                        strict=True)},
              'start': dict(zip(names, map(float, fit['start']), strict=True)),
              'training': ri.summary(fit['scores']),
              'training_from_start': ri.summary(fit['start_scores']), 'plant': doc}
    if cv:
        result['cross_validation'] = {'folds': args.folds, **cv['summary'],
                                      'spread': dict(zip(names, map(float, np.std(cv['vectors'], 0)),
                                                         strict=True))}
    if args.plant_out:
        head = (f'# Identified by `furuta identify --kind furuta --rig {args.rig}` from '
                f'{len(episodes)} episodes\n# (docs/rig_identification.md). A plant_sim parameters '
                'file:\n# plant_sim, the lockstep runner, the controller and the observer read it.\n')
        try:
            pathlib.Path(args.plant_out).write_text(head + yaml.safe_dump(doc, sort_keys=False))
        except OSError as exc:
            print(f'furuta identify: --plant-out {args.plant_out}: {exc.strerror}', file=sys.stderr)
            return 1
        print(f'furuta identify: plant written to {args.plant_out}', file=sys.stderr)
    if args.json:
        print(json.dumps(result, indent=1, default=float))
        return 0
    print(f'identified from {len(episodes)} episodes ({fit["evaluations"]} closed-loop evaluations):')
    for (name, unit, what), v, s in zip(rl.PARAMETERS, fit['vector'], fit['std'], strict=True):
        std = '' if not math.isfinite(s) else f' ± {s:.2g}'
        print(f'  {name:<6} {v:.5g}{std} {unit}  ({what})')
    for label, key in (('equation-error start', 'training_from_start'), ('identified', 'training')):
        t = result[key]
        print(f'  {label}: training episodes %NRMSE {t["nrmse_pct_mean"]:.2f} ± '
              f'{t["nrmse_pct_std"]:.2f}, R² {t["r2_mean"]:.4f}, {t["diverged"]} diverged')
    if cv:
        c = result['cross_validation']
        print(f'  {args.folds}-fold cross-validation: held-out %NRMSE {c["nrmse_pct_mean"]:.2f} ± '
              f'{c["nrmse_pct_std"]:.2f}, R² {c["r2_mean"]:.4f}, {c["diverged"]} diverged')
    return 0


def main(args: argparse.Namespace) -> int:
    """Load (or simulate), identify, print, write."""
    if args.kind == 'furuta':
        return identify_furuta(args)
    from furuta_bench.analysis.identification import (
        ArmSetup,
        chapter4_experiments,
        estimator_parameters,
        identify_runs,
        plot_identification,
        write_arm_bag,
    )
    paths = list(args.data)
    try:
        if args.simulate:
            out = pathlib.Path(args.simulate)
            out.mkdir(parents=True, exist_ok=True)
            experiments = chapter4_experiments(ArmSetup(quantization=args.quantization,
                                                        J_arm=args.J_arm))
            for i, (meta, tape) in enumerate(experiments):
                path = out / f'{i:03d}_{meta["kind"]}'
                if not path.exists():
                    write_arm_bag(meta, tape, path, decimate=10)
                paths.append(str(path))
            print(f'furuta identify: {len(experiments)} simulated experiments recorded in {out}',
                  file=sys.stderr)
        if not paths:
            print('furuta identify: no DATA (give files, or --simulate DIR)', file=sys.stderr)
            return 2
        columns, units, meta = parse_mapping(args.columns, '--columns'), \
            parse_mapping(args.units, '--units'), parse_values(args.meta, '--set')
        if args.kind:
            meta['kind'] = args.kind
        runs = [r for p in paths for r in load_runs(p, columns=columns, units=units, meta=meta)]
        validation = [load_run(p, columns=columns, units=units, meta=meta) for p in args.validate or []]
        result = identify_runs(runs, J_arm=args.J_arm, quantization=args.quantization,
                               validation=validation)
    except (DataError, ValueError) as exc:
        print(f'furuta identify: {exc}', file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(result, indent=1, default=float))
    else:
        print(f'identified from {len(runs)} runs:')
        print(_format(result))
    if args.plots:
        for path in plot_identification(runs, result, args.plots):
            print(f'furuta identify: plot {path}', file=sys.stderr)
    if args.yaml:
        try:
            pathlib.Path(args.yaml).write_text(estimator_parameters(result))
        except DataError as exc:
            print(f'furuta identify: --yaml: {exc}', file=sys.stderr)
            return 1
        print(f'furuta identify: parameters for the friction estimator in {args.yaml}', file=sys.stderr)
    return 0


