"""The Furuta pendulum in closed loop as regression data: the weak form of its equations.

Both rows of the plant's equations (2.25/2.26) are written as balances of generalised momentum,
from the Lagrangian of eq. 2.16 (``T = ½ (C1 sin²θ + C3 + J) φ̇² − C2 R φ̇ θ̇ cos θ + ½ C1 θ̇²``,
``V = g C2 cos θ``)::

    p_φ = (C1 sin²θ + C3 + J) φ̇ − C2 R cos θ θ̇,     dp_φ/dt = M_M − M_F + (arm effects)
    p_θ = −C2 R cos θ φ̇ + C1 θ̇,                     dp_θ/dt = ∂L/∂θ − M_FP
    ∂L/∂θ = C1 sin θ cos θ φ̇² + C2 R sin θ φ̇ θ̇ + g C2 sin θ

and multiplied by smooth test functions ψ_j of compact support (``ψ = (1 − s²)⁴`` over a window
of half-width h, normalised to ∫ψ dt = 1) and integrated by parts, as in weak-form SINDy:
``∫ψ ṗ dt = −∫ψ̇ p dt``. No derivative of the data is taken beyond the velocities inside p, and
those enter linearly, so the sum by parts moves their difference quotient onto ψ̇: a quantised
angle costs its quantum times the norm of ψ̈, not a second difference. Each window is one row::

    arm:       y_j = ∫ψ_j u dt + ∫ψ̇_j p_φ dt = ∫ψ_j (M_F − (applied − u) − arm effects) dt   [Nm]
    pendulum:  y_j = ∫ψ̇_j p_θ dt + ∫ψ_j ∂L/∂θ dt = ∫ψ_j M_FP dt                            [Nm]

with u the torque the bag reports as applied. A row is a ψ-weighted mean torque, so the held-out
error of every candidate is the RMS of these rows in Nm (the metric of :func:`find_furuta`).

Friction, the arm's M_F, is only a function of the velocity while the arm slides; where it sticks
it is whatever holds the arm, which no model evaluates. So arm windows in which the smoothed
velocity falls below ``v_stick`` anywhere are left out; that also makes sgn φ̇ constant over
every arm window, so its column does not depend on when the velocity estimate crosses zero.
The threshold is set from the data (the angle quantum over the smoothing window) unless given.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib

import numpy as np
import yaml
from scipy import sparse

from furuta_bench.analysis import residual as rs
from furuta_bench.analysis.dataio import DataError, Run
from furuta_bench.analysis.effect_checks import refusal, resolvable_harmonics
from furuta_bench.analysis.residual_structure import blind_to_structure, remaining_structure
from furuta_bench.analysis.rival_effects import settle_rivals
from furuta_friction import lugre
from furuta_friction.params import FrictionParams
from furuta_plant_sim.model import FurutaParams, PlantParameterError

#: half-widths of the test functions [s]. The quantisation noise of a row falls as h^-2.5, and
#: closed-loop bias with it (the command carries the sensors' noise back into the regressors: a
#: 10 % gain error reads 4.7 / 7.2 / 8.1 / 8.4 % at h = 30 / 50 / 80 / 120 ms on 2π/4096 encoders);
#: a longer arm window keeps fewer windows free of sticking (a 10 ms dead time is lost at 100 ms).
#: The pendulum's joint has no stick windows to avoid.
ARM_HALF_WIDTH_S = 0.08
PENDULUM_HALF_WIDTH_S = 0.15
#: Savitzky-Golay window of the smoothed velocities used inside non-linear terms [s]
SMOOTH_S = 0.03
MIN_WINDOWS = 40
#: the lags of the command's past that predict its slow part (command_innovation): past the
#: arm window's full width 2h by 10 ms, then every 20 ms over a third of a second [s]
INSTRUMENT_LAG_OFFSETS_S = tuple(0.01 + 0.02 * k for k in range(17))
#: the default current model of the arm's friction: the plant's own Table C.2 set
TABLE_C2_FRICTION = FrictionParams()
ROW_KINDS = ('furuta_arm', 'furuta_pendulum')


def angle_quantum(x: np.ndarray) -> float:
    """Smallest step between distinct recorded values of an angle [rad] (0: continuous)."""
    steps = np.diff(np.unique(np.round(x, 12)))
    steps = steps[steps > 1e-9]
    if len(steps) < 3:
        return 0.0
    q = float(np.min(steps))
    # an encoder shows every level as a multiple of one quantum; noise shows no such step
    return q if np.median(steps) < 1.5 * q else 0.0


def test_functions(t: np.ndarray, half_width_s: float, *, stride_s: float | None = None,
                   input_shift_s: float = 0.0) -> tuple[np.ndarray, sparse.csr_matrix,
                                                        sparse.csr_matrix, sparse.csr_matrix]:
    """Window centres and the (m, n) quadrature matrices ψ_j(t_k) Δt_k, ψ_j(t_k + shift) Δt_k, ψ̇_j(t_k) Δt_k.

    ``ψ(s) = A (1 − s²)⁴`` with ``s = (t − c)/h`` on |s| < 1 and ``A`` such that ∫ψ dt = 1
    (A = 315 / (256 h)); Δt_k is the trapezoid weight of sample k. The second matrix evaluates
    ψ ``input_shift_s`` later, for an input held over each period (ZOH: its integral centres
    half a sample on).
    """
    n = len(t)
    h = float(half_width_s)
    stride = stride_s or h / 2
    centres = np.arange(t[0] + h, t[-1] - h, stride)
    dt = np.gradient(t)
    a = 315.0 / (256.0 * h)
    rows, cols, psi, psi_in, dpsi = [], [], [], [], []
    starts = np.searchsorted(t, centres - h, side='left')
    ends = np.searchsorted(t, centres + h, side='right')
    for j, (c, i0, i1) in enumerate(zip(centres, starts, ends, strict=True)):
        k = np.arange(i0, min(i1 + 1, n))
        s = (t[k] - c) / h
        s_in = np.clip((t[k] + input_shift_s - c) / h, -1.0, 1.0)
        w = np.where(np.abs(s) < 1.0, 1.0 - s * s, 0.0)
        rows.append(np.full(len(k), j))
        cols.append(k)
        psi.append(a * w ** 4 * dt[k])
        psi_in.append(a * (1.0 - s_in * s_in) ** 4 * dt[k])
        dpsi.append(a * 4.0 * w ** 3 * (-2.0 * s / h) * dt[k])
    r, c = np.concatenate(rows), np.concatenate(cols)
    shape = (len(centres), n)
    return (centres, *(sparse.csr_matrix((np.concatenate(v), (r, c)), shape=shape)
                       for v in (psi, psi_in, dpsi)))


@dataclasses.dataclass
class WeakSegment(rs.Segment):
    """One row of the equations of one run, as weak-form regression data.

    A :class:`furuta_bench.analysis.residual.Segment` whose rows are windows: ``t`` their centres.
    ``signals`` stay per sample (the whole run) and effects give per-sample columns, which
    :meth:`project` integrates against the windows kept: ``psi_state`` for signals at the
    sample instants, ``psi_input`` for the input (held over each period when the bag says so).
    """

    psi_state: sparse.csr_matrix | None = None
    psi_input: sparse.csr_matrix | None = None
    command_innovation: np.ndarray | None = None  # per window [Nm] (arm row)

    def take(self, mask: np.ndarray) -> WeakSegment:
        """The windows where mask is True (signals stay whole: they are per sample)."""
        idx = np.flatnonzero(mask)
        return dataclasses.replace(self, t=self.t[idx], y=self.y[idx], base=self.base[idx],
                                   psi_state=self.psi_state[idx], psi_input=self.psi_input[idx],
                                   command_innovation=None if self.command_innovation is None
                                   else self.command_innovation[idx])

    def project(self, columns: np.ndarray, *, input_based: bool = False) -> np.ndarray:
        """Per-sample columns (n, k) integrated against the kept windows: (m, k)."""
        psi = self.psi_input if input_based else self.psi_state
        return np.asarray(psi @ np.asarray(columns, float).reshape(psi.shape[1], -1))


def stick_threshold(quantum: float, dt: float, smooth_s: float = SMOOTH_S) -> float:
    """Velocity below which an arm window counts as sticking [rad/s].

    Three velocity resolutions of a cubic Savitzky-Golay derivative over ``smooth_s`` of angles
    quantised at ``quantum`` (about q / smooth_s each), and at least 0.05 rad/s: below that the
    LuGre map of Table C.2 is still in its Stribeck region (v_s = 0.04 rad/s).
    """
    return max(0.05, 3.0 * quantum / max(smooth_s, dt))


def momentum_balance(run: Run, plant: FurutaParams, *, smooth_s: float = SMOOTH_S
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """Per sample: p_φ, p_θ [N m s], ∂L/∂θ [Nm] of the module docstring, and the signals.

    Velocities are central differences inside the momenta (linear there: summed by parts onto
    ψ̇) and Savitzky-Golay derivatives (``smooth_s``) inside the non-linear terms and the
    friction's sign; ``signals`` holds both, the angles, the torque ``u`` and the time ``t``.
    """
    t, phi, theta = run.t, run['phi'], run['theta']
    phi_dot_c, theta_dot_c = np.gradient(phi, t), np.gradient(theta, t)
    phi_dot_s = rs.smoothed_derivatives(t, phi, smooth_s)[0]
    theta_dot_s = rs.smoothed_derivatives(t, theta, smooth_s)[0]
    s, c = np.sin(theta), np.cos(theta)
    C1, C2, C3, J, R, g = (float(x) for x in plant.dynamics_vector)
    p_phi = (C1 * s * s + C3 + J) * phi_dot_c - C2 * R * c * theta_dot_c
    p_theta = -C2 * R * c * phi_dot_c + C1 * theta_dot_c
    dL_dtheta = C1 * s * c * phi_dot_s ** 2 + C2 * R * s * phi_dot_s * theta_dot_s + g * C2 * s
    signals = {'phi': phi, 'theta': theta, 'u': run['torque'], 'vel': phi_dot_s, 'vel_c': phi_dot_c,
               'theta_dot': theta_dot_s, 'theta_dot_c': theta_dot_c, 't': t - t[0]}
    return p_phi, p_theta, dL_dtheta, signals


def steady_friction(v: np.ndarray, friction: FrictionParams, model: str = 'lugre') -> np.ndarray:
    """The arm friction's steady-state map [Nm]: LuGre's (eq. 4.8) or the tanh Coulomb's.

    ``'coulomb_tanh'`` is ``F_c± tanh(v/ε) + F_v± v``, plant_sim's ``arm_friction_model`` of
    that name (a rig's identified friction).
    """
    if model == 'lugre':
        return lugre.steady_state_force(v, friction)
    if model != 'coulomb_tanh':
        raise ValueError(f"friction model = {model!r}: must be 'lugre' or 'coulomb_tanh'")
    pos = v >= 0
    return (np.where(pos, friction.F_c_pos, friction.F_c_neg) * np.tanh(v / friction.coulomb_reg_vel)
            + np.where(pos, friction.F_v_pos, friction.F_v_neg) * v)


def furuta_segments(run: Run, plant: FurutaParams, *, friction: FrictionParams | None = None,
                    friction_model: str = 'lugre', input_hold: bool = True,
                    v_stick: float | None = None,
                    arm_half_width_s: float = ARM_HALF_WIDTH_S,
                    pendulum_half_width_s: float = PENDULUM_HALF_WIDTH_S,
                    smooth_s: float = SMOOTH_S) -> tuple[WeakSegment, WeakSegment]:
    """The arm and pendulum rows of a closed-loop run (module docstring).

    Parameters
    ----------
    run : Run
        Columns phi, theta [rad] and torque [Nm] (the applied torque the bag reports); a
        ``pendulum_friction`` column [Nm] is a known joint friction, taken off the pendulum row.
    plant : FurutaParams
        C1, C2, C3, J, R, g of eqs. 2.25/2.26.
    friction : FrictionParams or None
        The arm friction held fixed (its steady-state map, :func:`steady_friction` of
        ``friction_model``); None fits Coulomb and viscous levels per direction as the base model.
    input_hold : bool
        True: the torque is held over each period (a device at its loop rate); False: the
        recorded torque is a sample of a faster loop's command, integrated by trapezoids.
    v_stick : float or None
        Arm windows with a smoothed |φ̇| below this anywhere are left out [rad/s]; None:
        :func:`stick_threshold` of the data.
    """
    for name in ('phi', 'theta', 'torque'):
        run[name]  # noqa: B018 -- raises DataError naming the missing column
    t = run.t
    duration = float(t[-1] - t[0])
    need = 2 * max(arm_half_width_s, pendulum_half_width_s) * 10
    if duration < need:
        raise DataError(f'{run.source}: run of {duration:.3g} s is too short for the weak form '
                        f'(at least {need:.3g} s)')
    phi, theta, u = run['phi'], run['theta'], run['torque']
    dt = float(np.median(np.diff(t)))
    q = max(angle_quantum(phi), angle_quantum(theta))
    if v_stick is None:
        v_stick = stick_threshold(q, dt, smooth_s)
    p_phi, p_theta, dL_dtheta, signals = momentum_balance(run, plant, smooth_s=smooth_s)
    phi_dot_s = signals['vel']
    known = {'quantum_rad': q, 'v_stick': v_stick, 'sample_time_s': dt}
    shift = 0.5 * dt if input_hold else 0.0

    # arm row
    centres, psi, psi_in, dpsi = test_functions(t, arm_half_width_s, input_shift_s=shift)
    y_arm = psi_in @ u + dpsi @ p_phi
    if friction is None:
        base = np.asarray(psi @ _level_columns(signals))
        names = ('F_c_pos', 'F_c_neg', 'F_v_pos', 'F_v_neg')
    else:
        # the model's friction, also the shape the friction-scaling effects multiply
        signals['friction_shape'] = steady_friction(phi_dot_s, friction, friction_model)
        y_arm = y_arm - psi @ signals['friction_shape']
        base, names = np.zeros((len(centres), 0)), ()
        known.update({f'{n}_{side}': getattr(friction, f'{n}_{side}')
                      for n in ('F_c', 'F_s', 'F_v') for side in ('pos', 'neg')})
    slow = (np.abs(phi_dot_s) < v_stick).astype(float)
    sliding = np.asarray((psi != 0).astype(float) @ slow) == 0
    arm = WeakSegment(run.source, 'furuta_arm', centres, np.asarray(y_arm), base, names, signals,
                      'Nm', dict(known), psi, psi_in,
                      command_innovation(u, psi_in, dt, arm_half_width_s)).take(sliding)

    # pendulum row: no base model (a frictionless joint); its friction is a candidate
    centres, psi_p, psi_p_in, dpsi_p = test_functions(t, pendulum_half_width_s,
                                                      input_shift_s=shift)
    y_pend = dpsi_p @ p_theta + psi_p @ dL_dtheta
    if 'pendulum_friction' in run.columns:  # a joint friction M_FP known per sample [Nm]
        y_pend = y_pend - psi_p @ run['pendulum_friction']
    pend = WeakSegment(run.source, 'furuta_pendulum', centres, np.asarray(y_pend),
                       np.zeros((len(centres), 0)), (), signals, 'Nm', dict(known), psi_p, psi_p_in)
    for seg, what in ((arm, 'arm windows in which the arm slides'), (pend, 'pendulum windows')):
        if len(seg) < MIN_WINDOWS:
            raise DataError(f'{run.source}: only {len(seg)} {what} (at least {MIN_WINDOWS}): the run '
                            f'is too short or too still to fit (|φ̇| >= {v_stick:.3g} rad/s needed '
                            f'for {2 * arm_half_width_s:.3g} s at a time)')
    return arm, pend


def command_innovation(u: np.ndarray, psi_input: sparse.csr_matrix, dt: float,
                       half_width_s: float) -> np.ndarray:
    """Per window, the part of ∫ψ u dt that the command's own past cannot predict [Nm].

    In closed loop u carries back the sensors' noise that is also in the arm row's momenta,
    and a command recorded as a sample of a faster loop differs from the torque applied between
    samples by noise that the row's target holds too: a gain fitted by least squares takes
    that noise for a gain (0.3-4 % on clean 4096-count runs, 13-14 % on 2048-count runs at
    500 Hz) and a dead band's width grows with it. The command's past beyond the window,
    ∫ψ u(t − 2h − offset) dt for :data:`INSTRUMENT_LAG_OFFSETS_S` (held at its first value
    before the run), shares none of the window's noise and most of the command's slow part;
    the innovation is what of ∫ψ u those (and a constant) leave by least squares. It is the
    nuisance column of residual.fit_model.
    """
    direct = np.asarray(psi_input @ u)
    past = [np.ones_like(direct)]
    for offset in INSTRUMENT_LAG_OFFSETS_S:
        lag = int(round((2 * half_width_s + offset) / dt))
        if 0 < lag < len(u):
            past.append(np.asarray(psi_input @ np.concatenate([np.full(lag, u[0]), u[:-lag]])))
    Z = np.column_stack(past)
    return direct - Z @ np.linalg.lstsq(Z, direct, rcond=None)[0]


def prepared_run(run: Run) -> Run:
    """A run as the Furuta rows take it: its start cut, its voltage turned into motor torque.

    ``skip_s`` in the meta leaves out the first seconds (a start transient). A run with a
    ``voltage`` column and no ``torque`` is a voltage-driven motor: with R_m [Ω], k_t [Nm/A] and
    k_m [V s/rad] in the meta, ``M_M = k_t (V − k_m φ̇) / R_m`` (armature inductance neglected;
    φ̇ by central differences, linear, so it is summed by parts like the momenta).
    """
    skip = float(run.meta.get('skip_s', 0.0))
    if not skip >= 0.0:
        raise DataError(f'{run.source}: skip_s = {skip!r}: must be >= 0')
    if skip:
        run = run.slice(run.t[0] + skip)
    if 'torque' in run.columns or 'voltage' not in run.columns:
        return run
    constants = {}
    for name in ('R_m', 'k_t', 'k_m'):
        value = run.meta.get(name)
        if not isinstance(value, float) or not math.isfinite(value) or value <= 0:
            raise DataError(f'{run.source}: a voltage-driven motor needs {name} > 0 (--set {name}=...), '
                            f'got {value!r}')
        constants[name] = value
    torque = constants['k_t'] * (run['voltage'] - constants['k_m'] * np.gradient(run['phi'], run.t))
    return Run(run.source, run.t, {**run.columns, 'torque': torque / constants['R_m']}, run.meta,
               run.markers)


def input_is_held(run: Run) -> bool:
    """Whether the recorded torque is held over each recorded period (True) or a sample (False).

    A bag from the fast runner written every N-th control period (its scenario says the
    sample time) holds a sample of a faster command; a device or the graph at the recorded rate
    holds each command for its period.
    """
    sample_time = run.meta.get('control_sample_time_s')
    dt = float(np.median(np.diff(run.t)))
    return not (sample_time is not None and float(sample_time) < 0.75 * dt)


# -- the effects, per-sample columns for the two rows ------------------------------------------------
# Sign convention of the arm row: y = M_F + (u − applied) − (torques that drive the arm), so a
# ripple A sin(n φ + ψ) enters as −ripple, a gain error e as −e u, a drag c φ̇|φ̇| as +c φ̇|φ̇|.

def _shape(seg: WeakSegment) -> np.ndarray:
    """The base friction's steady-state shape per sample [Nm] (sgn φ̇ where none was fitted)."""
    return seg.signals.get('friction_shape', np.sign(seg.signals['vel']))


def _weak_lag(seg: WeakSegment, tau: float) -> tuple[tuple[str, ...], np.ndarray]:
    u = seg.signals['u']
    return ('lag',), (u - rs.first_order_lag(u, seg.known['sample_time_s'], tau))[:, None]


def _weak_delay(seg: WeakSegment, d: float) -> tuple[tuple[str, ...], np.ndarray]:
    u = seg.signals['u']
    return ('delay',), (u - rs.delayed(u, int(d)))[:, None]


def _weak_harmonic(seg: WeakSegment, n: float, weight: np.ndarray | None,
                   names: tuple[str, str]) -> tuple[tuple[str, ...], np.ndarray]:
    phi = seg.signals['phi']
    cols = np.column_stack([np.cos(n * phi), np.sin(n * phi)])
    return names, cols if weight is None else cols * weight[:, None]


def bump(phi: np.ndarray, centre: float, width: float) -> np.ndarray:
    """The plant's friction spot shape (kernels.raised_cosine_bump), vectorised."""
    d = np.asarray(phi) - centre
    return np.where(np.abs(d) < 0.5 * width, 0.5 * (1 + np.cos(2 * math.pi * d / width)), 0.0)


def _bump_grid(segs: list) -> list[tuple[float, float]]:
    """(centre, width) pairs over the visited arm angles: widths 0.1 rad to half the range."""
    key = 'phi' if segs[0].kind in ROW_KINDS else 'pos'
    lo = min(float(np.percentile(s.signals[key], 1)) for s in segs)
    hi = max(float(np.percentile(s.signals[key], 99)) for s in segs)
    span = hi - lo
    out = []
    for w in np.geomspace(0.1, max(0.5 * span, 0.11), 5):
        out += [(float(c), float(w)) for c in np.arange(lo, hi + 1e-9, w / 4)]
    return out


def _level_columns(signals: dict) -> np.ndarray:
    """Coulomb and viscous friction per direction, per sample (ΔF_c− counts as a magnitude)."""
    v, vc = signals['vel'], signals['vel_c']
    pos, neg = (v > 0).astype(float), (v < 0).astype(float)
    return np.column_stack([pos, -neg, vc * pos, vc * neg])


def _scaled_levels(c: np.ndarray, p: None, m: dict) -> dict:
    """friction_level's factor and what it moves each of the model's levels by [Nm, Nm s/rad]."""
    s = float(c[0])
    return {'level_factor': 1.0 + s, **{f'd{n}_{side}': s * m.get(f'{n}_{side}', math.nan)
                                        for n in ('F_c', 'F_s', 'F_v') for side in ('pos', 'neg')}}


def _harmonic_grid(classic):
    """A harmonic family's grid, on the Furuta rows only the harmonics the runs resolve."""
    return lambda segs: resolvable_harmonics(segs, classic(segs)) if segs[0].kind in ROW_KINDS \
        else classic(segs)


def _by_row(classic, weak_rows):
    """A physical-parameter map that uses ``weak_rows`` on the Furuta rows, ``classic`` elsewhere."""
    return lambda c, p, m: weak_rows(c, p, m) if m.get('row') in ROW_KINDS else classic(c, p, m)


def _register_weak_forms() -> None:
    """Give the registry's families their weak (Furuta-row) forms, and add drag and the bump.

    The two new families (and friction_level) are candidates on the Furuta rows only: the
    inverse models of the other kinds keep the library they were tested with.
    """
    weak = {
        'constant_offset': dict(weak=lambda s, p: (('offset',), np.ones((len(s.signals['t']), 1)))),
        'position_spring': dict(weak=lambda s, p: (('k', 'k_phi0'), np.column_stack(
            [s.signals['phi'], np.ones(len(s.signals['t']))]))),
        'torque_ripple': dict(weak=lambda s, p: _weak_harmonic(s, p, None, ('ripple_cos', 'ripple_sin')),
                              grid=_harmonic_grid(rs.REGISTRY['torque_ripple'].grid)),
        'position_friction': dict(weak=lambda s, p: _weak_harmonic(
            s, p, _shape(s), ('posfric_cos', 'posfric_sin')),
            grid=_harmonic_grid(rs.REGISTRY['position_friction'].grid)),
        'friction_drift': dict(weak=lambda s, p: (('drift',), (s.signals['t'] * _shape(s))[:, None])),
        'motor_gain_error': dict(weak=lambda s, p: (('gain',), s.signals['u'][:, None]),
                                 input_based=True, through_command=True,
                                 rivals=('drive_dead_band',)),
        # the drive's output is the lagged (delayed) command itself: coefficient 1, or a lag
        # and its coefficient trade off (u − lag_τ u ≈ τ u̇ for a slow u) and neither is found;
        # a map of the command, its column carries the command's noise as a gain's does
        'input_lag': dict(weak=_weak_lag, input_based=True, refine=True, unit_coefficient=True,
                          through_command=True),
        'input_delay': dict(weak=_weak_delay, input_based=True, unit_coefficient=True,
                            through_command=True),
        'pendulum_joint_friction': dict(
            weak=lambda s, p: (('pend_viscous', 'pend_coulomb'), np.column_stack(
                [s.signals['theta_dot_c'], np.sign(s.signals['theta_dot'])])),
            weak_rows=('furuta_pendulum',)),
    }
    # on the Furuta rows the friction-scaling columns carry the model's friction itself, so
    # their coefficients are the relative sizes directly
    scaled = {'position_friction': lambda c, p, m: {
                  'friction_harmonic': rs.amplitude_phase(c)[0],
                  'friction_phase_rad': rs.amplitude_phase(c)[1],
                  'friction_per_rev': p},
              'friction_drift': lambda c, p, m: {'drift_per_s': float(c[0])},
              'input_lag': lambda c, p, m: {'lag_s': p},
              'input_delay': lambda c, p, m: {'delay_samples': p,
                                              'delay_s': p * m.get('sample_time_s', math.nan)}}
    for name, fields in weak.items():
        if name in scaled:
            fields['physical'] = _by_row(rs.REGISTRY[name].physical, scaled[name])
        rs.register(dataclasses.replace(rs.REGISTRY[name], **fields))
    old_pend = rs.REGISTRY['pendulum_joint_friction'].physical
    rs.register(dataclasses.replace(
        rs.REGISTRY['pendulum_joint_friction'],
        physical=lambda c, p, m: ({'viscous_nm_s_per_rad': float(c[0]), 'coulomb_nm': float(c[1])}
                                  if m.get('row') == 'furuta_pendulum' else old_pend(c, p, m))))
    # a friction spot over a span of φ: friction × (1 + a b(φ; c, w))
    rs.register(rs.Effect(
        'friction_bump', 'a local friction spot: friction × (1 + a b(φ)) over c ± w/2, b a raised '
        'cosine',
        lambda s, p: (('bump',), (np.sign(s.signals['vel']) * bump(s.signals['pos'], *p))[:, None]),
        applies=lambda k: False, grid=_bump_grid, refine=True,
        weak=lambda s, p: (('bump',), (_shape(s) * bump(s.signals['phi'], *p))[:, None]),
        physical=lambda c, p, m: {'bump_amplitude': float(c[0]) / (
            1.0 if m.get('row') in ROW_KINDS else rs.coulomb_level(m)),
            'bump_centre_rad': p[0], 'bump_width_rad': p[1]}))
    # the model's friction levels are off by one factor (wear, temperature, a lubricant: Coulomb,
    # stiction and viscous move together), one parameter where few windows slide; or per
    # direction and kind, four
    rs.register(rs.Effect(
        'friction_level', "the model's friction levels (1 + s) times theirs: s F(φ̇)",
        lambda s, p: ((), np.zeros((len(s), 0))), applies=lambda k: False,
        weak=lambda s, p: (('scale',), _shape(s)[:, None]), physical=_scaled_levels))
    rs.register(rs.Effect(
        'friction_level_per_direction', "friction levels other than the model's: ΔF_c± sgn φ̇ + ΔF_v± φ̇",
        lambda s, p: ((), np.zeros((len(s), 0))), applies=lambda k: False,
        weak=lambda s, p: (('dF_c_pos', 'dF_c_neg', 'dF_v_pos', 'dF_v_neg'), _level_columns(s.signals)),
        physical=lambda c, p, m: {'dF_c_pos': float(c[0]), 'dF_c_neg': float(c[1]),
                                  'dF_v_pos': float(c[2]), 'dF_v_neg': float(c[3])}))
    # viscous friction beyond the model's, one coefficient for both directions: what the back-EMF
    # of a voltage-driven motor adds, or a viscous level the model has wrong (friction_level
    # fits it too, with four parameters where one does)
    rs.register(rs.Effect(
        'viscous_friction', "viscous friction beyond the model's (or a motor's back-EMF), b φ̇",
        lambda s, p: ((), np.zeros((len(s), 0))), applies=lambda k: False,
        weak=lambda s, p: (('viscous',), s.signals['vel_c'][:, None]),
        physical=lambda c, p, m: {'viscous_nm_s_per_rad': float(c[0])}))
    rs.register(rs.Effect(
        'quadratic_drag', 'aerodynamic drag of the arm, c φ̇ |φ̇|',
        lambda s, p: (('drag',), (s.signals['vel'] * np.abs(s.signals['vel']))[:, None]),
        applies=lambda k: False,
        weak=lambda s, p: (('drag',), (s.signals['vel'] * np.abs(s.signals['vel']))[:, None]),
        physical=lambda c, p, m: {'drag_nm_s2_per_rad2': float(c[0])}))


_register_weak_forms()
from furuta_bench.analysis import drive_effects  # noqa: E402, F401 -- registers the drive's dead band

# -- the search over both rows, one verdict -----------------------------------------------------------

ROW_NAMES = {'furuta_arm': 'arm', 'furuta_pendulum': 'pendulum'}


def heldout_rms(fit: list[WeakSegment], validation: list[WeakSegment], added: list) -> float:
    """Held-out RMS of a row [Nm] for a model with the effects ``added`` (residual.Added).

    The metric of every candidate, and of an oracle given the true form of an effect.
    """
    theta = rs.fit_model(fit, added)[0]
    X_v, y_v, _ = rs._stack(validation, added)
    return float(np.sqrt(np.mean((y_v - X_v @ theta) ** 2)))


def _set_fitted_friction_shape(fit_arm: list[WeakSegment], segs: list[WeakSegment]) -> dict:
    """Where the friction is refitted: its levels (fit data only) as the per-sample shape.

    With the model's friction held fixed, furuta_segments has set the shape already.
    """
    theta, _ = rs.scaled_least_squares(np.vstack([s.base for s in fit_arm]),
                                    np.concatenate([s.y for s in fit_arm]))
    fc_p, fc_n, fv_p, fv_n = (float(x) for x in theta)
    runs = {id(seg.signals): seg.signals for seg in segs}  # the rows of a run share its signals
    for signals in runs.values():
        v, vc = signals['vel'], signals['vel_c']
        signals['friction_shape'] = np.where(v > 0, fc_p + fv_p * vc, 0.0) + \
            np.where(v < 0, -fc_n + fv_n * vc, 0.0)
    return {'F_c_pos': fc_p, 'F_c_neg': fc_n}


def find_furuta(fit_runs: list[Run], validation_runs: list[Run], *, plant: FurutaParams,
                friction: FrictionParams | None = TABLE_C2_FRICTION, friction_model: str = 'lugre',
                min_gain: float = 0.05, max_effects: int = 4, only: list[str] | None = None,
                v_stick: float | None = None, arm_half_width_s: float = ARM_HALF_WIDTH_S,
                pendulum_half_width_s: float = PENDULUM_HALF_WIDTH_S) -> dict:
    """The residual search on both rows of closed-loop Furuta runs, with one verdict.

    Each row is searched by :func:`furuta_bench.analysis.residual.find_effects` over the effects that
    belong to it (arm: drive, gain, ripple, friction in φ, drift, drag, offset, spring;
    pendulum: the joint's friction), fitted on ``fit_runs`` and scored on ``validation_runs``
    (none: the last fit run, or alternating time blocks of a single run). The report has the
    rows' reports, the effects added over both, ordered by how much each lowered its row's
    held-out error, what structure remains, and one verdict sentence.
    """
    rows, fitted = furuta_rows(fit_runs, validation_runs, plant=plant, friction=friction,
                               friction_model=friction_model, v_stick=v_stick,
                               arm_half_width_s=arm_half_width_s,
                               pendulum_half_width_s=pendulum_half_width_s)
    reports = {}
    for kind, (fit, val) in rows.items():
        refused: list[dict] = []
        names = list(only or rs.REGISTRY)
        while True:  # search again without what was refused: it belongs to another family
            rep = rs.find_effects(fit, val, min_gain=min_gain, max_effects=max_effects, only=names,
                                  settle=settle_rivals)
            model = [*rep['added'], *(n['held'] for n in rep['not_told_apart'])]
            new = [{'effect': e['effect'], 'reason': why} for e in rep['added']
                   if (why := refusal(e, fit, model, friction or TABLE_C2_FRICTION))]
            if not new:
                break
            refused += new
            names = [n for n in names if n not in {r['effect'] for r in new}]
        rep['refused'] = refused
        rep['structure'] = remaining_structure(val, rep['residual_after'])
        rep['segments'] = val  # the held-out windows, for the plots (not in the JSON)
        reports[ROW_NAMES[kind]] = rep
    added = sorted(({**e, 'row': row, 'reduction': rep['error_reduction']}
                    for row, rep in reports.items() for e in rep['added']),
                   key=lambda e: -e['reduction'])
    return {'kind': 'furuta', 'unit': 'Nm', 'rows': reports, 'added': added,
            'base_friction': fitted, 'verdict': furuta_verdict(reports)}


def furuta_rows(fit_runs: list[Run], validation_runs: list[Run], *, plant: FurutaParams,
                friction: FrictionParams | None = TABLE_C2_FRICTION, friction_model: str = 'lugre',
                v_stick: float | None = None, arm_half_width_s: float = ARM_HALF_WIDTH_S,
                pendulum_half_width_s: float = PENDULUM_HALF_WIDTH_S) -> tuple[dict, dict]:
    """Fit and held-out segments per row ({kind: (fit, validation)}), and the friction fitted."""
    if not fit_runs:
        raise DataError('no run to fit')
    rows: dict = {k: ([], []) for k in ROW_KINDS}
    for runs, side in ((fit_runs, 0), (validation_runs, 1)):
        for run in runs:
            arm, pend = furuta_segments(run, plant, friction=friction, friction_model=friction_model,
                                        input_hold=input_is_held(run),
                                        v_stick=v_stick, arm_half_width_s=arm_half_width_s,
                                        pendulum_half_width_s=pendulum_half_width_s)
            rows['furuta_arm'][side].append(arm)
            rows['furuta_pendulum'][side].append(pend)
    for fit, val in rows.values():
        if not val and len(fit) > 1:
            val.append(fit.pop())
        elif not val:
            a, b = rs.split_blocks(fit[0])
            fit[:], val[:] = [a], [b]
    fitted = {} if friction is not None else _set_fitted_friction_shape(
        rows['furuta_arm'][0], [seg for pair in rows.values() for side in pair for seg in side])
    return rows, fitted


def furuta_verdict(reports: dict) -> str:
    """One sentence over both rows: what was added, by how much, and what structure remains."""
    parts = []
    for row, rep in reports.items():
        if rep['added']:
            parts.append(f'{" + ".join(e["effect"] for e in rep["added"])} in the {row} row '
                         f'(held-out error −{100 * rep["error_reduction"]:.0f} %)')
    undecided = [f'{" or ".join(n["effects"])} in the {row} row (not told apart: neither added)'
                 for row, rep in reports.items() for n in rep.get('not_told_apart', [])]
    head = ('added ' + '; '.join(parts)) if parts else \
        'nothing worth adding: the plant model explains the held-out data as well as any candidate'
    if undecided:
        head = ('added ' + '; '.join(parts) + '; ' if parts else '') + \
            'structure that two effects explain alike: ' + '; '.join(undecided)
    left = [f'the {row} row against {s["against"]}' + (
        f' (R² {s["r2"]:.2f})' if 'r2' in s else f' (a peak at {s["peak_hz"]:.3g} Hz)')
        for row, rep in reports.items() for s in rep['structure'] if s['flagged']]
    blind = [f"the {row} row's {len(rep['residual_after'])} (an R² up to {limit:.2f} is noise)"
             for row, rep in reports.items() if (limit := blind_to_structure(rep['structure'])) is not None]
    tail = ''.join(f'; {what}: ' + ', '.join(rows) for what, rows in (
        ('structure remains that no effect in the library explains', left),
        ('too few held-out windows to tell structure from noise', blind)) if rows)
    return head + (tail or ('' if undecided else '; no structure left above the noise'))


#: the mechanical values a plant file must give (the rest default to Table C.2)
PLANT_REQUIRED = ('R', 'L', 'L2', 'm', 'm2', 'J')


def load_plant(path: str) -> FurutaParams:
    """The ``plant:`` section of a plant_sim parameters YAML, every mechanical value present.

    Refused with the file and the field named: no such file, no ``plant:`` section, a value
    missing or empty, one that is not physical (FurutaParams' own checks: > 0, finite).
    """
    try:
        doc = yaml.safe_load(pathlib.Path(path).read_text())
    except OSError as exc:
        raise DataError(f'--plant {path}: cannot read: {exc.strerror}') from exc
    except yaml.YAMLError as exc:
        raise DataError(f'--plant {path}: not valid YAML: {exc}') from exc
    section = doc.get('plant') if isinstance(doc, dict) else None
    if not isinstance(section, dict):
        raise DataError(f'--plant {path}: no plant: section (plant_sim parameters YAML)')
    for name in PLANT_REQUIRED:
        if section.get(name) is None:
            raise DataError(f'--plant {path}: plant.{name} is missing (needed: {", ".join(PLANT_REQUIRED)})')
    try:
        return FurutaParams.from_mapping(section)
    except (PlantParameterError, TypeError, ValueError) as exc:
        raise DataError(f'--plant {path}: plant.{exc}') from exc
