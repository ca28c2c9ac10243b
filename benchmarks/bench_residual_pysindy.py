"""The closed-loop residual search against PySINDy's weak form, on the same runs and terms.

    . env.sh && python benchmarks/bench_residual_pysindy.py     # about 3 min on 2 cores

The runs are bench_residual.py's (furuta_bench.sim.closedloop_runs: Table C.2 plant balanced by
LQ, 2π/4096 encoders, device velocities, torque reported as commanded, 4 mNm PRBS dither,
1 kHz; fit on a 60 s chirp, validated on a 20 s step run), one undeclared effect each.

**This tool**: ``furuta residual``'s Furuta kind (furuta_bench.analysis.weakform.find_furuta).

**PySINDy 2.1, weak form** (``WeakPDELibrary`` over a ``CustomLibrary``, STLSQ): per row the
nominal model is subtracted in generalised momenta, z(t) = p(t) − ∫ (known forcing) dt with
the same p_φ, p_θ and forcing as this tool (weakform.momentum_balance; the arm's forcing is the
reported torque less the model's friction), so that ż is what the model lacks; PySINDy fits
ż = Σ ξ_k f_k on the candidate terms of this tool's families:

- arm: u (gain error), u̇ (drive lag or dead time, to first order), φ̇|φ̇| (drag), F(φ̇) t
  (drift), sgn φ̇ and φ̇ (friction levels), cos/sin nφ for n = 1..16 (ripple), F(φ̇) cos/sin nφ for
  n = 1..4 (friction in φ), F(φ̇) times raised-cosine bumps over a grid of centres and widths
  (a friction spot), with F the model's friction;
- pendulum: θ̇ and sgn θ̇ (joint friction).

Each feature is scaled to unit RMS on the fit run, so a coefficient is the term's RMS torque
[Nm] (u̇ is the Savitzky-Golay derivative of u over 30 ms). STLSQ's threshold and ridge weight
are set as a careful user would, on the clean run: the first pair, by threshold 0.5, 1, 2, 4
mNm and then ridge 1e-3, 1e-2, at which the clean run keeps no term beyond the friction levels
(without a ridge the many nearly collinear terms over the run's range of φ keep 30-70 terms with
coefficients of several Nm at any threshold), then held for every run. Two variants, each
with its own setting: all samples, and the stick phases (|φ̇| < 0.05 rad/s) left out by hand
(the run cut into 0.5 s pieces; pieces in which the arm sticks dropped). The family of the
largest kept term (friction levels aside) is reported as what PySINDy found; the tool's side
is what ``furuta residual`` adds.
"""

from __future__ import annotations

import os
import sys
import warnings

os.environ.setdefault('OMP_NUM_THREADS', '1')
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

import numpy as np  # noqa: E402
import pysindy as ps  # noqa: E402
from bench_residual import CASES, describe  # noqa: E402

from furuta_bench.analysis import residual as rs  # noqa: E402
from furuta_bench.analysis import weakform as wf  # noqa: E402
from furuta_bench.sim.closedloop_runs import simulated_pair  # noqa: E402
from furuta_friction import lugre  # noqa: E402
from furuta_friction.params import FrictionParams  # noqa: E402
from furuta_plant_sim.model import FurutaParams  # noqa: E402

THRESHOLDS_NM = (5e-4, 1e-3, 2e-3, 4e-3)
RIDGES = (1e-3, 1e-2)
PIECE_S = 0.5
STICK_RAD_S = 0.05
HALF_WIDTH_S = {'arm': 0.08, 'pendulum': 0.15}
BUMP_CENTRES = np.linspace(-1.0, 1.0, 9)
BUMP_WIDTHS = (0.2, 0.4, 0.8)

