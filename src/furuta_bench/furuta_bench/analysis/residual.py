"""Closing the loop with measured data: residual → the effect the model lacks → add it → error.

The model of a run is an inverse model, linear in its parameters: a target ``y`` (what drives the
axis, minus what the known plant explains) equals the model's regressors times parameters plus a
residual. Per kind of run (``meta['kind']``):

==========  ====================================================  ======================================
kind        target y                                              base model (the "current model")
==========  ====================================================  ======================================
arm         M_M − J φ̈ (torque-driven arm, eq. 4.1 / 2.24)          Coulomb + viscous friction
free        −J φ̈ (arm with the motor off)                          Coulomb + viscous friction
dc_motor    V (voltage-driven Furuta arm, back-EMF)                 dc_motor_regressors (identification)
idim        F = gain·input (linear axis, EMPS)                       M q̈ + F_v q̇ + F_c sgn q̇ + offset
pendulum    θ̈ (pendulum row of the Furuta dynamics)                coupling and gravity terms
gravity_    τ measured at a gravity-loaded joint (DFKI pendulum)    J q̈ + m c_x g sin q + F_v q̇
joint                                                               + F_c atan(k q̇) + offset
==========  ====================================================  ======================================

Derivatives are Savitzky-Golay (cubic); the target and the input go through the same smoothing
(deriv 0: parallel filtering as in IDIM-LS), else the smoothing of the regressors alone would
look like a lag of the drive. Samples where the axis sticks (|φ̇| below ``v_min``) are
left out of arm/free fits: friction there is whatever holds the axis, which no regressor gives.

The effects are a registry (:data:`REGISTRY`, extend it with :func:`register`): each gives
regressor columns for a run, for each value of its nonlinear parameter (a harmonic, a time
constant, a frequency) on a grid. The search (:func:`find_effects`) fits on one part of the data
and scores on another: per candidate, the grid value is chosen on the fitting part, then the
held-out residual variance is compared with the current model's by a held-out BIC,
``n_eff ln(MSE_now / MSE_cand) − k ln(n_eff)``, with ``n_eff`` the validation samples divided by
the residual's correlation length (smoothed derivatives make neighbours dependent). The best
candidate is added if that is at least :data:`MIN_BIC_GAIN` and it lowers the held-out error by
at least ``min_gain`` (5 %); then the search repeats on the extended model, and stops — saying
so — when no candidate pays.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
from scipy import signal

from furuta_bench.analysis.dataio import DataError, Run
from furuta_bench.analysis.series import (  # noqa: F401 -- correlation_length etc. are the search's API
    amplitude_phase,
    correlation_length,
    delayed,
    first_order_lag,
    new_direction,
    smoothed_derivatives,
    spectrum_peaks,
    split_blocks,
)
from furuta_friction import lugre
from furuta_friction.identify import savgol_window, scaled_least_squares

KINDS = ('arm', 'free', 'dc_motor', 'idim', 'pendulum', 'gravity_joint')
#: time constants tried for a first-order lag of the drive [s]
LAG_GRID = tuple(float(x) for x in np.geomspace(5e-4, 0.2, 18))
#: delays tried for the drive [samples]
DELAY_GRID = tuple(range(1, 41))
ROTARY = ('arm', 'free', 'dc_motor', 'pendulum', 'gravity_joint', 'furuta_arm', 'furuta_pendulum')
#: rows of the Furuta plant in closed loop (furuta_bench.analysis.weakform): their effects give per-sample
#: columns (Effect.weak) that the weak segment integrates against its test functions
WEAK_ROWS = ('furuta_arm', 'furuta_pendulum')
#: the held-out BIC gain an effect must reach: 2 is "positive evidence" on Kass and Raftery's scale
#: (JASA 90, 1995); on 80 weak-form rows of the clean closed loop a one-sample input delay reaches
#: 0.8 (held-out error -6 %): noise, which a positive gain alone lets in.
MIN_BIC_GAIN = 2.0


# -- one run as regression data --------------------------------------------------------------------

@dataclasses.dataclass
class Segment:
    """Regression data of one run: target, base columns, and the signals effects build on."""

    source: str
    kind: str
    t: np.ndarray
    y: np.ndarray
    base: np.ndarray
    base_names: tuple[str, ...]
    signals: dict[str, np.ndarray]
    y_unit: str
    known: dict = dataclasses.field(default_factory=dict)  # parameters of a given (fixed) model

    def take(self, mask: np.ndarray) -> Segment:
        """The samples where mask is True."""
        # names starting with '_' are search scratch (spectral peaks), not per-sample signals
        return Segment(self.source, self.kind, self.t[mask], self.y[mask], self.base[mask],
                       self.base_names, {k: v[mask] for k, v in self.signals.items()
                                         if not k.startswith('_')}, self.y_unit, self.known)

    def __len__(self) -> int:
        return len(self.t)


def segment_of(run: Run, *, smooth_s: float = 0.02, v_min: float | None = None,
               skip_s: float = 0.0) -> Segment:
    """Build the regression data of a run by its kind (see the module table)."""
    kind = run.meta.get('kind')
    if kind not in KINDS:
        raise DataError(f'{run.source}: kind = {kind!r}: must be one of {", ".join(KINDS)}')
    t = run.t
    pos_name = 'q' if kind in ('idim', 'gravity_joint') else 'phi'
    pos = run[pos_name]
    vel, acc = smoothed_derivatives(t, pos, smooth_s)
    sig = {'pos': pos, 'vel': vel, 'acc': acc, 't': t - t[0]}
    keep = t >= t[0] + skip_s
    known: dict = {}
    if kind in ('arm', 'free'):
        J = float(run.meta.get('J_arm', run.meta.get('J', math.nan)))
        if not J > 0:
            raise DataError(f'{run.source}: kind {kind!r} needs the arm inertia (--set J_arm=...)')
        u = run['torque'] if kind == 'arm' else np.zeros_like(t)
        y = u - J * acc
        friction = run.meta.get('friction')
        if friction is not None:
            # the current model is given: its friction (the steady-state map 4.8 of the
            # identified set) is subtracted and kept fixed; what is left is the residual
            y = y - lugre.steady_state_force(vel, friction)
            base, names = np.zeros((len(t), 0)), ()
            known = {'F_c': 0.5 * (friction.F_c_pos + friction.F_c_neg)}
        else:
            base, names = np.column_stack([np.sign(vel), vel]), ('F_c', 'F_v')
        sig['u'] = u
        thr = v_min if v_min is not None else max(
            10 * float(np.median(np.abs(np.diff(vel)))), 0.05)
        keep &= np.abs(vel) >= thr
        unit = 'Nm'
    elif kind == 'dc_motor':
        from furuta_bench.analysis.identification import dc_motor_regressors
        X, y_v, names, _ = dc_motor_regressors(run, skip_s=0.0, smooth_s=smooth_s)
        base, y = X, y_v
        sig['u'] = run['voltage']
        sig['theta'] = run['theta']
        unit = 'V'
    elif kind == 'idim':
        gain = float(run.meta.get('force_gain', math.nan))
        if not math.isfinite(gain):
            raise DataError(f'{run.source}: kind idim needs force_gain (--set force_gain=...)')
        y = gain * run['input']
        base = np.column_stack([acc, vel, np.sign(vel), np.ones_like(vel)])
        names = ('M', 'F_v', 'F_c', 'offset')
        sig['u'] = y
        unit = 'N'
    elif kind == 'gravity_joint':
        y = run['torque']
        gain, g = float(run.meta.get('atan_gain', 100.0)), float(run.meta.get('g', 9.81))
        base = np.column_stack([acc, g * np.sin(pos), vel, np.arctan(gain * vel), np.ones_like(vel)])
        names = ('J', 'm_cx', 'F_v', 'F_c', 'offset')
        sig['u'] = y
        unit = 'Nm'
    else:  # pendulum row: θ̈ against coupling and gravity; the joint friction is the candidate
        th = run['theta']
        th_d, th_dd = smoothed_derivatives(t, th, smooth_s)
        y = th_dd
        base = np.column_stack([acc * np.cos(th), np.sin(th), vel ** 2 * np.sin(th) * np.cos(th)])
        names = ('phi_ddot_cos', 'sin_theta', 'phi_dot2_sincos')
        sig.update({'u': np.zeros_like(t), 'theta_dot': th_d})
        unit = 'rad/s²'
    # parallel filtering: the target and the input through the same smoothing as the
    # derivatives, or the smoothing itself would pose as a lag of the drive
    dt = float(np.median(np.diff(t)))
    win = savgol_window(dt, smooth_s, minimum=7)
    y = signal.savgol_filter(np.asarray(y, float), win, 3)
    sig['u'] = signal.savgol_filter(sig['u'], win, 3)
    # lagged and delayed inputs for the drive candidates, made before any sample is left out
    sig['u_lag'] = np.column_stack([sig['u'] - first_order_lag(sig['u'], dt, tau) for tau in LAG_GRID])
    sig['u_delay'] = np.column_stack([sig['u'] - delayed(sig['u'], d) for d in DELAY_GRID])
    seg = Segment(run.source, kind, t, np.asarray(y, float), np.asarray(base, float), tuple(names),
                  sig, unit, known)
    return seg.take(keep)


# -- the effect registry ---------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class Effect:
    """A candidate effect.

    ``columns(seg, p) -> (names, matrix)`` gives its regressors for one value ``p`` of its
    nonlinear parameter (``None`` for linear effects); ``grid(segs)`` lists the values to try;
    ``applies(kind)`` says for which kinds of run it is meaningful; ``physical(coefs, p, model)``
    turns fitted coefficients into named physical parameters for the report. For the rows of
    the Furuta plant (``weak_rows``), ``weak(seg, p)`` gives per-sample columns that the weak
    segment integrates (``input_based``: against the input's quadrature); on those rows
    ``refine`` lets the search move the grid value continuously once the best one is found (a
    time constant, a bump's centre and width), and ``unit_coefficient`` makes the one column
    enter with coefficient 1 (a lagged drive's output is the lagged command itself).
    ``rivals`` names families that can stand in for this one on some data (a search's
    ``settle`` decides between them). ``through_command`` marks a map of the closed-loop
    command (a gain, a dead band, a lag), whose columns share the row's noise: a model
    holding one is fitted with the segment's ``command_innovation`` as a free nuisance column
    (:func:`fit_model`).
    """

    name: str
    description: str
    columns: Callable[[Segment, float | None], tuple[tuple[str, ...], np.ndarray]]
    applies: Callable[[str], bool] = lambda kind: kind in KINDS
    grid: Callable[[list[Segment]], list[float | None]] = lambda segs: [None]
    physical: Callable[[np.ndarray, float | None, dict], dict] = lambda c, p, m: {}
    weak: Callable | None = None
    weak_rows: tuple[str, ...] = ('furuta_arm',)
    input_based: bool = False
    refine: bool = False
    unit_coefficient: bool = False
    through_command: bool = False
    rivals: tuple[str, ...] = ()

    def applies_to(self, kind: str) -> bool:
        """Whether the effect is a candidate for a run (or row) of this kind."""
        if kind in WEAK_ROWS:
            return self.weak is not None and kind in self.weak_rows
        return self.applies(kind)


REGISTRY: dict[str, Effect] = {}


def register(effect: Effect) -> Effect:
    """Add an effect to the library (a new name, or replace one of the same name)."""
    REGISTRY[effect.name] = effect
    return effect


def _harmonics(segs: list[Segment], n_max: int) -> list[float]:
    """Spatial frequencies to try: n per revolution (rotary) or per travel (linear) [rad/unit]."""
    if segs[0].kind in ROTARY:
        return [float(n) for n in range(1, n_max + 1)]
    travel = max(float(np.ptp(s.signals['pos'])) for s in segs)
    return [2 * math.pi * n / travel for n in range(1, n_max + 1)] if travel > 0 else []


def _ripple(c: np.ndarray) -> dict:
    """Ripple torque A sin(n φ + ψ) (the arm simulator's convention) from the coefficients.

    The residual carries −ripple, and cos(x + ψ') = sin(x + ψ' + π/2).
    """
    a, psi = amplitude_phase(-np.asarray(c))
    return {'ripple_nm': a, 'ripple_phase_rad': float((psi + math.pi / 2) % (2 * math.pi))}


def coulomb_level(model: dict) -> float:
    """The model's Coulomb level F_c [Nm] (NaN where it has none)."""
    return abs(model.get('F_c', math.nan))


register(Effect(
    'constant_offset', 'a constant torque offset (sensor or amplifier bias)',
    lambda s, p: (('offset',), np.ones((len(s), 1))),
    applies=lambda k: k in ('arm', 'free'),
    physical=lambda c, p, m: {'offset_nm': float(-c[0])}))

register(Effect(
    'position_spring', 'a position spring −k (φ − φ0) (cables, a counterweight)',
    lambda s, p: (('k', 'k_phi0'), np.column_stack([s.signals['pos'], np.ones(len(s))])),
    applies=lambda k: k in ('arm', 'free', 'dc_motor', 'idim', 'gravity_joint'),
    physical=lambda c, p, m: {'spring_nm_per_rad': float(c[0]),
                              'spring_zero_rad': float(-c[1] / c[0]) if c[0] else math.nan}))

register(Effect(
    'torque_ripple', 'torque ripple / cogging A sin(n φ + ψ)',
    lambda s, p: (('ripple_cos', 'ripple_sin'), np.column_stack([np.cos(p * s.signals['pos']),
                                                                  np.sin(p * s.signals['pos'])])),
    applies=lambda k: k in KINDS and k != 'pendulum', grid=lambda segs: _harmonics(segs, 40),
    physical=lambda c, p, m: _ripple(c) | {'ripple_per_rev': p}))

register(Effect(
    'position_friction', 'friction that varies with position, F (1 + a cos(n φ + ψ)) (4.2.1)',
    lambda s, p: (('posfric_cos', 'posfric_sin'), np.sign(s.signals['vel'])[:, None] * np.column_stack(
        [np.cos(p * s.signals['pos']), np.sin(p * s.signals['pos'])])),
    applies=lambda k: k in KINDS and k != 'pendulum', grid=lambda segs: _harmonics(segs, 8),
    physical=lambda c, p, m: {'friction_harmonic': amplitude_phase(c)[0] / coulomb_level(m),
                              'friction_phase_rad': amplitude_phase(c)[1], 'friction_per_rev': p}))

register(Effect(
    'asymmetric_coulomb', 'different Coulomb levels in the two directions',
    lambda s, p: (('coulomb_asym',), (s.signals['vel'] > 0).astype(float)[:, None]),
    applies=lambda k: k in ('arm', 'free', 'gravity_joint'),
    physical=lambda c, p, m: {'F_c_pos_minus_neg': float(c[0])}))

register(Effect(
    'asymmetric_viscous', 'different viscous coefficients in the two directions',
    lambda s, p: (('viscous_asym',), np.abs(s.signals['vel'])[:, None]),
    applies=lambda k: k in KINDS and k != 'pendulum',
    physical=lambda c, p, m: {'F_v_pos_minus_neg_half': float(c[0])}))


def _stribeck_grid(segs: list[Segment]) -> list[float]:
    v = np.concatenate([np.abs(s.signals['vel']) for s in segs])
    lo, hi = max(float(np.percentile(v, 1)), 1e-6), float(np.percentile(v, 90))
    return [float(x) for x in np.geomspace(lo, hi, 16)] if hi > lo else []


register(Effect(
    'stribeck', 'a Stribeck hump (F_s − F_c) exp(−(v/v_s)²) sgn v',
    lambda s, p: (('stribeck',), (np.sign(s.signals['vel']) *
                                  np.exp(-(s.signals['vel'] / p) ** 2))[:, None]),
    applies=lambda k: k in KINDS and k != 'pendulum', grid=_stribeck_grid,
    physical=lambda c, p, m: {'F_s_minus_F_c': float(c[0]), 'v_s': p}))

register(Effect(
    'motor_gain_error', 'the motor delivers (1 + e) times the commanded moment (k_u off, 4.1)',
    lambda s, p: (('gain',), s.signals['u'][:, None]),
    applies=lambda k: k == 'arm',
    physical=lambda c, p, m: {'gain_error': float(-c[0])}))


def _lag_columns(s: Segment, tau: float) -> tuple[tuple[str, ...], np.ndarray]:
    return ('lag',), s.signals['u_lag'][:, [LAG_GRID.index(tau)]]


register(Effect(
    'input_lag', 'a first-order lag of the drive (current loop, amplifier), time constant τ',
    _lag_columns, applies=lambda k: k in ('arm', 'dc_motor', 'idim', 'gravity_joint'),
    grid=lambda segs: list(LAG_GRID),
    physical=lambda c, p, m: {'lag_s': p, 'coefficient': float(c[0])}))

register(Effect(
    'input_delay', 'a dead time of the drive (sampling, communication), d samples',
    lambda s, p: (('delay',), s.signals['u_delay'][:, [DELAY_GRID.index(int(p))]]),
    applies=lambda k: k in ('arm', 'dc_motor', 'idim', 'gravity_joint'),
    grid=lambda segs: [float(d) for d in DELAY_GRID],
    physical=lambda c, p, m: {'delay_samples': p, 'coefficient': float(c[0])}))

register(Effect(
    'back_emf', 'back-EMF damping of a voltage-driven motor, k_t k_m / R φ̇',
    lambda s, p: (('back_emf',), s.signals['vel'][:, None]),
    applies=lambda k: k in KINDS and k != 'pendulum',
    physical=lambda c, p, m: {'back_emf_nm_s_per_rad': float(c[0])}))

register(Effect(
    'friction_drift', 'friction changing slowly with operation time, F (1 + r t) (3.2.1)',
    lambda s, p: (('drift',), (s.signals['t'] * np.sign(s.signals['vel']))[:, None]),
    applies=lambda k: k in KINDS and k != 'pendulum',
    physical=lambda c, p, m: {'drift_per_s': float(c[0]) / coulomb_level(m)}))

register(Effect(
    'pendulum_joint_friction', 'viscous and Coulomb friction of the pendulum joint (M_FP, 2.23)',
    lambda s, p: (('pend_viscous', 'pend_coulomb'), np.column_stack([
        s.signals['theta_dot'], np.sign(s.signals['theta_dot'])])),
    applies=lambda k: k == 'pendulum',
    physical=lambda c, p, m: {'viscous_per_J': float(-c[0]), 'coulomb_per_J': float(-c[1])}))


def _resonance_grid(segs: list[Segment]) -> list[float]:
    """The three strongest peaks of the current residual's spectrum (set by the search)."""
    return list(segs[0].signals.get('_peaks', np.zeros(0)))


register(Effect(
    'residual_resonance', 'a resonance: a periodic component at a peak of the residual spectrum',
    lambda s, p: (('res_cos', 'res_sin'), np.column_stack([np.cos(2 * math.pi * p * s.signals['t']),
                                                          np.sin(2 * math.pi * p * s.signals['t'])])),
    grid=_resonance_grid,
    physical=lambda c, p, m: {'frequency_hz': p, 'amplitude': amplitude_phase(c)[0]}))


# -- the search ------------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class Added:
    """An effect in the model, with its grid value."""

    name: str
    param: float | None
    at_grid_edge: bool = False  # decided when chosen: a grid (spectral peaks) may change later
    provisional: bool = False  # one of two rivals not told apart: in the model, not reported


def _design(seg: Segment, added: list[Added]) -> tuple[np.ndarray, list[str], np.ndarray]:
    """Regressors, their names, and what the unit-coefficient effects take off the target."""
    cols, names = [seg.base], list(seg.base_names)
    offset = np.zeros(len(seg))
    for a in added:
        effect = REGISTRY[a.name]
        if seg.kind in WEAK_ROWS:
            n, c = effect.weak(seg, a.param)
            c = seg.project(c, input_based=effect.input_based)
        else:
            n, c = effect.columns(seg, a.param)
        if effect.unit_coefficient and seg.kind in WEAK_ROWS:
            offset = offset + np.asarray(c).ravel()
            continue
        cols.append(c)
        names += [f'{a.name}.{x}' for x in n]
    return np.column_stack(cols), names, offset


def _stack(segs: list[Segment], added: list[Added]) -> tuple[np.ndarray, np.ndarray, list[str]]:
    parts = [_design(s, added) for s in segs]
    return (np.vstack([p[0] for p in parts]),
            np.concatenate([s.y - p[2] for s, p in zip(segs, parts, strict=True)]), parts[0][1])


def fit_model(segs: list[Segment], added: list[Added], *, innovation: bool | None = None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[str], np.ndarray]:
    """The model with ``added`` fitted on ``segs``: (θ, standard errors, X, y, column names, residual).

    Ordinary least squares; where an added effect is a map of the closed-loop command
    (``through_command``) and the segments carry the command's innovation (the part of each
    window's command its own past cannot predict, weakform.command_innovation), that column
    joins X as a free nuisance: it takes the noise the command shares with the row, so the
    effect is fitted on the command's predictable part. For a gain this is two-stage least
    squares with the command's past as instruments (the control-function form of instrumental
    variables, Wooldridge, Econometric Analysis of Cross Section and Panel Data, 2010, §6.2).
    θ and X leave the nuisance out (a prediction has only the command); the residual, the
    fitting criterion, keeps it in. ``innovation`` True or False holds the nuisance column in
    or out whatever the effects (fitting errors of two models compare only so).
    """
    X, y, names = _stack(segs, added)
    nuisance = [getattr(s, 'command_innovation', None) for s in segs]
    if innovation is None:
        innovation = any(REGISTRY[a.name].through_command for a in added)
    if not innovation or any(n is None for n in nuisance):
        theta, std = scaled_least_squares(X, y)
        return theta, std, X, y, names, y - X @ theta
    X_aug = np.column_stack([X, np.concatenate(nuisance)])
    theta, std = scaled_least_squares(X_aug, y)
    k = X.shape[1]
    return theta[:k], std[:k], X, y, names, y - X_aug @ theta


def _refine(fit: list[Segment], added: list[Added], name: str, p: float | tuple, grid: list,
            mse_at_p: float, *, innovation: bool | None = None) -> tuple[float | tuple, np.ndarray]:
    """Move a grid value continuously to the least fitting error near it (fit data only).

    A scalar (a time constant) between its grid neighbours, on a log scale; a tuple (a bump's
    centre and width) by Nelder-Mead from the grid point, steps of a quarter of the width.
    ``innovation`` as in :func:`fit_model`.
    """
    from scipy import optimize

    def mse(value: float | tuple) -> float:
        return _fit_mse(fit, [*added, Added(name, value)], innovation=innovation)[0]

    if isinstance(p, tuple):
        x0 = np.asarray(p, float)
        smallest = 0.5 * min(g[-1] for g in grid)  # the last entry is a width: keep it resolvable
        step = np.full(len(x0), 0.25 * abs(x0[-1]) or 0.05)
        simplex = np.vstack([x0] + [x0 + np.diag(step)[i] for i in range(len(x0))])
        sol = optimize.minimize(lambda x: mse(tuple(float(v) for v in x)) if x[-1] >= smallest
                                else math.inf,
                                x0, method='Nelder-Mead',
                                options={'initial_simplex': simplex, 'maxfev': 80, 'xatol': 1e-3})
        best = tuple(float(v) for v in sol.x) if sol.fun < mse_at_p else p
    else:
        values = sorted(float(g) for g in grid)
        i = values.index(float(p))
        lo, hi = values[max(i - 1, 0)], values[min(i + 1, len(values) - 1)]
        if not (lo > 0 and hi > lo):
            best = p
        else:
            sol = optimize.minimize_scalar(lambda x: mse(math.exp(x)), bounds=(math.log(lo), math.log(hi)),
                                           method='bounded', options={'xatol': 1e-3})
            best = float(math.exp(sol.x)) if sol.fun < mse_at_p else p
    return best, fit_model(fit, [*added, Added(name, best)], innovation=innovation)[0]


def _fit_mse(fit: list[Segment], added: list[Added], *,
             innovation: bool | None = None) -> tuple[float, np.ndarray]:
    """Mean squared fitting residual of the model with ``added`` (:func:`fit_model`'s), and the residual."""
    r = fit_model(fit, added, innovation=innovation)[5]
    return float(np.mean(r ** 2)), r


def parameter_std(fit: list[Segment], added: list[Added], index: int) -> list[float]:
    """Standard error of the continuous parameter(s) of ``added[index]`` (a lag, a bump).

    From the curvature of the profile fitting error at the refined value.

    For least squares ``var p̂ = 2 σ² / SSE''(p̂)``; with ``SSE = n_eff · MSE`` (the residual's
    correlation length discounts neighbouring samples) and ``σ² = MSE(p̂)`` this is
    ``2 MSE / (n_eff MSE'')``, the Hessian's inverse for a pair. Steps of 2 % of each value.
    """
    a = added[index]
    p0 = np.atleast_1d(np.asarray(a.param, float))
    h = 0.02 * np.maximum(np.abs(p0), 1e-6)

    def mse(x: np.ndarray) -> float:
        value = float(x[0]) if len(x) == 1 else tuple(float(v) for v in x)
        return _fit_mse(fit, [*added[:index], Added(a.name, value), *added[index + 1:]])[0]
    m0, r0 = _fit_mse(fit, added)
    n_eff = max(len(r0) / correlation_length(r0), 1.0)
    k = len(p0)
    H = np.zeros((k, k))
    for i in range(k):
        for j in range(i, k):
            ei, ej = np.eye(k)[i] * h[i], np.eye(k)[j] * h[j]
            if i == j:
                H[i, i] = (mse(p0 + ei) - 2 * m0 + mse(p0 - ei)) / h[i] ** 2
            else:
                H[i, j] = H[j, i] = (mse(p0 + ei + ej) - mse(p0 + ei - ej) - mse(p0 - ei + ej)
                                     + mse(p0 - ei - ej)) / (4 * h[i] * h[j])
    try:
        cov = 2 * m0 / n_eff * np.linalg.inv(H)
    except np.linalg.LinAlgError:
        return [math.nan] * k
    return [float(math.sqrt(v)) if v > 0 else math.nan for v in np.diag(cov)]


@dataclasses.dataclass
class Step:
    """One round of the search: every candidate's score and the decision."""

    candidates: list[dict]
    chosen: str | None
    reason: str


def find_effects(fit: list[Segment], validation: list[Segment], *, min_gain: float = 0.05,
                 max_effects: int = 4, only: list[str] | None = None,
                 settle: Callable | None = None) -> dict:
    """Greedy forward search over the registry (see the module docstring); returns the report.

    ``settle(fit, added, top, ranked, min_gain) -> (score or None, note or None)`` may replace
    the round's best candidate by a rival family's, or (None) report neither of two that the
    data cannot tell apart: the note (``effects``, ``reason``, and ``held``, the best of the two,
    which stays in the model unreported so that what else the search finds is fitted beside
    it) goes into the report's ``not_told_apart``, and the search goes on without both families.
    """
    kind = fit[0].kind
    names = [n for n in (only or list(REGISTRY)) if REGISTRY[n].applies_to(kind)]
    added: list[Added] = []
    steps: list[Step] = []
    undecided: list[dict] = []
    theta, _, X_f, y_f, _, _ = fit_model(fit, added)
    X_v, y_v, _ = _stack(validation, added)
    mse_start = float(np.mean((y_v - X_v @ theta) ** 2))
    mse_now = mse_start
    while len(added) < max_effects:
        theta, _, X_f, y_f, _, r_fit = fit_model(fit, added)
        X_v, y_v, _ = _stack(validation, added)
        r_val = y_v - X_v @ theta
        n_eff = max(len(y_v) / correlation_length(r_val), 1.0)
        for s in fit + validation:
            s.signals['_peaks'] = spectrum_peaks(fit[0].t, r_fit)
        scores = []
        for name in names:
            if any(a.name == name for a in added):
                continue
            effect = REGISTRY[name]
            best = None
            for p in effect.grid(fit):
                cand = [*added, Added(name, p)]
                th_c, _, Xc, yc, _, r_c = fit_model(fit, cand)
                k_new = Xc.shape[1] - X_f.shape[1]
                if k_new and new_direction(X_f, Xc[:, X_f.shape[1]:]) < 1e-3:
                    continue
                mse_fit = float(np.mean(r_c ** 2))
                if best is None or mse_fit < best[0]:
                    best = (mse_fit, p, th_c, k_new)
            if best is None:
                scores.append({'effect': name, 'note': 'collinear with the model (cannot be told apart '
                               'on this data)'})
                continue
            mse_fit, p, th_c, k_new = best
            grid = effect.grid(fit)
            edge = p is not None and len(grid) > 2 and p in (grid[0], grid[-1])
            if effect.refine and kind in WEAK_ROWS and p is not None:
                p, th_c = _refine(fit, added, name, p, grid, mse_fit)
            Xv_c, yv_c, _ = _stack(validation, [*added, Added(name, p)])
            mse_val = float(np.mean((yv_c - Xv_c @ th_c) ** 2))
            k = k_new + (0 if p is None else 1)
            bic_gain = n_eff * math.log(mse_now / mse_val) - k * math.log(n_eff) if mse_val > 0 else math.inf
            scores.append({'effect': name, 'param': p, 'validation_mse': mse_val,
                           'reduction': 1 - mse_val / mse_now, 'heldout_bic_gain': bic_gain,
                           'parameters_added': k, 'at_grid_edge': edge})
        ranked = sorted((s for s in scores if 'heldout_bic_gain' in s),
                        key=lambda s: s['heldout_bic_gain'], reverse=True)
        order = ranked + [s for s in scores if 'heldout_bic_gain' not in s]
        if not ranked:
            steps.append(Step(order, None, 'no candidate left to test'))
            break
        top = ranked[0]
        if top['heldout_bic_gain'] < MIN_BIC_GAIN or top['reduction'] < min_gain:
            steps.append(Step(order, None, f'best candidate {top["effect"]} lowers the held-out error by '
                              f'{100 * top["reduction"]:.1f} % (held-out BIC gain '
                              f'{top["heldout_bic_gain"]:.1f}): not worth its parameters; stop'))
            break
        chosen, note = settle(fit, added, top, ranked, min_gain) if settle else (top, None)
        if chosen is None:
            added.append(Added(top['effect'], top['param'], top['at_grid_edge'], provisional=True))
            mse_now = top['validation_mse']
            undecided.append({**note, 'held': {'effect': top['effect'], 'param': top['param']}})
            names = [n for n in names if n not in note['effects']]
            steps.append(Step(order, None, note['reason']))
            continue
        top = chosen
        added.append(Added(top['effect'], top['param'], top['at_grid_edge']))
        mse_now = top['validation_mse']
        edge_note = (' (at the edge of its grid: the value may lie beyond it, or the term stands '
                     'in for something the library lacks)') if top['at_grid_edge'] else ''
        settled = f'; {note["reason"]}' if note else ''
        steps.append(Step(order, top['effect'], f'added {top["effect"]}: held-out error '
                          f'−{100 * top["reduction"]:.1f} %{edge_note}{settled}'))
    return {**_report(fit, validation, added, steps, mse_start), 'not_told_apart': undecided}


def _report(fit: list[Segment], validation: list[Segment], added: list[Added], steps: list[Step],
            mse_start: float) -> dict:
    theta, std, X_f, y_f, names, _ = fit_model(fit, added)
    X_v, y_v, _ = _stack(validation, added)
    r_after = y_v - X_v @ theta
    theta0, std0, _, _, names0, _ = fit_model(fit, [])
    X_v0, y_v0, _ = _stack(validation, [])
    r_before = y_v0 - X_v0 @ theta0
    coefs = dict(zip(names, theta.tolist(), strict=True))
    base_model = {**fit[0].known, **{n: coefs[n] for n in fit[0].base_names}, 'row': fit[0].kind}
    if 'F_c' not in base_model and 'F_c_pos' in base_model:
        base_model['F_c'] = 0.5 * (base_model['F_c_pos'] + base_model['F_c_neg'])
    effects = []
    for a in (a for a in added if not a.provisional):
        keys = [n for n in names if n.startswith(f'{a.name}.')]
        c = np.array([coefs[k] for k in keys])
        s = np.array([std[names.index(k)] for k in keys])
        refined = REGISTRY[a.name].refine and fit[0].kind in WEAK_ROWS  # else a grid's value
        param_std = parameter_std(fit, added, added.index(a)) if refined and a.param is not None else None
        effects.append({'effect': a.name, 'description': REGISTRY[a.name].description,
                        'param': a.param, 'param_std': param_std, 'at_grid_edge': a.at_grid_edge,
                        'coefficients': dict(zip(keys, c.tolist(), strict=True)),
                        'std': dict(zip(keys, s.tolist(), strict=True)),
                        'physical': REGISTRY[a.name].physical(c, a.param, base_model)})
    rms_b, rms_a = float(np.sqrt(np.mean(r_before ** 2))), float(np.sqrt(np.mean(r_after ** 2)))
    return {
        'kind': fit[0].kind, 'unit': fit[0].y_unit,
        'fit_samples': int(len(y_f)), 'validation_samples': int(len(y_v)),
        'base_model': {n: {'value': float(v), 'std': float(e)} for n, v, e in
                       zip(names0, theta0, std0, strict=True)},
        'added': effects,
        'model': {n: {'value': float(v), 'std': float(e)} for n, v, e in
                  zip(names, theta, std, strict=True)},
        'steps': [{'chosen': s.chosen, 'reason': s.reason, 'candidates': s.candidates} for s in steps],
        'validation_rms_before': rms_b, 'validation_rms_after': rms_a,
        'validation_relative_before': float(np.linalg.norm(r_before) / np.linalg.norm(y_v0)),
        'validation_relative_after': float(np.linalg.norm(r_after) / np.linalg.norm(y_v0)),
        'error_reduction': 1 - rms_a / rms_b if rms_b > 0 else 0.0,
        'residual_before': r_before, 'residual_after': r_after,
        'verdict': ('nothing worth adding: the model explains the held-out data as well as any '
                    'candidate' if not effects else
                    'added ' + ', '.join(e['effect'] for e in effects)),
    }
