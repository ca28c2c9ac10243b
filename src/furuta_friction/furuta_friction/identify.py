"""Friction identification of chapter 4 as pure functions of recorded signals.

Each estimator takes arrays (time [s], arm angle φ [rad], velocity φ̇ [rad/s], motor moment M_M
[Nm]) of one experiment and returns numbers with their uncertainty; the aggregation over repeats
(mean and sample standard deviation, eq. 4.4) is :func:`over_repeats`.

- 4.1: natural frequency of the P-controlled arm from the FFT peak, and the voltage constant
  k_u = K_p / (J_arm ω0²) (the thesis's K_u = 10 K_uov is the same with K_p in volts instead of
  the dSPACE-normalised gain);
- 4.2.1: F_s and F_c per direction from breakaway and sticking in slow ramps of M_M;
- 4.2.2: F_c and F_v per direction by the weighted least squares 4.3-4.5 on constant moments;
- 4.2.3: σ0 from the presliding response to a sub-stiction ramp, or the lower bound the encoder
  resolution allows when the deflection is not resolved;
- 4.2.4: F_s, F_c, v_s, F_v from the steady-state map 4.8 on velocity-controlled runs;
- the IDIM-LS inverse-model fit of robotics (EMPS benchmark) and a voltage-driven DC motor arm
  model (back-EMF) for devices logged in volts.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy import optimize, signal


@dataclasses.dataclass(frozen=True)
class Estimate:
    """A value, its standard uncertainty, and how it was obtained."""

    value: float
    std: float
    n: int
    method: str

    def as_dict(self) -> dict:
        """JSON-ready."""
        return {'value': self.value, 'std': None if not math.isfinite(self.std) else self.std,
                'n': self.n, 'method': self.method}


def over_repeats(values: list[float], method: str) -> Estimate:
    """Mean and sample standard deviation (eq. 4.4) of per-run values."""
    v = np.asarray([x for x in values if math.isfinite(x)], dtype=float)
    if len(v) == 0:
        return Estimate(math.nan, math.nan, 0, method)
    return Estimate(float(v.mean()), float(v.std(ddof=1)) if len(v) > 1 else math.nan, len(v), method)


# -- 4.1: natural frequency and voltage constant ---------------------------------------------------

def dominant_frequency(t: np.ndarray, x: np.ndarray) -> float:
    """Frequency of the FFT power peak of x(t) [Hz] (section 4.1, Fig. 4.2).

    The mean is removed, a Hann window applied and the signal zero-padded 16x; the peak is
    refined by a parabola through the log power of the three bins around it.
    """
    t, x = np.asarray(t, float), np.asarray(x, float)
    if len(t) < 16:
        raise ValueError(f'signal: {len(t)} samples, need >= 16')
    dt = float(np.median(np.diff(t)))
    y = (x - x.mean()) * np.hanning(len(x))
    n = 16 * len(y)
    power = np.abs(np.fft.rfft(y, n)) ** 2
    k = int(np.argmax(power[1:])) + 1
    if 1 <= k < len(power) - 1:
        a, b, c = np.log(power[k - 1:k + 2] + 1e-300)
        k = k + 0.5 * (a - c) / (a - 2 * b + c) if (a - 2 * b + c) != 0 else k
    return float(k / (n * dt))


def voltage_constant(f0_hz: float, K_p_v_per_rad: float, J_arm: float) -> float:
    """k_u = K_p / (J_arm ω0²) [V/Nm] from ω0 = sqrt(K_p / (k_u J_arm)) of eq. 4.2."""
    return K_p_v_per_rad / (J_arm * (2 * math.pi * f0_hz) ** 2)


# -- 4.2.1: breakaway and sticking ------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class StickSlipEvent:
    """Breakaway (``'breakaway'``: leaving a stuck interval) or sticking (``'stick'``)."""

    kind: str
    index: int
    t: float
    torque: float     # M_M at the event [Nm]
    direction: int    # +1 / -1: the sign of the motion that starts or ends


def stick_slip_events(t: np.ndarray, v: np.ndarray, torque: np.ndarray, *, v_stick: float,
                      min_stuck_s: float = 0.05) -> list[StickSlipEvent]:
    """Breakaway and sticking in slow-ramp data, found automatically (section 4.2.1).

    Stuck: |φ̇| < v_stick for at least ``min_stuck_s``. A breakaway is the first sample after a
    stuck interval with |φ̇| ≥ v_stick; a sticking event is the first sample of a stuck interval
    after motion. ``v_stick`` should sit above the velocity noise and below the sliding speeds.
    """
    t, v, torque = (np.asarray(a, float) for a in (t, v, torque))
    dt = float(np.median(np.diff(t)))
    stuck = np.abs(v) < v_stick
    edges = np.flatnonzero(np.diff(stuck.astype(np.int8))) + 1
    bounds = np.concatenate([[0], edges, [len(v)]])
    events: list[StickSlipEvent] = []
    runs = [(int(a), int(b), bool(stuck[a])) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
    long_stuck = [s and (b - a) * dt >= min_stuck_s for a, b, s in runs]
    for i, (a, b, s) in enumerate(runs):
        if s or i == 0 or not long_stuck[i - 1]:
            continue
        # motion run [a, b) after a long stuck interval: breakaway at a
        direction = int(np.sign(v[min(b - 1, a + max(1, (b - a) // 2))]))
        events.append(StickSlipEvent('breakaway', a, float(t[a]), float(torque[a]), direction))
        if i + 1 < len(runs) and long_stuck[i + 1]:
            events.append(StickSlipEvent('stick', b, float(t[b]), float(torque[b]), direction))
    return events


def friction_levels(events: list[StickSlipEvent]) -> dict[str, Estimate]:
    """F_s± from the breakaway moments, F_c± from the sticking moments, magnitudes [Nm]."""
    out = {}
    for kind, name in (('breakaway', 'F_s'), ('stick', 'F_c')):
        for direction, side in ((1, 'pos'), (-1, 'neg')):
            values = [abs(e.torque) for e in events if e.kind == kind and e.direction == direction
                      and np.sign(e.torque) == direction]
            out[f'{name}_{side}'] = over_repeats(values, f'{kind} moments (4.2.1)')
    return out


def savgol_window(dt: float, smooth_s: float, minimum: int = 5) -> int:
    """Odd Savitzky-Golay window of about ``smooth_s`` seconds at sample time dt, >= ``minimum``."""
    return max(minimum, int(round(smooth_s / dt)) | 1)


def sliding_friction(t: np.ndarray, v: np.ndarray, torque: np.ndarray, *, J_arm: float,
                     v_min: float, smooth_s: float = 0.02) -> dict[str, Estimate]:
    """F_c± (and F_v±) from the sliding branch of ramp data, inertia-corrected (4.2.1, eq. 4.1).

    Reading F_c off the moment at which the arm sticks, as Table 4.1 does, is biased low: the arm
    coasts on its kinetic energy after M_M has fallen below F_c (section 4.2.1 explains the
    spread of Table 4.1 this way). Here the friction while sliding is ``M_M − J_arm φ̈`` (eq.
    4.1), φ̈ from a Savitzky-Golay derivative of φ̇, fitted as F_c + F_v |φ̇| over the samples with
    |φ̇| ≥ v_min (well above v_s, where g(φ̇) = F_c) per direction.
    """
    t, v, M = (np.asarray(a, float) for a in (t, v, torque))
    dt = float(np.median(np.diff(t)))
    window = savgol_window(dt, smooth_s)
    acc = signal.savgol_filter(v, window, 2, deriv=1, delta=dt)
    friction = M - J_arm * acc
    out = {}
    for direction, side in ((1, 'pos'), (-1, 'neg')):
        sel = direction * v >= v_min
        if sel.sum() < 10:
            out[f'F_c_{side}'] = out[f'F_v_{side}'] = Estimate(math.nan, math.nan, 0, 'sliding branch')
            continue
        fit = least_squares_fit(np.column_stack([np.ones(int(sel.sum())), np.abs(v[sel])]),
                                direction * friction[sel], ('F_c', 'F_v'))
        for i, name in enumerate(('F_c', 'F_v')):
            out[f'{name}_{side}'] = Estimate(float(fit.theta[i]), float(fit.std[i]), int(sel.sum()),
                                             'sliding branch, inertia-corrected (4.1, 4.2.1)')
    return out


# -- 4.2.2: weighted least squares on constant moments ----------------------------------------------

def steady_velocity(v: np.ndarray, *, settle_fraction: float = 0.5,
                    sigma_floor: float = 1e-6) -> tuple[float, float]:
    """(mean, sample std) of φ̇ over the last part of a constant-moment run (eqs. 4.4, 4.5)."""
    v = np.asarray(v, float)
    tail = v[int(len(v) * settle_fraction):]
    return float(tail.mean()), max(float(tail.std(ddof=1)), sigma_floor)


def viscous_wls(torque: np.ndarray, mu_v: np.ndarray, sigma_v: np.ndarray) -> dict[str, Estimate]:
    """a1 = F_c and a2 = F_v of ``M = a1 + a2 μ`` minimising eq. 4.3 (weights 1/σ̂²) [Nm, Nm s/rad].

    Closed-form weighted least squares; the standard errors are those of the weighted fit,
    scaled by its residual variance when there are more points than parameters.
    """
    M, mu, s = (np.abs(np.asarray(a, float)) for a in (torque, mu_v, sigma_v))
    if len(M) < 2:
        raise ValueError(f'viscous fit: {len(M)} runs, need >= 2 distinct moments')
    X = np.column_stack([np.ones_like(mu), mu])
    w = 1.0 / s ** 2
    A = X.T @ (X * w[:, None])
    theta = np.linalg.solve(A, X.T @ (w * M))
    resid = M - X @ theta
    cov = np.linalg.inv(A)
    if len(M) > 2:
        cov *= float(np.sum(w * resid ** 2) / (len(M) - 2))
    std = np.sqrt(np.diag(cov))
    return {'F_c': Estimate(float(theta[0]), float(std[0]), len(M), 'WLS 4.3-4.5'),
            'F_v': Estimate(float(theta[1]), float(std[1]), len(M), 'WLS 4.3-4.5')}


# -- 4.2.3: presliding stiffness --------------------------------------------------------------------

#: fewest encoder steps of presliding deflection for σ0 to count as measured
MIN_QUANTA = 10


def presliding_stiffness(phi: np.ndarray, torque: np.ndarray, *, F_s: float,
                         quantization: float) -> tuple[float, bool, float]:
    """σ0 from a sub-stiction ramp, or the bound the encoder allows (section 4.2.3).

    At rest the LuGre deflection obeys dz/dφ = 1 − σ0 z/g, so F = σ0 z = g (1 − e^{−σ0 φ/g}) with
    g = F_s near zero velocity: φ − φ_0 = (1/σ0) w with w = −F_s ln(1 − M/F_s), linear in 1/σ0.
    Returns ``(value, measured, observed_range_rad)``: with at least :data:`MIN_QUANTA` steps of
    deflection the fitted σ0 and True; otherwise the lower bound σ0 > max|M| / (range + q) (the
    true deflection is below the observed range plus one step) and False.
    """
    phi, M = np.asarray(phi, float), np.abs(np.asarray(torque, float))
    keep = M < 0.95 * F_s
    phi, M = phi[keep], M[keep]
    observed = float(np.ptp(phi)) if len(phi) else 0.0
    if quantization > 0 and observed < MIN_QUANTA * quantization:
        return float(M.max() / (observed + quantization)), False, observed
    w = -F_s * np.log1p(-M / F_s)
    X = np.column_stack([np.ones_like(w), w])
    (_, inv_sigma0), *_ = np.linalg.lstsq(X, np.abs(phi - phi[0]), rcond=None)
    return float(1.0 / inv_sigma0), True, observed


# -- 4.2.4: steady-state map ------------------------------------------------------------------------

def steady_state_map(v: np.ndarray | float, F_c: float, F_s: float, v_s: float,
                     F_v: float) -> np.ndarray:
    """Eq. 4.8 for one direction, magnitudes: g(v) + F_v |v| with g = F_c + (F_s − F_c) e^{−(v/v_s)²}."""
    v = np.abs(np.asarray(v, float))
    return F_c + (F_s - F_c) * np.exp(-(v / v_s) ** 2) + F_v * v


def fit_steady_state_map(mu_v: np.ndarray, torque: np.ndarray,
                         sigma_v: np.ndarray) -> dict[str, Estimate]:
    """F_c, F_s, v_s, F_v of one direction from (mean velocity, mean moment) points (4.2.4).

    Weighted nonlinear least squares with the weights of eq. 4.3; standard errors from the
    Jacobian at the optimum, scaled by the residual variance.
    """
    v, M, s = (np.abs(np.asarray(a, float)) for a in (mu_v, torque, sigma_v))
    if len(v) < 5:
        raise ValueError(f'steady-state map: {len(v)} points, need >= 5 for 4 parameters')
    w = 1.0 / s

    def resid(p: np.ndarray) -> np.ndarray:
        return w * (steady_state_map(v, *p) - M)
    fast = v > np.median(v)
    slope, icpt = np.polyfit(v[fast], M[fast], 1)
    p0 = [max(icpt, 1e-9), max(M[np.argmin(v)], icpt * 1.1), float(np.median(v)) / 2,
          max(slope, 1e-12)]
    lower, upper = [0, 0, 1e-6, 0], [np.inf, np.inf, np.inf, np.inf]
    sol = optimize.least_squares(resid, p0, bounds=(lower, upper), x_scale='jac')
    dof = max(len(v) - 4, 1)
    J = sol.jac
    try:
        cov = np.linalg.inv(J.T @ J) * float(np.sum(sol.fun ** 2) / dof)
        std = np.sqrt(np.diag(cov))
    except np.linalg.LinAlgError:
        std = np.full(4, np.nan)
    return {name: Estimate(float(sol.x[i]), float(std[i]), len(v), 'steady-state map 4.8')
            for i, name in enumerate(('F_c', 'F_s', 'v_s', 'F_v'))}


# -- inverse-model least squares (IDIM-LS) -----------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class InverseModelFit:
    """Result of a linear-in-parameters inverse-model fit."""

    names: tuple[str, ...]
    theta: np.ndarray
    std: np.ndarray
    relative_error: float        # ||y − Xθ|| / ||y||
    residual: np.ndarray

    def as_dict(self) -> dict[str, dict]:
        """Name -> value and standard error."""
        return {n: {'value': float(v), 'std': float(s)} for n, v, s in
                zip(self.names, self.theta, self.std, strict=True)}


def zero_phase_lowpass(x: np.ndarray, cutoff_hz: float, fs: float, order: int = 4) -> np.ndarray:
    """Butterworth low-pass of ``order`` at ``cutoff_hz`` run forwards and backwards (no lag)."""
    b, a = signal.butter(order, cutoff_hz / (fs / 2))
    return signal.filtfilt(b, a, x)


def filtered_derivatives(t: np.ndarray, q: np.ndarray, *, cutoff_hz: float,
                         order: int = 4) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Zero-phase Butterworth low-pass of q, then central differences: (q_f, q̇, q̈)."""
    t, q = np.asarray(t, float), np.asarray(q, float)
    fs = 1.0 / float(np.median(np.diff(t)))
    if not 0 < cutoff_hz < fs / 2:
        raise ValueError(f'cutoff_hz = {cutoff_hz!r}: must be in (0, {fs / 2:g}) for {fs:g} Hz data')
    qf = zero_phase_lowpass(q, cutoff_hz, fs, order)
    qd = np.gradient(qf, t)
    return qf, qd, np.gradient(qd, t)


