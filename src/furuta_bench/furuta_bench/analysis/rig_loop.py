"""A recorded rig's closed loop replayed in simulation: its controller, its plant, its scores.

A rig's run is a file of measured angles in the rig's own columns, signs and units, with the
reference and the feedforward that drove its controller. :func:`simulate_episode` runs the plant
of eqs. 2.25/2.26 (thesis coordinates, eq. 2.28 state order) in the loop with the rig's linear
feedback law, from the episode's initial condition, driven by the recorded targets and
feedforward only; :func:`episode_scores` is the closed-loop prediction score of Dahdah & Forbes
(arXiv:2303.15318): %NRMSE = RMSE / max|measured| × 100 and R², each the mean over the two angles.

The controller (:class:`LinearFeedback`) is a PD law per channel with a first-order filtered
difference as the derivative,

    y[k] = τ/(1 + τ dt) (e[k] − e[k−1]) + y[k−1]/(1 + τ dt),    e = target − measured,
    u[k] = −Σ (kp e[k] + kd y[k]),    V[k] = sat(u[k] + feedforward[k], ±u_max),

its filter state zero and e[−1] = 0 at the file's first sample (the QUBE-Servo v1's
``controller.toml``; the replay reproduces the recorded ``control_output`` to 1e-14 V).

The plant's arm torque is the motor's ``K_V (V(t − d) + V_off) − B φ̇`` (``K_V = k_t/R_m``
[Nm/V], B the back-EMF ``k_t k_m / R_m`` plus viscous friction [Nm s/rad], d a dead time of the
drive), less a Coulomb friction ``F_c tanh(φ̇/ε)`` and a spring ``k_s φ`` (a rig's encoder cable);
the pendulum joint has viscous friction D_p. Parameter vector layout: :data:`PARAMETERS`.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
import tomllib

import numpy as np

from furuta_friction._jit import njit

from .dataio import DataError

#: names of the lumped plant vector, in the kernel's order, with units
PARAMETERS = (
    ('I0', 'kg m²', 'arm inertia with the pendulum mass at its tip, C3 + J (eq. 2.25)'),
    ('C1', 'kg m²', 'pendulum inertia about its joint (eq. 2.25)'),
    ('C2R', 'kg m²', 'pendulum first moment times arm length, C2 R (eq. 2.25)'),
    ('GC2', 'N m', 'gravity times the pendulum first moment, g C2 (eq. 2.26)'),
    ('K_V', 'Nm/V', 'motor torque per volt, k_t / R_m (1/k_u, section 4.1)'),
    ('B', 'Nm s/rad', 'arm damping: back-EMF k_t k_m / R_m plus viscous friction'),
    ('F_C', 'Nm', 'arm Coulomb friction'),
    ('EPS', 'rad/s', 'velocity over which the Coulomb friction is regularised (tanh)'),
    ('D_P', 'Nm s/rad', 'pendulum-joint viscous friction (M_FP, eq. 2.23)'),
    ('V_OFF', 'V', 'voltage offset of the drive'),
    ('K_S', 'Nm/rad', 'spring on the arm about φ = 0 (encoder cable)'),
    ('DELAY', 's', 'dead time of the drive, within one sample'),
)
(I0, C1, C2R, GC2, K_V, B, F_C, EPS, D_P, V_OFF, K_S, DELAY) = range(len(PARAMETERS))
N_PARAMETERS = len(PARAMETERS)


@dataclasses.dataclass(frozen=True)
class LinearFeedback:
    """A PD law on two channels (arm, pendulum) with filtered derivatives and saturation.

    Attributes
    ----------
    kp, kd : tuple of float
        Gains of the arm and the pendulum channel [V/rad, V s/rad].
    tau : float
        Derivative filter bandwidth τ [1/s].
    sample_time_s : float
        Control period dt [s].
    u_max : float
        Saturation of the applied input [V].
    """

    kp: tuple[float, float]
    kd: tuple[float, float]
    tau: float
    sample_time_s: float
    u_max: float

    @property
    def vector(self) -> np.ndarray:
        """(kp_arm, kd_arm, kp_pend, kd_pend, τ, dt, u_max) for the kernel."""
        return np.array([self.kp[0], self.kd[0], self.kp[1], self.kd[1], self.tau,
                         self.sample_time_s, self.u_max])

    def step(self, e: np.ndarray, state: np.ndarray) -> tuple[float, np.ndarray]:
        """The law's output u [V] for the errors (2,) of one sample, and the state it carries on.

        The state is (y_arm, y_pend, e_arm, e_pend) after the sample before.
        """
        a = 1.0 / (1.0 + self.tau * self.sample_time_s)
        y = self.tau * a * (e - state[2:]) + a * state[:2]
        u = -(self.kp[0] * e[0] + self.kd[0] * y[0] + self.kp[1] * e[1] + self.kd[1] * y[1])
        return u, np.concatenate([y, e])

    def replay(self, errors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The law's output u [V] on recorded errors (n, 2), and its state after each sample.

        The state (y_arm, y_pend, e_arm, e_pend) after sample k is what the law carries into k+1.
        """
        state = np.zeros(4)
        u = np.empty(len(errors))
        states = np.empty((len(errors), 4))
        for k, e in enumerate(errors):
            u[k], state = self.step(e, state)
            states[k] = state
        return u, states


