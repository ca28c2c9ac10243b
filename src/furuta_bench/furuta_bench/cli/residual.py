r"""Find what the model lacks: `furuta residual DATA... [--model PARAMS.yaml] [--json] [--report DIR]`.

Fits the current model to the data (the plant's inverse model of the run's kind, with the
identified friction of ``--model`` held fixed, or refitted without one), computes the residual,
tests the effect library (`furuta_bench/analysis/residual.py`, a registry) against it on data not used to
fit, adds the best effect while it pays, and reports the effects added with their parameters
and uncertainty, and the held-out error before and after, in the units of the data. With several
runs the last is held out (or give --validate); a single run is split into alternating time
blocks. ``--model-out`` writes the extended model: the friction estimator's parameters (where an
effect maps onto them) and the arm simulator's effects.

    furuta residual data/qube3_cable_return/cable_return_excerpt_raw.csv --kind free \
        --columns t=Time phi=theta --set J_arm=1.38e-4 --report out/cable
    furuta residual FIT_BAG --validate VAL_BAG --json        # closed-loop Furuta runs, by itself
    furuta residual qube_1.csv qube_2.csv --validate qube_3.csv --kind furuta \
        --columns t=t phi=theta theta=alpha voltage=plant_input --units theta=-1 \
        --set R_m=8.4 k_t=0.042 k_m=0.042 skip_s=1 v_stick=0.1 \
        --plant examples/plant_qube_servo.yaml --refit-friction
    furuta residual sysid.csv --validate energy_shaping.csv --kind gravity_joint \
        --columns t=time q=position q_dot=velocity torque=torque
    furuta residual EPISODE... --validate EPISODE... --rig examples/qube_servo_v1 --set v_stick=0.05

``--rig DIR`` takes a rig's episodes with its identified plant file as the base (its drive and
joint terms known) and judges each effect found by closed-loop prediction of the held-out
episodes (furuta_bench.analysis.rig_residual).

The furuta kind reads from ``--set``: ``skip_s`` (leave out the first seconds), ``R_m``, ``k_t``,
``k_m`` (a voltage column becomes motor torque with back-EMF), ``v_stick`` [rad/s] and
``arm_half_width_s`` / ``pendulum_half_width_s`` [s] (the windows of the weak form).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys

import numpy as np
import yaml

from furuta_bench.analysis.compensation import extended_model, parameters_file_text
from furuta_bench.analysis.dataio import DataError, load_run, parse_mapping, parse_values
from furuta_bench.analysis.residual_report import format_report


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``furuta residual``."""
    from furuta_bench.analysis import weakform  # noqa: F401 -- registers the Furuta rows' effects, named in --effects
    from furuta_bench.analysis.residual import KINDS, REGISTRY
    parser.add_argument('data', nargs='+', metavar='DATA', help='bags, .csv, .csv.gz or .mat files')
    parser.add_argument('--kind', choices=(*KINDS, 'furuta'),
                        help='kind of model (bags of arm runs say it; a bag of the topic contract '
                        'with the pendulum is the Furuta plant in closed loop, kind furuta)')
    parser.add_argument('--plant', metavar='PLANT.yaml',
                        help='furuta kind: the plant: section of a plant_sim parameters file '
                        "(default: Table C.2; with --rig, the rig's whole plant file)")
    parser.add_argument('--rig', metavar='DIR',
                        help="a rig folder (rig.yaml): its episodes on its identified plant, each "
                        'effect judged by closed-loop prediction of the --validate episodes')
    parser.add_argument('--refit-friction', action='store_true',
                        help='furuta kind: fit the arm\'s Coulomb and viscous levels instead of holding '
                        'the model\'s (Table C.2, or --model) fixed')
    parser.add_argument('--model', metavar='PARAMS.yaml',
                        help='identified friction (a friction_estimator parameters file, e.g. from '
                        '`furuta identify --yaml`), held fixed; without it the friction is refitted '
                        '(the furuta kind holds Table C.2 instead, unless --refit-friction)')
    parser.add_argument('--columns', nargs='+', metavar='NAME=COL')
    parser.add_argument('--units', nargs='+', metavar='NAME=UNIT')
    parser.add_argument('--set', nargs='+', metavar='KEY=VALUE', dest='meta',
                        help='facts about the runs, e.g. J_arm=1.38e-4 R_m=8.4')
    parser.add_argument('--validate', nargs='+', metavar='DATA', help='held-out runs')
    parser.add_argument('--effects', nargs='+', choices=sorted(REGISTRY), metavar='EFFECT',
                        help=f'test only these ({", ".join(sorted(REGISTRY))})')
    parser.add_argument('--min-gain', type=float, default=0.05,
                        help='least held-out error reduction for an effect to be added (0.05)')
    parser.add_argument('--smooth', type=float, default=0.02, metavar='S',
                        help='Savitzky-Golay window for the derivatives [s] (0.02)')
    parser.add_argument('--skip', type=float, default=0.0, metavar='S', help='leave out the first S s')
    parser.add_argument('--fit-fraction', type=float, default=0.6,
                        help='free arm: fit the simulation on this first part of the motion (0.6)')
    parser.add_argument('--json', action='store_true')
    parser.add_argument('--report', metavar='DIR', help='residual plots and report.json')
    parser.add_argument('--model-out', metavar='OUT.yaml', help='write the extended model')


