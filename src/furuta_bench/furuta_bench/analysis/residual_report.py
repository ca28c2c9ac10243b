"""Reports of the residual search as text, JSON and plots.

:func:`format_report` prints one search (furuta_bench.analysis.residual.find_effects). For the Furuta
plant in closed loop (furuta_bench.analysis.weakform) one verdict heads each form; the rows (arm,
pendulum) follow with their searches. The plots show each row's held-out weak-form residual
before and after the effects added, against time, φ, φ̇, θ, θ̇, the command u and sgn(u) (window
means) and frequency, so structure that no effect explains can be seen.
"""

from __future__ import annotations

import json
import pathlib

import numpy as np

from furuta_bench.analysis import residual_structure as st


def format_param(p: float | tuple | None) -> str:
    """A grid value: a number, or a tuple of them (a bump's centre and width)."""
    if isinstance(p, (tuple, list)):
        return '(' + ', '.join(f'{x:.4g}' for x in p) + ')'
    return f'{p:.4g}'


def format_report(report: dict) -> str:
    """Text summary."""
    unit = report['unit']
    lines = [f'kind {report["kind"]}: fitted on {report["fit_samples"]} samples, held out '
             f'{report["validation_samples"]}']
    for step in report['steps']:
        lines.append(f'  round: {step["reason"]}')
        for c in step['candidates'][:5]:
            if 'reduction' in c:
                p = '' if c['param'] is None else f' (at {format_param(c["param"])})'
                change = -100 * c['reduction']  # a candidate can raise the held-out error too
                lines.append(f'      {c["effect"]:<29}{p:<16} held-out error {"−+"[change > 0]}'
                             f'{abs(change):5.1f} %  BIC gain {c["heldout_bic_gain"]:9.1f}')
            else:
                lines.append(f'      {c["effect"]:<29} {c["note"]}')
    for e in report['added']:
        phys = ', '.join(f'{k} = {v:.4g}' for k, v in e['physical'].items())
        coefs = ', '.join(f'{k.split(".")[-1]} = {v:.3g} ± {e["std"][k]:.2g}'
                          for k, v in e['coefficients'].items())
        if e.get('param_std'):
            values = e['param'] if isinstance(e['param'], (tuple, list)) else [e['param']]
            phys += ' (grid value ' + ', '.join(f'{v:.4g} ± {s:.2g}' for v, s in
                                                  zip(values, e['param_std'], strict=True)) + ')'
        lines.append(f'  added {e["effect"]}: {phys}  [{coefs}]')
    lines.append(f'  held-out RMS residual: {report["validation_rms_before"]:.4g} -> '
                 f'{report["validation_rms_after"]:.4g} {unit} '
                 f'(−{100 * report["error_reduction"]:.1f} %); relative '
                 f'{100 * report["validation_relative_before"]:.2f} % -> '
                 f'{100 * report["validation_relative_after"]:.2f} %')
    lines.append(f'  verdict: {report["verdict"]}')
    return '\n'.join(lines)



def furuta_json(report: dict) -> dict:
    """JSON-ready report: the verdict first, per-sample residuals left out."""
    rows = {row: {k: v for k, v in rep.items() if not k.startswith('residual_') and k != 'segments'}
            for row, rep in report['rows'].items()}
    return {'verdict': report['verdict'], 'kind': report['kind'], 'unit': report['unit'],
            'metric': 'held-out RMS of the weak-form rows (psi-weighted mean torques) [Nm]',
            'added': report['added'], 'base_friction': report['base_friction'], 'rows': rows}


def format_furuta(report: dict) -> str:
    """Text summary: the verdict, then each row's search."""
    lines = [f'verdict: {report["verdict"]}']
    for row, rep in report['rows'].items():
        lines.append(f'{row} row (weak form, held-out RMS of ψ-weighted torques):')
        lines += ['  ' + line for line in format_report(rep).splitlines()]
        lines += [f'  refused {r["effect"]}: {r["reason"]}; searched again without it'
                  for r in rep.get('refused', [])]
        lines += [f'  not told apart: {n["reason"]}' for n in rep.get('not_told_apart', [])]
        for s in rep['structure']:
            what = (f'R² {s["r2"]:.3f} (noise {s["noise_r2"]:.3f}, limit {s["noise_limit"]:.3f})'
                    if 'r2' in s else f'peak at {s["peak_hz"]:.3g} Hz, {s["peak_ratio"]:.0f}× the median')
            lines.append(f'    residual against {s["against"]}: {what}'
                         + ('  <- structure' if s['flagged'] else ''))
    return '\n'.join(lines)


def plot_furuta(report: dict, out_dir: str) -> list[str]:
    """``furuta_residual.png`` (one row of panels per equation) and ``report.json``."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from scipy import signal as sps
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = report['rows']
    # time, each axis but time, the residual × sgn φ̇ against the friction-signed axes, frequency
    columns = 1 + len(st.STRUCTURE_AXES) + len(st.FRICTION_SIGNED_AXES)
    fig, ax = plt.subplots(len(rows), columns, figsize=(3.7 * columns, 4 * len(rows)), squeeze=False)
    for i, (row, rep) in enumerate(rows.items()):
        segs = rep['segments']
        means = st.structure_axes(segs)
        axes = {'t [s]': (np.concatenate([s.t for s in segs]) - segs[0].t[0], False)}
        for name, x in means.items():
            unit = st.STRUCTURE_AXES[name][1]
            if name != 't':
                axes[f'{name} [{unit}]' if unit else name] = (x, False)
        for name in st.FRICTION_SIGNED_AXES:
            axes[f'{name}, residual × sgn φ̇' if name != 't' else 't [s], residual × sgn φ̇'] = (
                means[name], True)
        sign = np.sign(means['φ̇'])
        stride = float(np.median(np.diff(segs[0].t)))
        for r, name in ((rep['residual_before'], 'before'), (rep['residual_after'], 'after')):
            for j, (x, signed) in enumerate(axes.values()):
                ax[i, j].plot(x, (r * sign if signed else r) * 1e3, '.', ms=2, label=name)
            f, p = sps.welch(r, fs=1 / stride, nperseg=min(len(r), 256))
            ax[i, columns - 1].loglog(f[1:], p[1:], label=name)
        for j, label in enumerate([*axes, 'f [Hz]']):
            ax[i, j].set_xlabel(label)
            ax[i, j].set_ylabel(f'{row} residual [mNm]' if j < columns - 1 else 'PSD [Nm²/Hz]')
            ax[i, j].legend(markerscale=5, fontsize=8)
        ax[i, 0].set_title(f'{row} row: RMS {1e3 * rep["validation_rms_before"]:.3g} -> '
                           f'{1e3 * rep["validation_rms_after"]:.3g} mNm', fontsize=10)
    fig.suptitle(f'held-out residual: {report["verdict"]}', fontsize=10, wrap=True)
    fig.tight_layout()
    fig.savefig(out / 'furuta_residual.png', dpi=90)
    plt.close(fig)
    (out / 'report.json').write_text(json.dumps(furuta_json(report), indent=1, default=float))
    return [str(out / 'furuta_residual.png'), str(out / 'report.json')]
