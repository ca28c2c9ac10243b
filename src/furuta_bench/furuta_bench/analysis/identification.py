"""Chapter 4 end to end: the experiments, recorded as bags, and their identification.

``chapter4_experiments`` runs the thesis's identification experiments on the arm simulator
(pendulum detached, :mod:`furuta_plant_sim.arm`); ``write_arm_bag`` records one as a bag on the
topic contract with its description in ``furuta.experiment``; ``identify_runs`` takes runs of any
source (:mod:`furuta_bench.analysis.dataio`) and applies the estimator of each run's kind
(:mod:`furuta_friction.identify`). ``estimator_parameters`` turns the result into the friction
estimator's parameters YAML.

Run kinds (``meta['kind']``) and what they need in ``meta``:

=============  ==============================================================  ==================
kind           experiment                                                      meta
=============  ==============================================================  ==================
p_oscillation  P control of φ, step of the reference (4.1)                     K_p [V/rad]
ramp           slow triangle of M_M (4.2.1, Fig. 4.4)                          —
constant       constant M_M (4.2.2)                                            —
presliding     ramp of M_M below stiction (4.2.3)                              —
velocity       PI velocity control at a constant reference (4.2.4)             —
idim           inverse-model LS of a linear axis (EMPS), force = gain·input    force_gain
dc_motor       voltage-driven arm of a Furuta pendulum (back-EMF)               R_m, k_t, k_m
=============  ==============================================================  ==================
"""

from __future__ import annotations

import dataclasses
import math
import pathlib

import numpy as np
import yaml
from scipy import signal

from furuta_bench.analysis.dataio import DataError, Run
from furuta_friction import identify as idf
from furuta_friction import lugre
from furuta_friction.params import FrictionParams
from furuta_plant_sim.arm import ArmEffects, ArmTape, ramp_to, simulate_arm, triangle_torque

KINDS = ('p_oscillation', 'ramp', 'constant', 'presliding', 'velocity', 'idim', 'dc_motor',
         'gravity_joint')


@dataclasses.dataclass(frozen=True)
class ArmSetup:
    """The arm and its sensors for simulated experiments (Table C.2 / section 4.1 values)."""

    friction: FrictionParams = dataclasses.field(default_factory=FrictionParams)
    J_arm: float = 0.0014
    k_u: float = 10.96
    quantization: float = 1e-4
    effects: ArmEffects = dataclasses.field(default_factory=ArmEffects)
    dt: float = 1e-4
    #: white noise on the measured velocity [rad/s]: gives the repeats their scatter
    velocity_noise: float = 2e-3


def chapter4_experiments(setup: ArmSetup, *, repeats: int = 2,
                         seed: int = 0) -> list[tuple[dict, ArmTape]]:
    """The identification experiments of chapter 4 on the simulated arm, ``repeats`` of each."""
    runs: list[tuple[dict, ArmTape]] = []
    common = dict(friction=setup.friction, J_arm=setup.J_arm, k_u=setup.k_u,
                  quantization=setup.quantization, effects=setup.effects, dt=setup.dt,
                  noise_std=(0.0, setup.velocity_noise))
    n = int(round(3.0 / setup.dt))
    for r in range(repeats):
        for kp in (3.0, 5.0, 7.0):  # 4.1: a 1 rad step under P control, several gains (App. C.3)
            tape = simulate_arm(experiment='p_position', command=np.full(n, 1.0), gains=(kp, 0.0),
                                seed=seed + r, **common)
            runs.append(({'kind': 'p_oscillation', 'K_p': kp, 'repeat': r}, tape))
        for period in (20.0, 40.0):  # 4.2.1: ramps up and down, two period lengths
            tape = simulate_arm(experiment='torque', command=triangle_torque(
                0.026, period, 2, setup.dt), seed=seed + r, **common)
            runs.append(({'kind': 'ramp', 'period_s': period, 'repeat': r}, tape))
        for sign in (1, -1):
            for level in (0.018, 0.022, 0.026, 0.030):  # 4.2.2: constant moments, 40 s each
                tape = simulate_arm(experiment='torque', command=np.full(
                    int(round(40.0 / setup.dt)), sign * level), seed=seed + r, **common)
                runs.append(({'kind': 'constant', 'repeat': r}, tape))
            # 4.2.3: ramp to 90 % of stiction in 20 s
            stiction = setup.friction.F_s_pos if sign > 0 else setup.friction.F_s_neg
            tape = simulate_arm(experiment='torque', command=sign * ramp_to(
                0.9 * stiction, 20.0, setup.dt), seed=seed + r, **common)
            runs.append(({'kind': 'presliding', 'repeat': r}, tape))
            for v_ref in (0.01, 0.02, 0.04, 0.06, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0):  # 4.2.4
                tape = simulate_arm(experiment='pi_velocity', command=np.full(
                    int(round(5.0 / setup.dt)), sign * v_ref), gains=(0.05, 0.5), seed=seed + r,
                    **common)
                runs.append(({'kind': 'velocity', 'v_ref': sign * v_ref, 'repeat': r}, tape))
    return runs