def load_model(path: str) -> dict:
    """FrictionParams (and J_arm when given) from a parameters YAML."""
    from furuta_friction.params import FrictionParams
    doc = yaml.safe_load(pathlib.Path(path).read_text()) or {}
    if 'friction_estimator' in doc:
        doc = doc['friction_estimator'].get('ros__parameters', {})
    doc = dict(doc)
    doc.pop('model', None)
    J = doc.pop('J_arm', None)
    known = set(FrictionParams.field_names())
    unknown = sorted(set(doc) - known)
    if unknown:
        raise DataError(f'{path}: not friction parameters: {", ".join(unknown)}')
    out = {'friction': FrictionParams(**doc)}
    if J is not None:
        out['J_arm'] = float(J)
    return out


def plot_report(report: dict, fit_segs: list, val_segs: list, out_dir: str) -> list[str]:
    """Residual before and after against time, position, velocity, and as a spectrum."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from scipy import signal as sps
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t = np.concatenate([s.t for s in val_segs])
    pos = np.concatenate([s.signals['pos'] for s in val_segs])
    vel = np.concatenate([s.signals['vel'] for s in val_segs])
    rb, ra = report['residual_before'], report['residual_after']
    fig, ax = plt.subplots(2, 2, figsize=(11, 7))
    for r, label in ((rb, 'before'), (ra, 'after')):
        ax[0, 0].plot(t, r, '.', ms=1, label=label)
        ax[0, 1].plot(pos, r, '.', ms=1, label=label)
        ax[1, 0].plot(vel, r, '.', ms=1, label=label)
        dt = float(np.median(np.diff(val_segs[0].t)))
        f, p = sps.welch(r, fs=1 / dt, nperseg=min(len(r), 4096))
        ax[1, 1].loglog(f[1:], p[1:], label=label)
    for a, xl in zip(ax.flat, ('t [s]', 'position', 'velocity', 'f [Hz]'), strict=True):
        a.set_xlabel(xl)
        a.set_ylabel(f'residual [{report["unit"]}]' if xl != 'f [Hz]' else 'PSD')
        a.legend(markerscale=8)
    fig.suptitle(f'held-out residual: {report["verdict"]}')
    fig.tight_layout()
    fig.savefig(out / 'residual.png', dpi=100)
    plt.close(fig)
    clean = {k: v for k, v in report.items() if not k.startswith('residual_')}
    (out / 'report.json').write_text(json.dumps(clean, indent=1, default=float))
    return [str(out / 'residual.png'), str(out / 'report.json')]


def free_summary(f: dict) -> dict:
    """JSON-ready summary of a free-arm simulation search."""
    strip = ('simulated',)
    return {'steps': f['steps'], 'fit_until_s': float(f['t'][f['split_index']]),
            'before': {k: v for k, v in f['before'].items() if k not in strip},
            'after': {k: v for k, v in f['after'].items() if k not in strip}}


def format_free(f: dict) -> str:
    """Text summary of the simulation-error search of a free arm."""
    b, a = f['before'], f['after']
    lines = [f'simulation error (free arm, fitted up to t = {f["t"][f["split_index"]]:.3f} s, '
             'held out after):']
    lines += [f'  round: {s["reason"]}' for s in f['steps']]
    params = ', '.join(f'{k} = {v["value"]:.4g} ± {v["std"]:.2g}' for k, v in a['parameters'].items())
    lines.append(f'  model: rigid body + friction + {" + ".join(a["terms"]) or "nothing"}: {params}')
    lines.append(f'  held-out RMS of φ: {b["heldout_rms_rad"]:.4g} -> {a["heldout_rms_rad"]:.4g} rad; '
                 f'resting angle {b["final_angle_rad"]:.4f} -> {a["final_angle_rad"]:.4f} rad '
                 f'(measured {a["measured_final_angle_rad"]:.4f})')
    return '\n'.join(lines)


def write_model_out(path: str, report: dict, model: dict | None) -> None:
    """``--model-out``: the extended model as a ROS 2 parameters file."""
    pathlib.Path(path).write_text(parameters_file_text(extended_model(report, model)))
    print(f'furuta residual: extended model in {path}', file=sys.stderr)


def _is_furuta(runs: list) -> bool:
    """A run of the whole pendulum: both angles and a torque, and no arm experiment's kind."""
    return all(r.meta.get('kind') in (None, 'furuta') and 'theta' in r.columns for r in runs)