#: which family each candidate term belongs to (the name of this tool's effect)
FAMILY = {'u': 'motor_gain_error', 'u_dot': 'drive lag / dead time', 'drag': 'quadratic_drag',
          'drift': 'friction_drift', 'sgn': 'friction_level', 'vel': 'friction_level',
          'ripple': 'torque_ripple', 'posfric': 'position_friction', 'bump': 'friction_bump',
          'theta_dot': 'pendulum_joint_friction', 'sgn_theta_dot': 'pendulum_joint_friction'}


def arm_terms(sig: dict[str, np.ndarray], friction: FrictionParams) -> dict[str, np.ndarray]:
    """Candidate terms of the arm row, per sample."""
    v, phi, u, t = sig['vel'], sig['phi'], sig['u'], sig['t']
    shape = lugre.steady_state_force(v, friction)
    terms = {'u': u, 'u_dot': rs.smoothed_derivatives(t, u, 0.03)[0], 'drag': v * np.abs(v),
             'drift': shape * t, 'sgn': np.sign(v), 'vel': v}
    for n in range(1, 17):
        terms[f'ripple_cos{n}'], terms[f'ripple_sin{n}'] = np.cos(n * phi), np.sin(n * phi)
    for n in range(1, 5):
        terms[f'posfric_cos{n}'], terms[f'posfric_sin{n}'] = shape * np.cos(n * phi), shape * np.sin(n * phi)
    for c in BUMP_CENTRES:
        for w in BUMP_WIDTHS:
            terms[f'bump_{c:+.2f}_{w:.1f}'] = shape * wf.bump(phi, float(c), float(w))
    return terms


def row_data(run, plant: FurutaParams, friction: FrictionParams
             ) -> tuple[dict[str, tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]], np.ndarray]:
    """Per row (t, z, terms), z = p − ∫ known forcing so that ż is what the model lacks; and φ̇."""
    p_phi, p_theta, dL_dtheta, sig = wf.momentum_balance(run, plant)
    t = run.t
    dt = np.diff(t, prepend=t[0])
    forcing = sig['u'] - lugre.steady_state_force(sig['vel'], friction)
    rows = {'arm': (t, p_phi - np.cumsum(forcing * dt), arm_terms(sig, friction)),
            'pendulum': (t, p_theta - np.cumsum(dL_dtheta * dt),
                         {'theta_dot': sig['theta_dot'], 'sgn_theta_dot': np.sign(sig['theta_dot'])})}
    return rows, sig['vel']


def pieces(t: np.ndarray, z: np.ndarray, inputs: np.ndarray, vel: np.ndarray | None
           ) -> tuple[list, list, np.ndarray]:
    """Equal-length pieces of the run (PySINDy's weak library takes one grid).

    With ``vel``, the pieces in which the arm sticks are left out.
    """
    n = int(round(PIECE_S / float(np.median(np.diff(t)))))
    xs, us = [], []
    for i in range(0, len(t) - n + 1, n):
        if vel is not None and np.min(np.abs(vel[i:i + n])) < STICK_RAD_S:
            continue
        xs.append(z[i:i + n, None])
        us.append(inputs[i:i + n])
    return xs, us, t[:n] - t[0]


def select(i: int, n_inputs: int):
    """A library function of all 1 + n_inputs inputs (z, then the terms) that returns term i.

    CustomLibrary applies an k-argument function to every combination of k inputs; one of
    1 + n arguments has exactly one combination, so each term enters once and z itself not.
    """
    args = ', '.join(f'a{k}' for k in range(n_inputs + 1))
    return eval(f'lambda {args}: a{i + 1}')  # noqa: S307 -- the arity must be literal