def scaled_least_squares(X: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ordinary least squares on unit-norm columns: (θ, standard errors from σ̂² (XᵀX)⁻¹).

    Columns are scaled to unit norm first (regressors differ by orders of magnitude); a
    collinear set gets the pseudo-inverse's errors instead of failing; no columns, empty results.
    """
    if X.shape[1] == 0:
        return np.zeros(0), np.zeros(0)
    scale = np.linalg.norm(X, axis=0)
    scale[scale == 0] = 1.0
    theta, *_ = np.linalg.lstsq(X / scale, y, rcond=None)
    theta = theta / scale
    r = y - X @ theta
    dof = max(len(y) - X.shape[1], 1)
    try:
        cov = np.linalg.pinv((X / scale).T @ (X / scale)) / np.outer(scale, scale) * float(r @ r / dof)
        std = np.sqrt(np.clip(np.diag(cov), 0, None))
    except np.linalg.LinAlgError:
        std = np.full(X.shape[1], math.nan)
    return theta, std


def least_squares_fit(X: np.ndarray, y: np.ndarray, names: tuple[str, ...]) -> InverseModelFit:
    """Ordinary least squares with the usual standard errors σ̂² (XᵀX)⁻¹."""
    theta, std = scaled_least_squares(X, y)
    r = y - X @ theta
    return InverseModelFit(names, theta, std, float(np.linalg.norm(r) / np.linalg.norm(y)), r)


def idim_ls(t: np.ndarray, q: np.ndarray, force: np.ndarray, *,
            cutoff_hz: float = 100.0) -> tuple[InverseModelFit, np.ndarray]:
    """IDIM-LS of ``F = M q̈ + F_v q̇ + F_c sign(q̇) + offset`` (EMPS benchmark, eq. 1 there).

    Position low-passed (Butterworth 4, zero phase) and differentiated by central differences;
    returns the fit and the observation matrix (to evaluate the model on other data).
    """
    _, qd, qdd = filtered_derivatives(t, q, cutoff_hz=cutoff_hz)
    X = idim_regressors(qd, qdd)
    return least_squares_fit(X, np.asarray(force, float), ('M', 'F_v', 'F_c', 'offset')), X


def idim_regressors(qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    """Observation matrix [q̈, q̇, sign(q̇), 1]."""
    return np.column_stack([qdd, qd, np.sign(qd), np.ones_like(qd)])


def relative_error(y: np.ndarray, y_model: np.ndarray) -> float:
    """||y − y_model|| / ||y||."""
    return float(np.linalg.norm(np.asarray(y) - y_model) / np.linalg.norm(y))