def tape_run(meta: dict, tape: ArmTape, source: str = 'simulated arm') -> Run:
    """A simulated experiment as a Run (what reading its bag back gives)."""
    return Run(source, tape.t, {'phi': tape.phi, 'phi_dot': tape.phi_dot, 'torque': tape.torque},
               dict(meta))


def write_arm_bag(meta: dict, tape: ArmTape, path: str | pathlib.Path, *, decimate: int = 1) -> pathlib.Path:
    """Record an arm experiment: /furuta/measured_state (θ = 0) and /furuta/applied_torque."""
    from furuta_bench.bags.bagio import write_streams
    from furuta_ros_support import cdr

    idx = np.arange(0, len(tape.t), decimate)
    stamps = np.round(tape.t[idx] * 1e9).astype(np.int64)
    x = np.zeros((len(idx), 4))
    x[:, 0], x[:, 1] = tape.phi[idx], tape.phi_dot[idx]
    streams = {'/furuta/measured_state': cdr.encode_furuta_states(stamps, x),
               '/furuta/applied_torque': cdr.encode_wrench_torques(stamps, tape.torque[idx])}
    path = pathlib.Path(path)
    write_streams(path, stamps, streams, custom_data={'furuta.experiment': yaml.safe_dump(meta)})
    return path


# -- identification --------------------------------------------------------------------------------

def _need(run: Run, key: str) -> float:
    if key not in run.meta:
        raise DataError(f'{run.source}: kind {run.meta.get("kind")!r} needs {key} (give --set {key}=...)')
    return float(run.meta[key])


def _sign_groups(runs: list[Run]) -> dict[int, list[Run]]:
    groups: dict[int, list[Run]] = {1: [], -1: []}
    for r in runs:
        groups[1 if np.mean(r['torque']) > 0 else -1].append(r)
    return groups


def _velocity_threshold(run: Run, quantization: float) -> float:
    """Stuck below max(5 x the typical sample-to-sample velocity change, 10 encoder steps, 1e-3)."""
    v = run['phi_dot']
    return max(5.0 * float(np.median(np.abs(np.diff(v)))), 10.0 * quantization, 1e-3)