def load_controller(path: str | pathlib.Path, channels: tuple[str, str], *, sample_time_s: float,
                    u_max: float) -> LinearFeedback:
    """A controller file (TOML: ``kp_<channel>``, ``kd_<channel>``, ``tau``), e.g. the QUBE's.

    Refused with the file and the key named: no such file, not TOML, a gain missing or not a
    finite number, τ not positive.
    """
    path = pathlib.Path(path)
    try:
        doc = tomllib.loads(path.read_text())
    except OSError as exc:
        raise DataError(f'controller {path}: cannot read: {exc.strerror}') from exc
    except tomllib.TOMLDecodeError as exc:
        raise DataError(f'controller {path}: not valid TOML: {exc}') from exc
    values = {}
    for key in [f'{g}_{c}' for c in channels for g in ('kp', 'kd')] + ['tau']:
        value = doc.get(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise DataError(f'controller {path}: {key} is missing or not a number (got {value!r}; '
                            f'needs kp_/kd_ of {", ".join(channels)} and tau)')
        values[key] = float(value)
    if values['tau'] <= 0:
        raise DataError(f'controller {path}: tau = {values["tau"]!r} must be > 0')
    return LinearFeedback(kp=(values[f'kp_{channels[0]}'], values[f'kp_{channels[1]}']),
                          kd=(values[f'kd_{channels[0]}'], values[f'kd_{channels[1]}']),
                          tau=values['tau'], sample_time_s=sample_time_s, u_max=u_max)


@njit
def _accelerations(phi: float, phi_dot: float, theta: float, theta_dot: float, volts: float,
                   p: np.ndarray) -> tuple[float, float]:
    """(φ̈, θ̈) of eqs. 2.25/2.26 with the rig's drive and friction (layout :data:`PARAMETERS`)."""
    s = math.sin(theta)
    c = math.cos(theta)
    c1 = p[1]
    c2r = p[2]
    arm_torque = (p[4] * (volts + p[9]) - p[5] * phi_dot - p[6] * math.tanh(phi_dot / p[7])
                  - p[10] * phi)
    arm = -2.0 * c1 * phi_dot * theta_dot * s * c - c2r * theta_dot * theta_dot * s + arm_torque
    pend = c1 * phi_dot * phi_dot * s * c + p[3] * s - p[8] * theta_dot
    inertia_arm = c1 * s * s + p[0]
    inv_den = 1.0 / (c1 * inertia_arm - (c2r * c) ** 2)
    return (c1 * arm + c2r * c * pend) * inv_den, (inertia_arm * pend + c2r * c * arm) * inv_den


@njit
def _rk4(x: np.ndarray, h: float, volts: float, p: np.ndarray) -> None:
    """One classical RK4 step of the mechanics with the voltage held, in place."""
    a1, b1 = _accelerations(x[0], x[1], x[2], x[3], volts, p)
    a2, b2 = _accelerations(x[0] + 0.5 * h * x[1], x[1] + 0.5 * h * a1, x[2] + 0.5 * h * x[3],
                            x[3] + 0.5 * h * b1, volts, p)
    a3, b3 = _accelerations(x[0] + 0.5 * h * (x[1] + 0.5 * h * a1), x[1] + 0.5 * h * a2,
                            x[2] + 0.5 * h * (x[3] + 0.5 * h * b1), x[3] + 0.5 * h * b2, volts, p)
    a4, b4 = _accelerations(x[0] + h * (x[1] + 0.5 * h * a2), x[1] + h * a3,
                            x[2] + h * (x[3] + 0.5 * h * b2), x[3] + h * b3, volts, p)
    v1, w1 = x[1], x[3]
    v2, w2 = x[1] + 0.5 * h * a1, x[3] + 0.5 * h * b1
    v3, w3 = x[1] + 0.5 * h * a2, x[3] + 0.5 * h * b2
    v4, w4 = x[1] + h * a3, x[3] + h * b3
    x[0] += h / 6.0 * (v1 + 2.0 * v2 + 2.0 * v3 + v4)
    x[1] += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    x[2] += h / 6.0 * (w1 + 2.0 * w2 + 2.0 * w3 + w4)
    x[3] += h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)


