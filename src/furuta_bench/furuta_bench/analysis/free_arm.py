"""Output-error search for a free arm (motor off, a cable or spring pulling it): where it stops.

The inverse model of :mod:`.residual` needs the arm to move; a free arm released at rest mostly
sticks, and what it lacks shows in where it goes and where it comes to rest. This search
simulates the rigid arm with Coulomb, stiction and viscous friction (eq. 2.4's static part) and
adds, one at a time, the torque term that explains the held-out motion best.
"""

from __future__ import annotations

import math

import numpy as np

from furuta_bench.analysis.dataio import DataError, Run
from furuta_friction._jit import njit


@njit
def _free_arm(t_out: np.ndarray, phi0: float, J: float, F_c: float, F_s: float, b: float,
              k: float, phi_k: float, c: float, A: float, n: float, psi: float,
              dt: float) -> np.ndarray:
    """φ at t_out of J φ̈ = τ(φ) − F_c sgn φ̇ − b φ̇ from rest; sticks while |τ| ≤ F_s (Karnopp)."""
    out = np.empty(len(t_out))
    phi, v, t = phi0, 0.0, t_out[0]
    v_eps = 1e-4
    for i in range(len(t_out)):
        while t < t_out[i] - 0.5 * dt:
            tau = c - k * (phi - phi_k) + A * math.sin(n * phi + psi)
            if abs(v) < v_eps and abs(tau) <= F_s:
                v = 0.0
            else:
                s = math.copysign(1.0, v) if abs(v) >= v_eps else math.copysign(1.0, tau)
                v_new = v + dt * (tau - F_c * s - b * v) / J
                # Coulomb friction cannot reverse the motion within a step: stop at zero instead
                v = 0.0 if v != 0.0 and v_new * v < 0.0 and abs(tau) <= F_s else v_new
            phi += dt * v
            t += dt
        out[i] = phi
    return out


#: torque terms a free-arm simulation can carry, with their parameters (name, start, lower, upper)
FREE_TERMS = {
    'constant_offset': [('c', 0.0, -1.0, 1.0)],
    'position_spring': [('k', 1e-3, 0.0, 1.0), ('phi_k', 0.0, -10.0, 10.0)],
    'torque_ripple': [('A', 1e-4, 0.0, 1.0), ('psi', 0.0, -math.pi, math.pi)],
}


def free_response(run: Run, *, fit_fraction: float = 0.6, min_gain: float = 0.05,
                  dt: float = 1e-4) -> dict:
    """Output-error search for a free arm: which torque term explains where it goes and stops.

    The simulation starts at rest at the release (the first sample that leaves the held angle
    by more than two encoder steps, less one sample) and is fitted, per candidate, by
    nonlinear least squares on the first ``fit_fraction`` of the motion; the held-out error is
    the RMS of φ over the rest, and the resting angle at the end. The base model is the rigid
    body with Coulomb, stiction and viscous friction only: released at rest with no torque it
    does not move at all.
    """
    from scipy import optimize
    J = float(run.meta.get('J_arm', math.nan))
    if not J > 0:
        raise DataError(f'{run.source}: free-arm simulation needs J_arm')
    t, phi = run.t, run['phi']
    q = float(np.min(np.diff(np.unique(phi)))) if len(np.unique(phi)) > 1 else 1e-3
    moved = np.flatnonzero(np.abs(phi - phi[0]) > 2 * q)
    if not len(moved):
        raise DataError(f'{run.source}: the arm never leaves its initial angle')
    i0 = max(int(moved[0]) - 1, 0)
    tt, pp = t[i0:], phi[i0:]
    split = int(len(tt) * fit_fraction)
    base_p = [('F_c', 1e-4, 0.0, 1.0), ('dF_s', 1e-4, 0.0, 1.0), ('b', 1e-4, 0.0, 1.0)]

    def simulate(names: list[str], x: np.ndarray, harmonic: float) -> np.ndarray:
        v = dict(zip(names, x, strict=True))
        return _free_arm(tt, pp[0], J, v['F_c'], v['F_c'] + v['dF_s'], v['b'], v.get('k', 0.0),
                         v.get('phi_k', 0.0), v.get('c', 0.0), v.get('A', 0.0), harmonic,
                         v.get('psi', 0.0), dt)

    def fit(terms: list[str], harmonic: float = 0.0) -> dict:
        spec = base_p + [p for term in terms for p in FREE_TERMS[term]]
        names = [p[0] for p in spec]
        x0 = np.array([p[1] for p in spec])
        lo, hi = np.array([p[2] for p in spec]), np.array([p[3] for p in spec])
        sol = optimize.least_squares(lambda x: simulate(names, x, harmonic)[:split] - pp[:split],
                                     x0, bounds=(lo, hi), x_scale='jac', max_nfev=400)
        sim = simulate(names, sol.x, harmonic)
        dof = max(split - len(names), 1)
        try:
            cov = np.linalg.pinv(sol.jac.T @ sol.jac) * float(np.sum(sol.fun ** 2) / dof)
            std = np.sqrt(np.clip(np.diag(cov), 0, None))
        except np.linalg.LinAlgError:
            std = np.full(len(names), math.nan)
        return {'terms': terms, 'harmonic': harmonic,
                'parameters': {n: {'value': float(v), 'std': float(s)} for n, v, s in
                               zip(names, sol.x, std, strict=True)},
                'fit_rms_rad': float(np.sqrt(np.mean((sim[:split] - pp[:split]) ** 2))),
                'heldout_rms_rad': float(np.sqrt(np.mean((sim[split:] - pp[split:]) ** 2))),
                'final_angle_rad': float(sim[-1]), 'measured_final_angle_rad': float(pp[-1]),
                'simulated': sim}

    base = current = fit([])
    steps = []
    while True:
        tried = []
        for term in FREE_TERMS:
            if term in current['terms']:
                continue
            harmonics = [float(n) for n in range(1, 13)] if term == 'torque_ripple' else [0.0]
            best = min((fit(current['terms'] + [term], h) for h in harmonics),
                       key=lambda r: r['fit_rms_rad'])
            tried.append((term, best))
        if not tried:
            break
        term, best = min(tried, key=lambda x: x[1]['heldout_rms_rad'])
        gain = 1 - best['heldout_rms_rad'] / current['heldout_rms_rad']
        ranking = [{'effect': n, 'heldout_rms_rad': r['heldout_rms_rad'],
                    'reduction': 1 - r['heldout_rms_rad'] / current['heldout_rms_rad']}
                   for n, r in sorted(tried, key=lambda x: x[1]['heldout_rms_rad'])]
        if gain < min_gain:
            steps.append({'chosen': None, 'candidates': ranking,
                          'reason': f'best candidate {term} lowers the held-out error by '
                          f'{100 * gain:.1f} %: stop'})
            break
        steps.append({'chosen': term, 'candidates': ranking,
                      'reason': f'added {term}: held-out φ error −{100 * gain:.1f} %'})
        current = best
    return {'t': tt, 'phi': pp, 'split_index': split, 'before': base, 'after': current,
            'steps': steps}