def identify_runs(runs: list[Run], *, J_arm: float = 0.0014, quantization: float = 1e-4,
                  validation: list[Run] | None = None) -> dict:
    """Identify what each kind of run allows; returns a JSON-ready result.

    The returned mapping has one entry per estimated quantity (value, std, n, method), the
    per-run values behind them, the passivity/dissipativity verdict of the assembled LuGre set
    (1.5) and, for IDIM-LS, the validation error on ``validation``.
    """
    by_kind: dict[str, list[Run]] = {k: [] for k in KINDS}
    for r in runs:
        kind = r.meta.get('kind')
        if kind not in KINDS:
            raise DataError(f'{r.source}: kind = {kind!r}: must be one of {", ".join(KINDS)} '
                            '(give --kind)')
        by_kind[kind].append(r)
    est: dict[str, idf.Estimate] = {}
    detail: dict[str, list] = {}
    if by_kind['p_oscillation']:
        values = []
        for r in by_kind['p_oscillation']:
            phi = r['phi']
            moving = np.flatnonzero(np.abs(np.diff(phi)) > 0)
            end = int(moving[-1]) + 1 if len(moving) else len(phi)
            f0 = idf.dominant_frequency(r.t[:end], phi[:end])
            values.append(idf.voltage_constant(f0, _need(r, 'K_p'), J_arm))
        est['k_u'] = idf.over_repeats(values, 'FFT peak of P-controlled oscillation (4.1)')
        detail['k_u'] = values
    if by_kind['ramp']:
        events = []
        sliding: dict[str, list[float]] = {}
        for r in by_kind['ramp']:
            events += idf.stick_slip_events(r.t, r['phi_dot'], r['torque'],
                                            v_stick=_velocity_threshold(r, quantization))
            for k, e in idf.sliding_friction(r.t, r['phi_dot'], r['torque'], J_arm=J_arm,
                                             v_min=0.4).items():
                sliding.setdefault(k, []).append(e.value)
        levels = idf.friction_levels(events)
        for side in ('pos', 'neg'):
            est[f'F_s_{side}'] = levels[f'F_s_{side}']
            est[f'F_c_{side}'] = idf.over_repeats(sliding[f'F_c_{side}'],
                                                  'sliding branch of the ramps, inertia-corrected (4.2.1)')
            est[f'F_c_{side}_at_sticking'] = levels[f'F_c_{side}']
        detail['events'] = [dataclasses.asdict(e) for e in events]
    if by_kind['constant']:
        for sign, group in _sign_groups(by_kind['constant']).items():
            if len(group) < 2:
                continue
            side = 'pos' if sign > 0 else 'neg'
            stats = [idf.steady_velocity(r['phi_dot'], settle_fraction=0.75) for r in group]
            fit = idf.viscous_wls([float(np.mean(r['torque'])) for r in group],
                                  [s[0] for s in stats], [s[1] for s in stats])
            est[f'F_v_{side}'] = fit['F_v']
            est[f'F_c_{side}_wls'] = fit['F_c']
            detail[f'constant_{side}'] = [[float(np.mean(r['torque'])), s[0], s[1]]
                                          for r, s in zip(group, stats, strict=True)]
    if by_kind['presliding']:
        for sign, group in _sign_groups(by_kind['presliding']).items():
            if not group:
                continue
            side = 'pos' if sign > 0 else 'neg'
            known = est.get(f'F_s_{side}')
            # without a breakaway estimate: the ramp's top, which the experiment puts at 0.9 F_s
            F_s = known.value if known and math.isfinite(known.value) else \
                float(np.max(np.abs(group[0]['torque']))) / 0.9
            results = [idf.presliding_stiffness(r['phi'], r['torque'], F_s=F_s,
                                                quantization=quantization) for r in group]
            measured = [v for v, ok, _ in results if ok]
            if measured and len(measured) == len(results):
                est[f'sigma_0_{side}'] = idf.over_repeats(measured, 'presliding slope (4.2.3)')
            else:
                bound = max(v for v, ok, _ in results)
                est[f'sigma_0_{side}_lower_bound'] = idf.Estimate(
                    bound, math.nan, len(results), 'not resolved by the encoder: lower bound (4.2.3)')
    if by_kind['velocity']:
        for sign, group in _sign_groups(by_kind['velocity']).items():
            if len(group) < 5:
                continue
            side = 'pos' if sign > 0 else 'neg'
            pts = []
            for r in group:
                half = len(r.t) // 2
                v = r['phi_dot'][half:]
                pts.append([float(np.mean(v)), float(np.mean(r['torque'][half:])),
                            max(float(np.std(v, ddof=1)), 1e-6)])
            p = np.array(pts)
            fit = idf.fit_steady_state_map(p[:, 0], p[:, 1], p[:, 2])
            for name, e in fit.items():
                est[f'{name}_{side}_map'] = e
            detail[f'velocity_{side}'] = pts
    out: dict = {'estimates': {k: e.as_dict() for k, e in est.items()}, 'detail': detail}
    if by_kind['idim']:
        out['idim'] = identify_idim(by_kind['idim'], validation or [])
    if by_kind['dc_motor']:
        out['dc_motor'] = identify_dc_motor(by_kind['dc_motor'])
    if by_kind['gravity_joint']:
        out['gravity_joint'] = identify_gravity_joint(by_kind['gravity_joint'], validation or [])
    params = assembled_params(est)
    if params is not None:
        velocities = np.concatenate([-np.logspace(-4, 1, 60)[::-1], np.logspace(-4, 1, 60)])
        passive = lugre.passivity_report(params, velocities)['passive']
        dissipative = lugre.dissipativity_report(params, velocities)['dissipative']
        out['parameters'] = dataclasses.asdict(params)
        out['verdict'] = {
            'passive_1_5': bool(passive.all()),
            'passive_fraction': float(passive.mean()),
            'dissipative': bool(dissipative.all()),
            'note': 'eq. 1.5 with sigma_1(v), checked on |v| in [1e-4, 10] rad/s'}
    return out