def pysindy_fit(t, z, terms: dict[str, np.ndarray], row: str, vel: np.ndarray | None,
                threshold_nm: float, ridge: float) -> dict[str, float]:
    """Kept terms and their RMS torque [Nm], largest first."""
    names = list(terms)
    scale = np.array([max(float(np.sqrt(np.mean(terms[k] ** 2))), 1e-12) for k in names])
    inputs = np.column_stack([terms[k] / s for k, s in zip(names, scale, strict=True)])
    xs, us, grid = pieces(t, z, inputs, vel)
    if not xs:
        return {}
    n_in = inputs.shape[1]
    functions = [select(i, n_in) for i in range(n_in)]
    labels = [(lambda *a, name=name: name) for name in names]
    library = ps.CustomLibrary(library_functions=functions, function_names=labels)
    weak = ps.WeakPDELibrary(function_library=library, spatiotemporal_grid=grid, K=8,
                             H_xt=[HALF_WIDTH_S[row]], p=4)
    model = ps.SINDy(feature_library=weak, optimizer=ps.STLSQ(threshold=threshold_nm, alpha=ridge))
    np.random.seed(0)  # the weak library places its test-function windows at random
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        model.fit(xs, t=grid, u=us)
    coef = model.coefficients()[0]
    # the library's single-input functions come out once per input and in input order
    kept = {names[i]: float(-coef[i]) for i in range(n_in) if coef[i] != 0.0}
    return dict(sorted(kept.items(), key=lambda kv: -abs(kv[1])))


def first_family(kept: dict[str, float]) -> str:
    """The family of the largest kept term, friction levels aside."""
    for name in kept:
        # a term is named by its family's key, or by that key and a suffix (ripple_cos3, bump_+0.25_0.4)
        family = FAMILY.get(name) or FAMILY.get(name.split('_')[0], name)
        if family != 'friction_level':
            return family
    return 'nothing'


def find(data: tuple[dict, np.ndarray], drop_sticking: bool, setting: tuple[float, float]
         ) -> dict[str, dict[str, float]]:
    """PySINDy's kept terms per row of one run (its :func:`row_data`), for (threshold [Nm], ridge)."""
    rows, vel = data
    return {row: pysindy_fit(*rows[row], row, vel if drop_sticking else None, *setting)
            for row in ('arm', 'pendulum')}


def clean(kept: dict[str, dict[str, float]]) -> bool:
    """Nothing kept beyond the friction levels."""
    return first_family(kept['arm']) == 'nothing' and not kept['pendulum']


def summary(kept: dict[str, dict[str, float]]) -> str:
    """``row: first family (n terms)`` per row that kept something."""
    parts = [f'{row}: {first_family(k)} ({len(k)} terms)' for row, k in kept.items() if k]
    return '; '.join(parts) or 'nothing'


def main() -> int:
    """Calibrate each variant's threshold on the clean run, then one line per run."""
    plant, friction = FurutaParams(), FrictionParams()
    pairs = {case: simulated_pair(effects) for case, effects in CASES.items()}
    data = {case: row_data(fit, plant, friction) for case, (fit, _) in pairs.items()}
    settings = {}
    for drop_sticking in (False, True):
        for setting in [(th, ridge) for ridge in RIDGES for th in THRESHOLDS_NM]:
            kept = find(data['clean'], drop_sticking, setting)
            print(f'clean run, stick phases {"dropped" if drop_sticking else "kept"}, threshold '
                  f'{1e3 * setting[0]:g} mNm, ridge {setting[1]:g}: {summary(kept)}', flush=True)
            if clean(kept):
                break
        else:
            print('  no setting keeps the clean run clean: the last one is used', flush=True)
        settings[drop_sticking] = setting
    print(f'\nPySINDy {ps.__version__} weak form; (threshold, ridge): all samples '
          f'({1e3 * settings[False][0]:g} mNm, {settings[False][1]:g}), stick phases dropped '
          f'({1e3 * settings[True][0]:g} mNm, {settings[True][1]:g})')
    print('case | this tool: added | PySINDy, all samples: first family (terms kept) | '
          'PySINDy, stick phases left out')
    for case, (fit, val) in pairs.items():
        ours = describe(wf.find_furuta([fit], [val], plant=plant)['added'])
        out = [summary(find(data[case], d, settings[d])) for d in (False, True)]
        print(f'{case} | {ours} | {out[0]} | {out[1]}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