def furuta_main(args: argparse.Namespace, runs: list, held: list, model: dict | None) -> int:
    """The Furuta plant in closed loop: weak form of both rows (furuta_bench.analysis.weakform)."""
    from furuta_bench.analysis import weakform as wf
    from furuta_bench.analysis.residual_report import format_furuta, furuta_json, plot_furuta
    from furuta_friction.params import FrictionParams
    try:
        runs, held = [wf.prepared_run(r) for r in runs], [wf.prepared_run(r) for r in held]
        for r in runs + held:
            if 'torque' not in r.columns:
                raise DataError(f'{r.source}: no /furuta/applied_torque (nor /furuta/arm_torque), nor '
                                'a voltage column: the furuta kind needs what was applied')
        plant = wf.load_plant(args.plant) if args.plant else None
        friction = None if args.refit_friction else (model or {}).get('friction', FrictionParams())
        windows = weak_windows(runs[0].meta if runs else {})
        report = wf.find_furuta(runs, held, plant=plant or wf.FurutaParams(), friction=friction,
                                min_gain=args.min_gain, only=args.effects, **windows)
    except (DataError, ValueError, OSError) as exc:
        print(f'furuta residual: {exc}', file=sys.stderr)
        return 2
    print(json.dumps(furuta_json(report), indent=1, default=float) if args.json
          else format_furuta(report))
    if args.report:
        for path in plot_furuta(report, args.report):
            print(f'furuta residual: wrote {path}', file=sys.stderr)
    if args.model_out:
        write_model_out(args.model_out, report, model)
    return 0


def weak_windows(meta: dict) -> dict:
    """The weak form's windows from ``--set`` (v_stick, arm_/pendulum_half_width_s), checked."""
    from furuta_bench.analysis import weakform as wf
    windows = {'v_stick': meta.get('v_stick'),
               'arm_half_width_s': meta.get('arm_half_width_s', wf.ARM_HALF_WIDTH_S),
               'pendulum_half_width_s': meta.get('pendulum_half_width_s', wf.PENDULUM_HALF_WIDTH_S)}
    for name, value in windows.items():
        if value is not None and not (isinstance(value, float) and value > 0):
            raise DataError(f'--set {name}={value!r}: must be a number > 0')
    return windows