@njit
def closed_loop_kernel(p: np.ndarray, x0: np.ndarray, targets: np.ndarray, feedforward: np.ndarray,
                       law: np.ndarray, law_state: np.ndarray, previous_volts: float,
                       signs: np.ndarray, quantum: np.ndarray, substeps: int) -> np.ndarray:
    """The loop sample by sample: measure, control, hold the voltage over one period.

    Returns the measured angles (n, 2) in the rig's columns, ``signs * (φ, θ)`` before the
    encoders' rounding (the prediction), and the applied voltages in column 2. The law sees
    them rounded to ``quantum`` (0: ideal). Sample k's voltage acts from ``k dt + d``; before
    that the previous one still acts (d = p[DELAY] ≤ dt).
    """
    n = len(feedforward)
    out = np.empty((n, 3))
    x = x0.copy()
    kp1, kd1, kp2, kd2, tau, dt, u_max = law[0], law[1], law[2], law[3], law[4], law[5], law[6]
    a = 1.0 / (1.0 + tau * dt)
    y1, y2, e1_prev, e2_prev = law_state[0], law_state[1], law_state[2], law_state[3]
    h = dt / substeps
    held = previous_volts
    delay_steps = p[11] / h
    for k in range(n):
        m1 = signs[0] * x[0]
        m2 = signs[1] * x[2]
        out[k, 0] = m1
        out[k, 1] = m2
        if quantum[0] > 0.0:
            m1 = quantum[0] * math.floor(m1 / quantum[0] + 0.5)
        if quantum[1] > 0.0:
            m2 = quantum[1] * math.floor(m2 / quantum[1] + 0.5)
        e1 = targets[k, 0] - m1
        e2 = targets[k, 1] - m2
        y1 = tau * a * (e1 - e1_prev) + a * y1
        y2 = tau * a * (e2 - e2_prev) + a * y2
        e1_prev = e1
        e2_prev = e2
        volts = -(kp1 * e1 + kd1 * y1 + kp2 * e2 + kd2 * y2) + feedforward[k]
        volts = min(max(volts, -u_max), u_max)
        out[k, 2] = volts
        for j in range(substeps):
            if j + 1 <= delay_steps:
                _rk4(x, h, held, p)
            elif j < delay_steps:  # the change falls inside this sub-step: split it
                first = (delay_steps - j) * h
                _rk4(x, first, held, p)
                _rk4(x, h - first, volts, p)
            else:
                _rk4(x, h, volts, p)
        held = volts
    return out


@dataclasses.dataclass
class Episode:
    """One recorded run made ready for closed-loop simulation from sample ``start``.

    ``measured`` (n, 2) are the rig's angle columns from ``start`` on; ``x0`` the plant's initial
    state in thesis coordinates; ``law_state`` the controller's filter state carried into
    ``start`` (replayed on the recorded errors from the file's first sample).
    """

    source: str
    t: np.ndarray
    measured: np.ndarray
    targets: np.ndarray
    feedforward: np.ndarray
    volts: np.ndarray
    x0: np.ndarray
    law_state: np.ndarray
    previous_volts: float