def assembled_params(est: dict[str, idf.Estimate]) -> FrictionParams | None:
    """A FrictionParams from what was identified (Table C.2 defaults for the rest), or None.

    Preference: F_c from the inertia-corrected sliding branch; F_s from breakaway; F_v from the
    WLS of 4.2.2; v_s from the steady-state map; σ0 measured, else its lower bound.
    """
    defaults = FrictionParams()
    values: dict[str, float] = {}

    def pick(field: str, *keys: str) -> None:
        for k in keys:
            e = est.get(k)
            if e is not None and math.isfinite(e.value) and e.value > 0:
                values[field] = e.value
                return
    for side in ('pos', 'neg'):
        pick(f'F_c_{side}', f'F_c_{side}', f'F_c_{side}_map', f'F_c_{side}_wls')
        pick(f'F_s_{side}', f'F_s_{side}', f'F_s_{side}_map')
        pick(f'F_v_{side}', f'F_v_{side}', f'F_v_{side}_map')
    speeds = [est[k].value for k in ('v_s_pos_map', 'v_s_neg_map') if k in est
              and math.isfinite(est[k].value)]
    if speeds:
        values['v_s'] = float(np.mean(speeds))
    stiff = [est[k].value for k in ('sigma_0_pos', 'sigma_0_neg', 'sigma_0_pos_lower_bound',
                                    'sigma_0_neg_lower_bound') if k in est]
    if stiff:
        values['sigma_0'] = float(max(stiff))
    if not values:
        return None
    try:
        return dataclasses.replace(defaults, **values)
    except ValueError:
        return None


def estimator_parameters(result: dict, node: str = 'friction_estimator') -> str:
    """A parameters YAML for the friction estimator node (``--params-file``)."""
    params = result.get('parameters')
    if params is None:
        raise DataError('nothing identified that the friction estimator takes')
    doc = {node: {'ros__parameters': {'model': 'lugre_freidovich', **params}}}
    head = '# Identified by `furuta identify` (chapter 4); unidentified fields keep Table C.2.\n'
    return head + yaml.safe_dump(doc, sort_keys=False)


# -- other labs' setups ----------------------------------------------------------------------------

def identify_idim(runs: list[Run], validation: list[Run], *, cutoff_hz: float = 100.0) -> dict:
    """IDIM-LS per estimation run (force = force_gain · input) and its error on validation runs.

    The error is ||F − F_model|| / ||F||, with F the motor force as measured and, as IDIM-LS's
    parallel filtering would have it, with F low-passed by the same filter as the position.
    """
    def errors(run: Run, theta: np.ndarray) -> dict:
        force = _need(run, 'force_gain') * run['input']
        _, qd, qdd = idf.filtered_derivatives(run.t, run['q'], cutoff_hz=cutoff_hz)
        pred = idf.idim_regressors(qd, qdd) @ theta
        fs = 1.0 / float(np.median(np.diff(run.t)))
        filtered = idf.zero_phase_lowpass(force, cutoff_hz, fs)
        return {'source': run.source, 'relative_error': idf.relative_error(force, pred),
                'relative_error_filtered': idf.relative_error(filtered, pred)}
    results = []
    for r in runs:
        force = _need(r, 'force_gain') * r['input']
        fit, _ = idf.idim_ls(r.t, r['q'], force, cutoff_hz=cutoff_hz)
        results.append({'source': r.source, 'fit': fit.as_dict(), **errors(r, fit.theta),
                        'validation': [errors(v, fit.theta) for v in validation]})
    return {'cutoff_hz': cutoff_hz, 'runs': results}


