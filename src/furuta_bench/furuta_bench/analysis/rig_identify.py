"""Identify a rig's whole Furuta plant from its closed-loop episodes (eqs. 2.25/2.26, chapter 4).

Two stages, both on the rig's own episodes with its known controller in the loop:

1. **Equation error** (the start): the pendulum row of eq. 2.26,
   ``C1 (θ̈ − φ̇² sinθ cosθ) − C2R cosθ φ̈ + D_P θ̇ = g C2 sinθ``, is linear in (C1, C2R, D_P) once
   g C2 is fixed (the scale, below); with them, the arm row of eq. 2.25 is linear in the drive
   and the arm: ``K_V V − I0 φ̈ − B φ̇ − F_c tanh(φ̇/ε) − k_s φ + K_V V_off = C1 (sin²θ φ̈ +
   2 φ̇ θ̇ sinθ cosθ) + C2R (θ̇² sinθ − cosθ θ̈)``. Derivatives from a Savitzky-Golay filter
   (cubic, 31 samples); least squares over every episode.
2. **Output error in closed loop** (kept): every training episode simulated whole from its
   initial condition with the rig's controller, driven by its recorded targets and feedforward
   (:func:`rig_loop.simulate_episode`), and the parameters moved (scipy ``least_squares``, trust
   region with bounds) to minimise the sum over episodes and angles of the squared error divided
   by the angle's largest measured value: the prediction score itself. Equation error alone
   leaves the prediction several times worse (docs/rig_identification.md).

What the data determines: every term is linear in the lumped vector, and the vector's scale is
free (multiplying all torques by one factor leaves the motion unchanged), so g C2 is fixed from
the rig's nominal pendulum first moment; the rest (I0, C1, C2R, K_V, B, F_c, D_P, V_off, k_s,
the drive's dead time) are identified relative to it. The arm length R = C2R / C2 and the
pendulum's C1 / C2 follow; R_m, k_t, k_m separately do not (only K_V = k_t/R_m and B).
Standard errors come from the final Jacobian (Gauss-Newton covariance), which takes the
samples as independent: the spread over cross-validation folds is the honest one and is reported
beside it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import savgol_filter

from . import rig_loop as rl
from .dataio import DataError
from .rig import Rig

#: parameters moved by the output-error stage: (name, kind); 'log' moves log(p / p_start)
FREE = (('I0', 'log'), ('C1', 'log'), ('C2R', 'log'), ('K_V', 'log'), ('B', 'log'),
        ('F_C', 'log'), ('D_P', 'lin'), ('V_OFF', 'lin'), ('K_S', 'lin'), ('DELAY', 'lin'))
COULOMB_EPS_RAD_S = 0.05
SMOOTH_SAMPLES = 31


def _index(name: str) -> int:
    return [n for n, _, _ in rl.PARAMETERS].index(name)


def _derivatives(angle: np.ndarray, dt: float) -> list[np.ndarray]:
    return [savgol_filter(angle, SMOOTH_SAMPLES, 3, deriv=i, delta=dt) for i in range(3)]


def equation_error_start(episodes: Sequence[rl.Episode], rig: Rig) -> np.ndarray:
    """The lumped vector from the two rows' equation error (stage 1 of the module docstring).

    Refused, naming the episodes: runs too still to identify from (the arm or the pendulum
    moves less than ten encoder steps), or a fit that comes out non-physical.
    """
    dt = rig.law.sample_time_s
    g_c2 = 9.81 * rig.pendulum_first_moment_kg_m
    rows_p, rhs_p, arm = [], [], []
    for ep in episodes:
        for i, name in enumerate(('arm', 'pendulum')):
            span = float(np.ptp(ep.measured[:, i]))
            if span < 10 * max(rig.quantum[i], 1e-4):
                raise DataError(f'{ep.source}: too still to identify from: the {name} angle spans '
                                f'{span:.3g} rad')
        phi = _derivatives(rig.signs[0] * ep.measured[:, 0], dt)
        theta = _derivatives(rig.signs[1] * ep.measured[:, 1], dt)
        keep = slice(SMOOTH_SAMPLES, len(ep.t) - SMOOTH_SAMPLES)
        p0, p1, p2 = (a[keep] for a in phi)
        t0, t1, t2 = (a[keep] for a in theta)
        s, c = np.sin(t0), np.cos(t0)
        rows_p.append(np.column_stack([t2 - p1 * p1 * s * c, -c * p2, t1]))
        rhs_p.append(g_c2 * s)
        arm.append((ep.volts[keep], p0, p1, p2, s, c, t1, t2))
    (c1, c2r, d_p), *_ = np.linalg.lstsq(np.vstack(rows_p), np.concatenate(rhs_p), rcond=None)
    if c1 <= 0 or c2r <= 0:
        raise DataError(f'the pendulum row gives C1 = {c1:.3g}, C2R = {c2r:.3g}: not physical '
                        '(check signs.pendulum and signs.arm of the rig)')
    rows_a, volts_a = [], []
    for volts, p0, p1, p2, s, c, t1, t2 in arm:
        coupling = c1 * (s * s * p2 + 2 * p1 * t1 * s * c) + c2r * (t1 * t1 * s - c * t2)
        rows_a.append(np.column_stack([p2, p1, np.tanh(p1 / COULOMB_EPS_RAD_S), p0, coupling,
                                       np.ones_like(p0)]))
        volts_a.append(volts)
    (i0_k, b_k, fc_k, ks_k, inv_k, voff), *_ = np.linalg.lstsq(np.vstack(rows_a),
                                                             np.concatenate(volts_a), rcond=None)
    if i0_k <= 0:
        raise DataError(f'the arm row gives I0/K_V = {i0_k:.3g}: not physical (check signs.arm '
                        'and the input column)')

    def vector(k_v: float) -> np.ndarray:
        p = np.zeros(rl.N_PARAMETERS)
        p[[rl.I0, rl.C1, rl.C2R, rl.GC2, rl.K_V]] = [i0_k * k_v, c1, c2r, g_c2, k_v]
        p[rl.B] = max(b_k, 1e-3) * k_v
        p[rl.F_C] = max(fc_k, 1e-3) * k_v
        p[rl.EPS] = COULOMB_EPS_RAD_S
        p[rl.D_P] = max(d_p, 0.0)
        p[rl.V_OFF] = -voff
        p[rl.K_S] = ks_k * k_v
        return p

    # The arm row's coupling terms fix K_V only weakly (their coefficient is 1/K_V): the start
    # takes the K_V of a grid about that value (or about C1 / I0-per-volt when it comes out
    # non-positive) whose closed-loop prediction of the episodes is best.
    centre = 1.0 / inv_k if inv_k > 0 else c1 / i0_k
    best, best_cost = None, math.inf
    for k_v in centre * np.geomspace(0.25, 4.0, 13):
        p = vector(k_v)
        cost = 0.0
        for ep in episodes:
            pred = rl.simulate_episode(p, ep, rig.law, rig.signs)
            err = (pred[:, :2] - ep.measured) / np.max(np.abs(ep.measured), axis=0)
            cost += float(np.mean(err ** 2)) if np.all(np.isfinite(err)) else math.inf
        if cost < best_cost:
            best, best_cost = p, cost
    if best is None:
        raise DataError('no drive gain K_V of the equation-error start keeps the simulated loop '
                        'finite: check the rig\'s signs and controller')
    return best


class _OutputError:
    """Residual vector of stage 2 over a set of episodes, and the map from free values to p."""

    def __init__(self, episodes: Sequence[rl.Episode], rig: Rig, start: np.ndarray) -> None:
        self.episodes, self.rig, self.start = list(episodes), rig, start.copy()
        self.idx = [_index(n) for n, _ in FREE]
        self.log = np.array([k == 'log' for _, k in FREE])
        # step of the linear ones: D_P a thousandth of g C2 per rad/s, V_off 0.1 V, k_s what
        # 0.1 V holds per rad, the dead time one sample
        k_v = start[rl.K_V]
        self.lin_scale = np.array([0, 0, 0, 0, 0, 0, 1e-3 * start[rl.GC2], 0.1, 0.1 * k_v,
                                   rig.law.sample_time_s], dtype=float)
        self.norm = [np.max(np.abs(ep.measured), axis=0) * math.sqrt(len(ep.t) * len(self.episodes))
                     for ep in self.episodes]

    def vector(self, z: np.ndarray) -> np.ndarray:
        p = self.start.copy()
        free = np.where(self.log, self.start[self.idx] * np.exp(z),
                        self.start[self.idx] + z * self.lin_scale)
        p[self.idx] = free
        return p

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo = np.full(len(FREE), -np.inf)
        hi = np.full(len(FREE), np.inf)
        for j, (name, _) in enumerate(FREE):
            if name in ('D_P', 'DELAY'):  # >= 0
                lo[j] = -self.start[self.idx[j]] / self.lin_scale[j]
            if name == 'DELAY':  # within one sample
                hi[j] = (self.rig.law.sample_time_s - self.start[rl.DELAY]) / self.lin_scale[j]
        return lo, hi

    def __call__(self, z: np.ndarray) -> np.ndarray:
        p = self.vector(z)
        out = []
        for ep, norm in zip(self.episodes, self.norm, strict=True):
            pred = rl.simulate_episode(p, ep, self.rig.law, self.rig.signs)
            out.append(((pred[:, :2] - ep.measured) / norm).ravel())
        r = np.concatenate(out)
        return np.where(np.isfinite(r), np.clip(r, -1.0, 1.0), 1.0)


def identify_rig(episodes: Sequence[rl.Episode], rig: Rig, *, max_evaluations: int = 60) -> dict:
    """The rig's lumped vector from its episodes: start, refinement, standard errors, scores.

    Returns ``{'vector', 'start', 'std', 'scores', 'evaluations'}``: the identified vector
    (layout :data:`rig_loop.PARAMETERS`), the equation-error start, the standard error of each
    free parameter (NaN where the Jacobian does not determine it), and the closed-loop
    prediction scores of the training episodes with each.
    """
    if not episodes:
        raise DataError('no episodes to identify from')
    start = equation_error_start(episodes, rig)
    # bounded ones start inside their bounds: the trust region's scaling stalls a start on one
    start[rl.DELAY] = 0.5 * rig.law.sample_time_s
    start[rl.D_P] = max(start[rl.D_P], 1e-3 * start[rl.GC2])
    problem = _OutputError(episodes, rig, start)
    lo, hi = problem.bounds()
    z0 = np.zeros(len(FREE))
    sol = least_squares(problem, z0, bounds=(lo, hi), method='trf', x_scale=1.0,
                        diff_step=1e-3, max_nfev=max_evaluations, xtol=1e-6, ftol=1e-8)
    p = problem.vector(sol.x)
    std = np.full(rl.N_PARAMETERS, math.nan)
    dof = max(sol.fun.size - len(FREE), 1)
    try:
        cov_z = np.linalg.inv(sol.jac.T @ sol.jac) * (2 * sol.cost / dof)
        dz = np.sqrt(np.clip(np.diag(cov_z), 0, None))
        derivative = np.where(problem.log, p[problem.idx], problem.lin_scale)
        std[problem.idx] = dz * derivative
    except np.linalg.LinAlgError:
        pass
    return {'vector': p, 'start': start, 'std': std, 'evaluations': int(sol.nfev),
            'scores': [score_episode(p, ep, rig) for ep in episodes],
            'start_scores': [score_episode(start, ep, rig) for ep in episodes]}


def score_episode(p: np.ndarray, episode: rl.Episode, rig: Rig) -> dict:
    """Closed-loop prediction score of one episode (:func:`rig_loop.episode_scores`)."""
    pred = rl.simulate_episode(p, episode, rig.law, rig.signs)
    return {'source': episode.source, **rl.episode_scores(pred[:, :2], episode.measured)}


def summary(scores: Sequence[dict]) -> dict:
    """Mean ± std over episodes of %NRMSE and R², and how many diverged."""
    nrmse = np.array([s['nrmse_pct'] for s in scores])
    r2 = np.array([s['r2'] for s in scores])
    ok = np.isfinite(nrmse) & ~np.array([s['diverged'] for s in scores])
    return {'episodes': len(scores), 'diverged': int((~ok).sum()),
            'nrmse_pct_mean': float(np.mean(nrmse[ok])) if ok.any() else math.nan,
            'nrmse_pct_std': float(np.std(nrmse[ok])) if ok.any() else math.nan,
            'r2_mean': float(np.mean(r2[ok])) if ok.any() else math.nan}


def cross_validate(episodes: Sequence[rl.Episode], rig: Rig, folds: int, **kwargs) -> dict:
    """K-fold cross-validation by episode (every ``folds``-th episode held out in turn)."""
    held, vectors = [], []
    for k in range(folds):
        train = [ep for i, ep in enumerate(episodes) if i % folds != k]
        test = [ep for i, ep in enumerate(episodes) if i % folds == k]
        fit = identify_rig(train, rig, **kwargs)
        vectors.append(fit['vector'])
        held += [score_episode(fit['vector'], ep, rig) for ep in test]
    return {'held_out': held, 'summary': summary(held), 'vectors': np.array(vectors)}