def initial_velocity(t: np.ndarray, angle: np.ndarray, samples: int) -> float:
    """Slope at t[0] of a quadratic fitted to the first ``samples`` + 1 samples [rad/s].

    Only these samples are used: the prediction starts from what the first few samples show.
    """
    coeffs = np.polyfit(t[:samples + 1] - t[0], angle[:samples + 1], 2)
    return float(coeffs[1])


def prepare_episode(source: str, t: np.ndarray, measured: np.ndarray, targets: np.ndarray,
                    feedforward: np.ndarray, volts: np.ndarray, law: LinearFeedback,
                    signs: tuple[float, float], *, start: int, velocity_samples: int = 10) -> Episode:
    """An episode from its recorded columns (rig coordinates), the first ``start`` samples dropped.

    Refused, naming the file: fewer than ``start + 50`` samples, or a sample time that is not
    the controller's.
    """
    n = len(t)
    if n < start + max(50, velocity_samples + 1):
        raise DataError(f'{source}: {n} samples, too short to predict from sample {start} '
                        f'(needs at least {start + max(50, velocity_samples + 1)})')
    dt = np.diff(t)
    if np.max(np.abs(dt - law.sample_time_s)) > 0.05 * law.sample_time_s:
        raise DataError(f'{source}: sample time {float(np.median(dt)):.6g} s is not the '
                        f'controller\'s {law.sample_time_s:.6g} s')
    _, states = law.replay(targets[:start] - measured[:start])
    law_state = states[-1] if start > 0 else np.zeros(4)
    x0 = np.array([signs[0] * measured[start, 0],
                   signs[0] * initial_velocity(t[start:], measured[start:, 0], velocity_samples),
                   signs[1] * measured[start, 1],
                   signs[1] * initial_velocity(t[start:], measured[start:, 1], velocity_samples)])
    return Episode(source, t[start:] - t[start], measured[start:].copy(), targets[start:].copy(),
                   feedforward[start:].copy(), volts[start:].copy(), x0, law_state,
                   float(volts[start - 1]) if start > 0 else 0.0)


def simulate_episode(p: np.ndarray, episode: Episode, law: LinearFeedback,
                     signs: tuple[float, float], *, quantum: tuple[float, float] = (0.0, 0.0),
                     substeps: int = 2) -> np.ndarray:
    """Predicted angles (n, 2) of the episode in the rig's columns, and the voltages (column 2)."""
    return closed_loop_kernel(np.asarray(p, dtype=float), episode.x0, episode.targets,
                              episode.feedforward, law.vector, episode.law_state,
                              episode.previous_volts, np.asarray(signs, dtype=float),
                              np.asarray(quantum, dtype=float), int(substeps))


def episode_scores(predicted: np.ndarray, measured: np.ndarray) -> dict[str, float]:
    """%NRMSE and R² of a prediction, each the mean over the two angles (arXiv:2303.15318).

    Per angle: NRMSE = RMSE / max|measured| × 100, R² = 1 − Σ(e²) / Σ((m − mean m)²). A
    prediction that is not finite scores NaN ("diverged").
    """
    out = {}
    nrmse, r2 = [], []
    for i, name in enumerate(('arm', 'pendulum')):
        err = predicted[:, i] - measured[:, i]
        if not np.all(np.isfinite(err)):
            nrmse.append(math.nan)
            r2.append(math.nan)
        else:
            nrmse.append(float(np.sqrt(np.mean(err ** 2)) / np.max(np.abs(measured[:, i])) * 100))
            r2.append(float(1.0 - np.sum(err ** 2) / np.sum((measured[:, i] - measured[:, i].mean()) ** 2)))
        out[f'nrmse_{name}_pct'] = nrmse[-1]
        out[f'r2_{name}'] = r2[-1]
    out['nrmse_pct'] = float(np.mean(nrmse))
    out['r2'] = float(np.mean(r2))
    out['diverged'] = bool(not math.isfinite(out['nrmse_pct']) or
                           np.max(np.abs(predicted[:, :2])) > 100 * np.max(np.abs(measured)))
    return out