def dc_motor_regressors(run: Run, *, smooth_s: float = 0.06, skip_s: float = 1.0
                        ) -> tuple[np.ndarray, np.ndarray, tuple[str, ...], np.ndarray]:
    """Observation matrix of the arm equation of a voltage-driven Furuta pendulum.

    ``V = (R/k_t) [J φ̈ + a θ̈ cos θ + b θ̇² sin θ + c φ̈ sin²θ + d φ̇ θ̇ sin 2θ + F_c sgn φ̇ + o]
    + (k_m + R b_v/k_t) φ̇``: the arm row of the pendulum dynamics (eq. 2.24's structure, pendulum
    angle θ from upright) with a DC motor's armature voltage (back-EMF k_m φ̇). Derivatives by
    Savitzky-Golay (cubic, ``smooth_s`` window); the first ``skip_s`` are left out (start-up).
    """
    dt = float(np.median(np.diff(run.t)))
    win = idf.savgol_window(dt, smooth_s)
    phi, th = run['phi'], run['theta']
    d = {name: (signal.savgol_filter(x, win, 3, deriv=1, delta=dt),
                signal.savgol_filter(x, win, 3, deriv=2, delta=dt)) for name, x in
         (('phi', phi), ('theta', th))}
    pd, pdd = d['phi']
    td, tdd = d['theta']
    X = np.column_stack([pdd, tdd * np.cos(th), td ** 2 * np.sin(th), pdd * np.sin(th) ** 2,
                         pd * td * np.sin(2 * th), pd, np.sign(pd), np.ones_like(pd)])
    names = ('phi_ddot', 'theta_ddot_cos', 'theta_dot2_sin', 'phi_ddot_sin2', 'phi_dot_theta_dot_sin2',
             'phi_dot', 'sign_phi_dot', 'one')
    keep = run.t >= run.t[0] + skip_s
    return X[keep], run['voltage'][keep], names, keep


def identify_dc_motor(runs: list[Run]) -> dict:
    """Coulomb and viscous friction of a voltage-driven arm, per run and over runs.

    The voltage regression gives c_sgn = (R/k_t) F_c and c_φ̇ = k_m + (R/k_t) b_v; with the
    motor's R, k_t, k_m from meta: F_c = c_sgn k_t/R [Nm], b_v = (c_φ̇ − k_m) k_t/R [Nm s/rad].
    The fit is also made without the sign term: how much F_c explains is the difference.
    """
    per_run = []
    for r in runs:
        R, kt, km = _need(r, 'R_m'), _need(r, 'k_t'), _need(r, 'k_m')
        X, y, names, _ = dc_motor_regressors(r)
        full = idf.least_squares_fit(X, y, names)
        without = idf.least_squares_fit(np.delete(X, names.index('sign_phi_dot'), axis=1), y,
                                        tuple(n for n in names if n != 'sign_phi_dot'))
        i_s, i_v = names.index('sign_phi_dot'), names.index('phi_dot')
        per_run.append({'source': r.source, 'F_c_nm': float(full.theta[i_s] * kt / R),
                        'F_c_std_nm': float(full.std[i_s] * kt / R),
                        'back_emf_plus_viscous_v_s_per_rad': float(full.theta[i_v]),
                        'viscous_nm_s_per_rad': float((full.theta[i_v] - km) * kt / R),
                        'relative_error': full.relative_error,
                        'relative_error_without_coulomb': without.relative_error})
    fc = idf.over_repeats([p['F_c_nm'] for p in per_run], 'voltage regression, spread over runs')
    bv = idf.over_repeats([p['viscous_nm_s_per_rad'] for p in per_run], 'voltage regression')
    return {'runs': per_run, 'F_c': fc.as_dict(), 'viscous': bv.as_dict()}