def rig_main(args: argparse.Namespace) -> int:
    """``--rig DIR``: the rig's episodes on its plant file, effects judged in closed loop."""
    from furuta_bench.analysis import rig as rg
    from furuta_bench.analysis import rig_residual as rr
    from furuta_bench.analysis import weakform as wf
    from furuta_bench.analysis.residual_report import format_furuta, furuta_json, plot_furuta
    try:
        for flag, given in (('--refit-friction', args.refit_friction), ('--model', args.model),
                            ('--kind', args.kind not in (None, 'furuta')), ('--columns', args.columns),
                            ('--units', args.units)):
            if given:
                raise DataError(f"{flag} does not go with --rig (the rig's plant file and rig.yaml say it)")
        rig = rg.load_rig(args.rig)
        plant_file = args.plant or rig.plant_file
        if plant_file is None:
            raise DataError(f'--rig {args.rig}: rig.yaml names no plant: give --plant FILE')
        if not args.validate:
            raise DataError('--rig needs --validate EPISODE...: the held-out episodes, predicted '
                            'in closed loop to judge each effect')
        p = rg.plant_vector(plant_file)
        runs = [rr.rig_run(x, rig, p) for x in args.data]
        held = [rr.rig_run(x, rig, p) for x in args.validate]
        episodes = [rg.load_episode(x, rig) for x in args.validate]
        report = wf.find_furuta(runs, held, plant=wf.load_plant(str(plant_file)),
                                friction=rr.base_friction(p), friction_model='coulomb_tanh',
                                min_gain=args.min_gain,
                                only=args.effects, **weak_windows(parse_values(args.meta, '--set')))
        judged = rr.judge_in_closed_loop(report['added'], plant_file, episodes, rig, p)
    except (DataError, ValueError, OSError) as exc:
        print(f'furuta residual: {exc}', file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps({**furuta_json(report), 'plant': str(plant_file), 'closed_loop': judged},
                         indent=1, default=float))
    else:
        print(format_furuta(report))
        print(rr.format_judgement(judged))
    if args.report:
        for path in plot_furuta(report, args.report):
            print(f'furuta residual: wrote {path}', file=sys.stderr)
    if args.model_out:
        write_model_out(args.model_out, report, {'friction': rr.base_friction(p)})
    return 0


def main(args: argparse.Namespace) -> int:
    """Load, split, search, report."""
    from furuta_bench.analysis import free_arm
    from furuta_bench.analysis import residual as rs
    if args.rig:
        return rig_main(args)
    try:
        meta = parse_values(args.meta, '--set')
        if args.kind:
            meta['kind'] = args.kind
        model = load_model(args.model) if args.model else None
        if model:
            meta.update(model)
        columns, units = parse_mapping(args.columns, '--columns'), parse_mapping(args.units, '--units')
        runs = [load_run(p, columns=columns, units=units, meta=meta) for p in args.data]
        held = [load_run(p, columns=columns, units=units, meta=meta) for p in args.validate or []]
        if args.kind == 'furuta' or (not args.kind and _is_furuta(runs + held)):
            return furuta_main(args, runs, held, model)
        for r in runs + held:
            if r.meta.get('kind') == 'arm' and 'friction' not in r.meta and model:
                r.meta.update(model)
        segs = [rs.segment_of(r, skip_s=args.skip, smooth_s=args.smooth) for r in runs]
        if held:
            fit, val = segs, [rs.segment_of(r, skip_s=args.skip, smooth_s=args.smooth) for r in held]
        elif len(segs) > 1:
            fit, val = segs[:-1], segs[-1:]
        else:
            fit, val = (list(x) for x in zip(rs.split_blocks(segs[0]), strict=True))
        report = rs.find_effects(fit, val, min_gain=args.min_gain, only=args.effects)
        free = [free_arm.free_response(r, fit_fraction=args.fit_fraction, min_gain=args.min_gain)
                for r in runs if r.meta.get('kind') == 'free']
    except (DataError, ValueError, OSError) as exc:
        print(f'furuta residual: {exc}', file=sys.stderr)
        return 2
    if args.json:
        clean = {k: v for k, v in report.items() if not k.startswith('residual_')}
        clean['simulation'] = [free_summary(f) for f in free]
        print(json.dumps(clean, indent=1, default=float))
    else:
        print('inverse model (residual of the arm equation from smoothed derivatives):')
        print(format_report(report))
        for f in free:
            print(format_free(f))
    if args.report:
        for path in plot_report(report, fit, val, args.report):
            print(f'furuta residual: wrote {path}', file=sys.stderr)
    if args.model_out:
        write_model_out(args.model_out, report, model)
    return 0