#: parameters of the gravity-loaded joint, in the order of :func:`gravity_joint_regressors`
GRAVITY_JOINT_PARAMETERS = ('J', 'm_cx', 'F_v', 'F_c', 'offset')


def _zero_phase(x: np.ndarray, cutoff_hz: float, fs: float) -> np.ndarray:
    """Third-order zero-phase low-pass, the cut-off held below 0.99 of Nyquist."""
    return idf.zero_phase_lowpass(x, min(cutoff_hz, 0.495 * fs), fs, order=3)


def gravity_joint_regressors(run: Run) -> tuple[np.ndarray, np.ndarray]:
    """Observation matrix and torque of a gravity-loaded rotary joint with measured torque.

    ``τ = J q̈ + m c_x g sin q + F_v q̇ + F_c atan(k q̇) + offset`` (q from hanging down), the
    smooth-Coulomb form of the DFKI simple-pendulum identification, k = ``atan_gain`` (100 s/rad
    by default). Preprocessing as that identification publishes it: q̇ the central difference of
    q; q̈ the central difference of the measured velocity ``q_dot`` low-passed at
    ``velocity_cutoff_hz``, low-passed again at ``acceleration_cutoff_hz``; τ low-passed at
    ``torque_cutoff_hz`` (zero-phase third-order Butterworth each; defaults 0.2, 0.1 and 0.1 of
    the Nyquist frequency). The friction split depends on these choices: with τ, q̇ and q̈ all
    from one 15 Hz filter (parallel filtering) F_v falls by about 40 % and F_c rises by 55 % on
    the published run, while J and m c_x move by 3 % (docs/identification.md).
    """
    fs = 1.0 / float(np.median(np.diff(run.t)))
    meta = run.meta
    cut_v = float(meta.get('velocity_cutoff_hz', 0.2 * fs / 2))
    cut_a = float(meta.get('acceleration_cutoff_hz', 0.1 * fs / 2))
    cut_tau = float(meta.get('torque_cutoff_hz', 0.1 * fs / 2))
    gain, g = float(meta.get('atan_gain', 100.0)), float(meta.get('g', 9.81))
    for name, value in (('velocity_cutoff_hz', cut_v), ('acceleration_cutoff_hz', cut_a),
                        ('torque_cutoff_hz', cut_tau), ('atan_gain', gain), ('g', g)):
        if not value > 0:
            raise DataError(f'{run.source}: {name} = {value!r}: must be > 0')
    if len(run.t) < 30:
        raise DataError(f'{run.source}: {len(run.t)} samples: too short to identify a joint')
    q = run['q']
    qd = np.gradient(q, run.t)
    qdd = _zero_phase(np.gradient(_zero_phase(run['q_dot'], cut_v, fs), run.t), cut_a, fs)
    X = np.column_stack([qdd, g * np.sin(q), qd, np.arctan(gain * qd), np.ones_like(q)])
    return X, _zero_phase(run['torque'], cut_tau, fs)


def identify_gravity_joint(runs: list[Run], validation: list[Run]) -> dict:
    """Least squares of :func:`gravity_joint_regressors` per run, and its error on ``validation``.

    The error is ||τ − τ_model|| / ||τ|| against the low-passed measured torque.
    """
    results = []
    for r in runs:
        X, tau = gravity_joint_regressors(r)
        if np.ptp(r['q']) < 1e-3:
            raise DataError(f'{r.source}: the joint does not move (q spans {np.ptp(r["q"]):.1e} rad)')
        fit = idf.least_squares_fit(X, tau, GRAVITY_JOINT_PARAMETERS)
        checks = []
        for v in validation:
            Xv, tau_v = gravity_joint_regressors(v)
            checks.append({'source': v.source,
                           'relative_error': idf.relative_error(tau_v, Xv @ fit.theta)})
        results.append({'source': r.source, 'fit': fit.as_dict(),
                        'relative_error': fit.relative_error, 'validation': checks})
    return {'model': 'tau = J qdd + m_cx g sin q + F_v qd + F_c atan(k qd) + offset', 'runs': results}


def plot_identification(runs: list[Run], result: dict, out_dir: str | pathlib.Path) -> list[str]:
    """φ̇ vs M of the ramps (Figs. 4.5-4.7) and the steady-state map with its fit (4.11, 4.12)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    ramps = [r for r in runs if r.meta.get('kind') == 'ramp']
    if ramps:
        fig, ax = plt.subplots(figsize=(6, 4))
        for r in ramps:
            step = max(1, len(r.t) // 20000)
            ax.plot(r['torque'][::step], r['phi_dot'][::step], lw=0.6)
        for e in result['detail'].get('events', []):
            ax.plot(e['torque'], 0, 'k|' if e['kind'] == 'stick' else 'rx')
        ax.set_xlabel('M_M [Nm]')
        ax.set_ylabel('φ̇ [rad/s]')
        ax.set_title('ramps: breakaway (x) and sticking (|)')
        fig.tight_layout()
        fig.savefig(out / 'phidot_vs_torque.png', dpi=110)
        plt.close(fig)
        written.append(str(out / 'phidot_vs_torque.png'))
    est = result['estimates']
    for side in ('pos', 'neg'):
        pts = result['detail'].get(f'velocity_{side}')
        if not pts:
            continue
        p = np.abs(np.array(pts))
        v = np.logspace(np.log10(p[:, 0].min()) - 0.3, np.log10(p[:, 0].max()) + 0.1, 200)
        fit = [est[f'{n}_{side}_map']['value'] for n in ('F_c', 'F_s', 'v_s', 'F_v')]
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.errorbar(p[:, 0], p[:, 1], xerr=p[:, 2], fmt='o', label='runs (mean ± std)')
        ax.plot(v, idf.steady_state_map(v, *fit), label='fit of eq. 4.8')
        ax.set_xscale('log')
        ax.set_xlabel('|φ̇| [rad/s]')
        ax.set_ylabel('|M_M| [Nm]')
        ax.legend()
        ax.set_title(f'steady-state map, {side}itive direction')
        fig.tight_layout()
        fig.savefig(out / f'steady_state_map_{side}.png', dpi=110)
        plt.close(fig)
        written.append(str(out / f'steady_state_map_{side}.png'))
    return written


def excitation_run(effects: ArmEffects | None = None, *, friction: FrictionParams | None = None,
                   duration_s: float = 60.0, seed: int = 0, decimate: int = 10,
                   J_arm: float = 0.0014) -> Run:
    """A run for residual analysis: PI velocity control along a multisine reference.

    v_ref = 3 sin(2π 0.02 t) + 0.8 sin(2π 0.13 t) + 0.3 sin(2π 0.71 t) + 0.5 sin(2π 2.3 t)
    rad/s: both directions, about four revolutions each way (position effects show), and enough
    fast change in M_M for lags and gains to show. Recorded at 1 kHz (``decimate`` 10 of the
    10 kHz loop), as a device would.
    """
    dt = 1e-4
    t = np.arange(int(round(duration_s / dt))) * dt
    v_ref = 3.0 * np.sin(2 * np.pi * 0.02 * t) + 0.8 * np.sin(2 * np.pi * 0.13 * t) \
        + 0.3 * np.sin(2 * np.pi * 0.71 * t) + 0.5 * np.sin(2 * np.pi * 2.3 * t)
    tape = simulate_arm(experiment='pi_velocity', command=v_ref, friction=friction or FrictionParams(),
                        J_arm=J_arm, gains=(0.05, 0.5), effects=effects, noise_std=(0.0, 2e-3),
                        seed=seed)
    k = slice(None, None, decimate)
    return Run('simulated arm (excitation)', tape.t[k], {'phi': tape.phi[k], 'phi_dot': tape.phi_dot[k],
                                                         'torque': tape.torque[k]},
               {'kind': 'arm', 'J_arm': J_arm})
