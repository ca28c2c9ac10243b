"""In-process lockstep runner: the whole loop at the control rate (10 kHz by default).

Per control period T, in this order (the node graph's order too):

1. sensor model: true state -> measured state (noise, quantisation, velocity source: exact,
   analog filter, or the device's first difference of the angles and low-pass; the structural
   mode on θ);
2. observer: the high-gain estimate at t_k, restarted at the measured angles (velocities zero)
   when they are more than ``JUMP_RAD`` off it or it is not finite, as the observer node does;
3. controller state: per state measured or observed (appendix B.2.3); LQ torque (or swing-up),
   designed for the scenario's design plant (``controller_plant``, else the plant itself);
4. friction estimator: F_F at t_k, state advanced;
5. torque = controller + F_F + PRBS dither, low-pass (250 Hz), drive correction (gain, lag),
   clamp to ±u_max/k_u: the arm_torque command;
6. observer update with this sample's angles and the controller torque without compensation;
7. actuator (delay, lag, gain error, dead band) -> applied torque, held over the period (ZOH);
8. plant integrated to t_{k+1} (kernels.plant_advance: integrating-factor RK4).

Two backends step the same kernels: ``'compiled'`` runs the loop itself under numba; ``'python'``
steps the core objects the nodes use (FurutaPlant, HighGainObserver, the estimator classes,
LQDesign, FirstOrderLowPass, SwingUpController). They are tested equal; ``'auto'`` is
``'compiled'``. During a swing-up the closed-loop observers (5.2, 5.3) get no tracking error:
there is no reference to track until the catch, so they run as open-loop LuGre until then.
"""

from __future__ import annotations

import collections
import dataclasses
import math

import numpy as np

from furuta_bench.sim.scenario import Scenario
from furuta_controller import kernels as ck
from furuta_controller.filters import DriveCompensation, FirstOrderLowPass, drive_lead
from furuta_controller.kernels import high_gain_observer_advance
from furuta_controller.lq import design_lq
from furuta_controller.metrics import error_matrix
from furuta_controller.observer import JUMP_RAD, HighGainObserver, high_gain_matrix
from furuta_controller.swingup import SwingUpController, SwingUpParams
from furuta_friction import kernels as fk
from furuta_friction._jit import njit
from furuta_friction.estimators import make_estimator, model_code
from furuta_plant_sim import kernels as pk
from furuta_plant_sim.plant import FurutaPlant

#: fewest plant sub-steps per period; more are taken while slipping (kernels.substeps_for)
MIN_SUBSTEPS = 1


@dataclasses.dataclass(frozen=True)
class Tape:
    """Time histories of one run, one row per control period t_k = k T.

    Attributes
    ----------
    t : (n,) [s]
    true_state, measured_state, estimated_state, reference : (n, 4)
        (φ, φ̇, θ, θ̇) [rad, rad/s]: plant, sensors, high-gain observer, reference.
    control_torque : (n,)
        Controller torque without compensation [Nm].
    friction_estimate, friction_z, velocity_used : (n,)
        Estimator output F_F [Nm], its state [Nm] and the velocity it used [rad/s].
    arm_torque : (n,)
        Command: controller + F_F, filtered and clamped [Nm] (/furuta/arm_torque).
    applied_torque : (n,)
        Torque the motor applied over [t_k, t_k+1) [Nm] (/furuta/applied_torque).
    plant_friction : (n,)
        The plant's arm friction at t_k [Nm].
    substeps : (n,)
        Integration sub-steps taken in the period.
    estimator_forces : (n, 4)
        The estimator's (F_c+, F_c-, F_s+, F_s-) after the period's step [Nm]: its parameters',
        adapted by lugre_adaptive.
    observer_restarts : int
        Periods at which the observer restarted at the measured angles (step 2).
    scenario : Scenario
        What was run.
    """

    t: np.ndarray
    true_state: np.ndarray
    measured_state: np.ndarray
    estimated_state: np.ndarray
    reference: np.ndarray
    control_torque: np.ndarray
    friction_estimate: np.ndarray
    friction_z: np.ndarray
    velocity_used: np.ndarray
    arm_torque: np.ndarray
    applied_torque: np.ndarray
    plant_friction: np.ndarray
    substeps: np.ndarray
    estimator_forces: np.ndarray
    observer_restarts: int
    scenario: Scenario

    def error_matrix(self) -> np.ndarray:
        """Q of eq. 3.20 over the cycle window, on the measured state (as the thesis scores)."""
        w = self.window()
        return error_matrix(self.measured_state[w], self.reference[w])

    def window(self) -> slice:
        """Samples of the cycle's evaluation window [start, start + duration)."""
        cycle = self.scenario.cycle
        i0 = int(round(cycle.start / self.scenario.sample_time))
        i1 = int(round((cycle.start + cycle.duration) / self.scenario.sample_time))
        return slice(i0, min(i1, len(self.t)))


def reference_table(scenario: Scenario) -> np.ndarray:
    """Reference state (n, 4) at every sample: zero before the cycle starts."""
    n = scenario.n_samples
    t = np.arange(n) * scenario.sample_time
    ref = np.zeros((n, 4))
    active = t >= scenario.cycle.start - 0.5 * scenario.sample_time
    phi, phi_dot = scenario.cycle.reference.evaluate(t[active] - scenario.cycle.start)
    ref[active, 0] = phi
    ref[active, 1] = phi_dot
    return ref


def noise_table(scenario: Scenario) -> np.ndarray:
    """Measurement noise (n, 4), reproducible from the scenario's seed."""
    rng = np.random.default_rng(scenario.seed)
    return rng.standard_normal((scenario.n_samples, 4)) * np.asarray(scenario.sensor.noise_std)


def dither_table(scenario: Scenario) -> np.ndarray:
    """PRBS dither added to the command (n,) [Nm]: ±amplitude held for each clock period.

    Each level is drawn independently (a random binary sequence: flat spectrum up to about
    1/(2 period)), reproducible from the scenario's seed and independent of the sensor noise.
    """
    c = scenario.controller
    n = scenario.n_samples
    if c.dither_amplitude == 0.0:
        return np.zeros(n)
    hold = max(int(round(c.dither_period / scenario.sample_time)), 1)
    rng = np.random.default_rng([scenario.seed, 0x5052_4253])  # 'PRBS': its own stream
    levels = np.where(rng.random(n // hold + 1) < 0.5, -1.0, 1.0) * c.dither_amplitude
    return np.repeat(levels, hold)[:n]


def _lag_cutoff_hz(s: Scenario) -> float:
    """Corner frequency of the actuator lag, 1/(2π τ) [Hz]; 0 (no lag) when τ = 0."""
    lag = s.effects.actuator_lag
    return 1.0 / (2.0 * math.pi * lag) if lag > 0 else 0.0


def _loop_design(s: Scenario) -> tuple:
    """LQ design (for the design plant), observer gain and initial estimate: both backends."""
    lq = design_lq(s.design_plant, kind=s.controller.kind, Q=np.diag(s.controller.Q_diag),
                   R=s.controller.R, sample_time=s.sample_time)
    obs = s.observer
    H = high_gain_matrix(obs.roots_arm, obs.roots_pendulum, obs.eps_arm, obs.eps_pendulum)
    x_hat0 = np.asarray(s.initial_state) + np.asarray(obs.initial_error)
    return lq, H, x_hat0


@njit
def _run_compiled(n: int, T: float, y: np.ndarray, dv: np.ndarray, dv_model: np.ndarray,
                  fv_plant: np.ndarray,
                  ev: np.ndarray, min_substeps: int, quantization: float, noise: np.ndarray,
                  analog: bool, analog_alpha: float, H: np.ndarray, x_hat: np.ndarray,
                  K: np.ndarray, observed: np.ndarray, filter_alpha: float, torque_limit: float,
                  est_code: int, fv_est: np.ndarray, est_uses_measured: bool, delay: int,
                  lag_alpha: float, gain: float, xref: np.ndarray, dither: np.ndarray,
                  difference: bool, drive: np.ndarray, swing: bool, sp: np.ndarray,
                  jump_rad: float, dead_whole: int, dead_frac: float, dead_band: float,
                  out: np.ndarray, out_state: np.ndarray) -> int:
    """The loop of the module docstring, compiled. ``out`` (n, 12), ``out_state`` (n, 4, 4).

    Returns the observer's restarts (HighGainObserver.restart_on_jump's rule, ``jump_rad``).
    The plant runs on ``dv``; the observer and the swing-up on the design plant's ``dv_model``.

    ``drive`` is the drive correction's (α, N, g) (furuta_controller.filters.drive_lead);
    ``swing`` runs the swing-up of ``sp`` (furuta_controller.swingup.SwingUpParams.vector).
    The drive dead time is ``dead_whole`` periods and ``dead_frac`` [s] (:func:`dead_time_split`):
    over [t_k, t_k + dead_frac) the torque applied ``dead_whole`` + 1 periods ago acts, then the
    one applied ``dead_whole`` ago, as FurutaPlant.advance integrates it.
    """
    work = np.zeros((6, y.shape[0]))
    acting = np.zeros(dead_whole + 2)  # applied torques, newest first
    drive_state = np.zeros(2)
    swing_state = ck.new_swing_state()
    est_state = np.zeros(fk.N_STATE)
    delay_line = np.zeros(delay + 1)
    filt_phi_dot = y[pk.PHI_DOT]
    filt_theta_dot = y[pk.THETA_DOT] + y[pk.Q_DOT]
    u_filtered = 0.0
    lagged = 0.0
    x_meas = np.zeros(4)
    x_ctrl = np.zeros(4)
    restarts = 0
    prev_phi = pk.quantize(y[pk.PHI] + noise[0, 0], quantization)
    prev_theta = pk.quantize(y[pk.THETA] + y[pk.Q] + noise[0, 2], quantization)
    for k in range(n):
        t = k * T
        # 1. sensors
        x_meas[0] = pk.quantize(y[pk.PHI] + noise[k, 0], quantization)
        x_meas[2] = pk.quantize(y[pk.THETA] + y[pk.Q] + noise[k, 2], quantization)
        if difference:  # device velocities: first difference of the angles, then the low-pass
            raw_phi_dot = (x_meas[0] - prev_phi) / T
            raw_theta_dot = (x_meas[2] - prev_theta) / T
            prev_phi = x_meas[0]
            prev_theta = x_meas[2]
        else:
            raw_phi_dot = y[pk.PHI_DOT]
            raw_theta_dot = y[pk.THETA_DOT] + y[pk.Q_DOT]
        filt_phi_dot = analog_alpha * filt_phi_dot + (1.0 - analog_alpha) * raw_phi_dot
        filt_theta_dot = analog_alpha * filt_theta_dot + (1.0 - analog_alpha) * raw_theta_dot
        if difference:
            x_meas[1] = filt_phi_dot
            x_meas[3] = filt_theta_dot
        elif analog:
            x_meas[1] = filt_phi_dot + noise[k, 1]
            x_meas[3] = filt_theta_dot + noise[k, 3]
        else:
            x_meas[1] = y[pk.PHI_DOT] + noise[k, 1]
            x_meas[3] = y[pk.THETA_DOT] + y[pk.Q_DOT] + noise[k, 3]
        # 2.-3. observer estimate (restarted where the angles jumped away: a NaN fails <=) and
        # controller state, LQ
        if not (math.isfinite(x_hat[1]) and math.isfinite(x_hat[3])
                and abs(x_meas[0] - x_hat[0]) <= jump_rad and abs(x_meas[2] - x_hat[2]) <= jump_rad):
            x_hat[0], x_hat[1], x_hat[2], x_hat[3] = x_meas[0], 0.0, x_meas[2], 0.0
            restarts += 1
        for i in range(4):
            x_ctrl[i] = x_hat[i] if observed[i] else x_meas[i]
        u_ctrl = ck.swing_up_step(x_ctrl, xref[k, 0], dv_model, sp, swing_state) if swing else math.nan
        tracking = math.isnan(u_ctrl)
        if tracking:  # LQ, on θ wrapped to upright
            u_ctrl = 0.0
            for i in range(4):
                xi = ck.wrapped(x_ctrl[i]) if (i == 2 and swing) else x_ctrl[i]
                u_ctrl -= K[i] * (xi - xref[k, i])
        # 4. friction estimate (the closed-loop observers' error injection only while tracking)
        v_est = x_meas[1] if est_uses_measured else x_ctrl[1]
        friction = fk.extended_estimate(
            fk.estimator_step(est_code, est_state, v_est, u_ctrl,
                              x_ctrl[0] - xref[k, 0] if tracking else 0.0,
                              x_ctrl[1] - xref[k, 1] if tracking else 0.0,
                              x_meas[0] - x_hat[0], fv_est, T),
            x_ctrl[0], v_est, fv_est)
        for j in range(fk.N_ADAPTED):
            out[k, 8 + j] = (est_state[fk.ADAPT_FORCES + j] if est_code == fk.LUGRE_ADAPTIVE
                             else fv_est[j])
        # 5. command
        u_filtered = filter_alpha * u_filtered + (1.0 - filter_alpha) * (u_ctrl + friction
                                                                         + dither[k])
        command = ck.drive_compensation_step(drive_state, u_filtered, drive[0], drive[1], drive[2],
                                             drive[3])
        command = max(-torque_limit, min(torque_limit, command))
        # record before the states move on
        for i in range(4):
            out_state[k, 0, i] = y[i]
            out_state[k, 1, i] = x_meas[i]
            out_state[k, 2, i] = x_hat[i]
            out_state[k, 3, i] = xref[k, i]
        # 6. observer update
        high_gain_observer_advance(x_hat, x_meas[0], x_meas[2], u_ctrl, H, dv_model, T)
        # 7. actuator
        for i in range(delay, 0, -1):
            delay_line[i] = delay_line[i - 1]
        delay_line[0] = command
        lagged = lag_alpha * lagged + (1.0 - lag_alpha) * delay_line[delay]
        applied = pk.dead_band(gain * lagged, dead_band)
        out[k, 0] = u_ctrl
        out[k, 1] = friction
        out[k, 2] = est_state[fk.Z_NM]
        out[k, 3] = v_est
        out[k, 4] = command
        out[k, 5] = applied
        # 8. plant (returns the sub-steps and the friction at t_k), through the dead time
        for i in range(dead_whole + 1, 0, -1):
            acting[i] = acting[i - 1]
        acting[0] = applied
        if dead_frac > 0.0 and k >= dead_whole:  # the torque of period k - dead_whole starts acting
            steps, out[k, 6] = pk.plant_advance(y, t, dead_frac, min_substeps, acting[dead_whole + 1],
                                                dv, fv_plant, ev, work)
            more, _ = pk.plant_advance(y, t + dead_frac, T - dead_frac, min_substeps,
                                       acting[dead_whole], dv, fv_plant, ev, work)
            out[k, 7] = steps + more
        else:
            out[k, 7], out[k, 6] = pk.plant_advance(y, t, T, min_substeps, acting[dead_whole], dv,
                                                    fv_plant, ev, work)
    return restarts


def dead_time_split(dead_time_s: float, period_s: float) -> tuple[int, float]:
    """A drive dead time as whole periods and the rest [s]; a rest within 1e-9 of a period is none.

    The same tolerance as FurutaPlant.advance, so both backends split a period alike.
    """
    whole = math.floor(dead_time_s / period_s)
    frac = dead_time_s - whole * period_s
    if frac >= period_s * (1.0 - 1e-9):
        return whole + 1, 0.0
    return whole, frac if frac > 1e-9 * period_s else 0.0


def _tape(scenario: Scenario, out: np.ndarray, states: np.ndarray, observer_restarts: int) -> Tape:
    n = scenario.n_samples
    return Tape(t=np.arange(n) * scenario.sample_time, true_state=states[:, 0],
                measured_state=states[:, 1], estimated_state=states[:, 2], reference=states[:, 3],
                control_torque=out[:, 0], friction_estimate=out[:, 1], friction_z=out[:, 2],
                velocity_used=out[:, 3], arm_torque=out[:, 4], applied_torque=out[:, 5],
                plant_friction=out[:, 6], substeps=out[:, 7].astype(int),
                estimator_forces=out[:, 8:12], observer_restarts=observer_restarts, scenario=scenario)


def command_limit(s: Scenario) -> float:
    """The command's clamp [Nm]: the smaller of the controller's and the drive's torque limits."""
    return min(s.plant.torque_limit, s.design_plant.torque_limit)


def _drive_vector(s: Scenario) -> np.ndarray:
    ratio, alpha = drive_lead(s.controller.drive_lag_s, s.sample_time)
    return np.array([alpha, ratio, s.controller.drive_gain, s.controller.drive_dead_band_nm])


def _simulate_compiled(s: Scenario, xref: np.ndarray) -> Tape:
    n, T = s.n_samples, s.sample_time
    y = np.zeros(pk.N_PLANT_STATE)
    y[:4] = s.initial_state
    lq, H, x_hat = _loop_design(s)
    pole = FirstOrderLowPass.pole
    out = np.zeros((n, 12))
    states = np.zeros((n, 4, 4))
    restarts = _run_compiled(n, T, y, np.array(s.plant.dynamics_vector),
                  np.array(s.design_plant.dynamics_vector), np.array(s.plant_friction.vector),
                  s.effects.vector, MIN_SUBSTEPS, s.sensor.quantization, noise_table(s),
                  s.sensor.velocity == 'analog_filter', pole(s.sensor.analog_filter_hz, T), H,
                  x_hat, lq.K, np.array(s.controller.observed_mask, dtype=np.bool_),
                  pole(s.controller.filter_hz, T), command_limit(s),
                  model_code(s.estimator.model), np.array(s.estimator.params.vector),
                  s.estimator.velocity_source == 'measured', int(s.effects.actuator_delay),
                  pole(_lag_cutoff_hz(s), T), 1.0 + s.effects.motor_gain_error,
                  xref, dither_table(s), s.sensor.velocity == 'difference',
                  _drive_vector(s), s.controller.swing_up,
                  SwingUpParams(arm_limit=s.controller.arm_limit).vector(s.design_plant), JUMP_RAD,
                  *dead_time_split(s.effects.drive_dead_time_s, T), s.effects.drive_dead_band_nm,
                  out, states)
    return _tape(s, out, states, restarts)


class LoopCommand:
    """Steps 2-6 of the module docstring over the core objects: a measured state in, a command out.

    The python backend steps it in its loop; :func:`replay_commands` steps it on a recorded run's
    measured states, so a recorded command can be checked against the law that made it.
    """

    def __init__(self, s: Scenario) -> None:
        T = s.sample_time
        lq, H, x_hat0 = _loop_design(s)
        self.controller = (SwingUpController(s.design_plant, lq,
                                             SwingUpParams(arm_limit=s.controller.arm_limit))
                           if s.controller.swing_up else lq)
        self.observer = HighGainObserver(s.design_plant, T, H, x0=x_hat0)
        self.estimator = make_estimator(s.estimator.model, s.estimator.params, T)
        self.command_filter = (FirstOrderLowPass(s.controller.filter_hz, T)
                               if s.controller.filter_hz > 0 else None)
        self.drive = DriveCompensation(s.controller.drive_gain, s.controller.drive_lag_s, T,
                                       s.controller.drive_dead_band_nm)
        self.observed = np.array(s.controller.observed_mask)
        self.limit = command_limit(s)
        self.swing_up = s.controller.swing_up
        self.velocity_measured = s.estimator.velocity_source == 'measured'

    def step(self, x_meas: np.ndarray, xref: np.ndarray,
             dither: float) -> tuple[float, float, float, float, np.ndarray]:
        """(u_ctrl, F_F, velocity used, command [Nm], estimate at t_k); the observer moves on."""
        self.observer.restart_on_jump(x_meas[0], x_meas[2])
        x_hat = np.array(self.observer.estimate)
        x_ctrl = np.where(self.observed, x_hat, x_meas)
        u_ctrl = self.controller.torque(x_ctrl, xref)
        tracking = not self.swing_up or self.controller.balancing
        v_est = x_meas[1] if self.velocity_measured else x_ctrl[1]
        friction = self.estimator.step(v_est, control=u_ctrl,
                                       position_error=x_ctrl[0] - xref[0] if tracking else 0.0,
                                       velocity_error=x_ctrl[1] - xref[1] if tracking else 0.0,
                                       position=x_ctrl[0], innovation=x_meas[0] - x_hat[0])
        u = u_ctrl + friction + dither
        u = self.command_filter.step(u) if self.command_filter else u
        command = max(-self.limit, min(self.limit, self.drive.step(u)))
        self.observer.update(x_meas[0], x_meas[2], u_ctrl)
        return u_ctrl, friction, v_est, command, x_hat


def replay_commands(*, scenario: Scenario, measured: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """The commands [Nm] the scenario's loop gives on recorded measured states, one per period.

    ``measured`` and ``reference`` are (n, 4), one row per control period from the run's start;
    the dither is the scenario's (its seed). For a run the scenario's loop made, this is the
    recorded /furuta/arm_torque.
    """
    loop = LoopCommand(scenario)
    dither = dither_table(dataclasses.replace(scenario, duration=len(measured) * scenario.sample_time))
    return np.array([loop.step(np.asarray(x, dtype=float), r, d)[3]
                     for x, r, d in zip(measured, reference, dither, strict=True)])


def _simulate_python(s: Scenario, xref: np.ndarray) -> Tape:
    """The same loop over the core objects (the reference the compiled loop is tested against)."""
    n, T = s.n_samples, s.sample_time
    plant = FurutaPlant(s.plant, s.plant_friction, s.effects, x0=s.initial_state,
                        min_substeps=MIN_SUBSTEPS)
    loop = LoopCommand(s)
    analog = s.sensor.velocity == 'analog_filter'
    arm_filter = FirstOrderLowPass(s.sensor.analog_filter_hz, T, initial=plant.y[pk.PHI_DOT])
    pend_filter = FirstOrderLowPass(s.sensor.analog_filter_hz, T,
                                    initial=plant.y[pk.THETA_DOT] + plant.y[pk.Q_DOT])
    lag = FirstOrderLowPass(_lag_cutoff_hz(s), T) if s.effects.actuator_lag > 0 else None
    delay_line = collections.deque([0.0] * (s.effects.actuator_delay + 1),
                                   maxlen=s.effects.actuator_delay + 1)
    noise = noise_table(s)
    q = s.sensor.quantization
    out = np.zeros((n, 12))
    states = np.zeros((n, 4, 4))
    dither = dither_table(s)
    difference = s.sensor.velocity == 'difference'
    y = plant.y
    prev = (pk.quantize(y[pk.PHI] + noise[0, 0], q), pk.quantize(y[pk.THETA] + y[pk.Q] + noise[0, 2], q))
    for k in range(n):
        y = plant.y
        angles = (pk.quantize(y[pk.PHI] + noise[k, 0], q),
                  pk.quantize(y[pk.THETA] + y[pk.Q] + noise[k, 2], q))
        if difference:  # device velocities: first difference of the angles, then the low-pass
            v_arm = arm_filter.step((angles[0] - prev[0]) / T)
            v_pend = pend_filter.step((angles[1] - prev[1]) / T)
            prev = angles
            x_meas = np.array([angles[0], v_arm, angles[1], v_pend])
        else:
            v_arm = arm_filter.step(y[pk.PHI_DOT])
            v_pend = pend_filter.step(y[pk.THETA_DOT] + y[pk.Q_DOT])
            x_meas = np.array([
                angles[0], (v_arm if analog else y[pk.PHI_DOT]) + noise[k, 1],
                angles[1], (v_pend if analog else y[pk.THETA_DOT] + y[pk.Q_DOT]) + noise[k, 3]])
        true_state = plant.state
        u_ctrl, friction, v_est, command, x_hat = loop.step(x_meas, xref[k], dither[k])
        states[k] = (true_state, x_meas, x_hat, xref[k])
        delay_line.appendleft(command)
        lagged = lag.step(delay_line[-1]) if lag else delay_line[-1]
        applied = pk.dead_band((1.0 + s.effects.motor_gain_error) * lagged, s.effects.drive_dead_band_nm)
        out[k, :7] = (u_ctrl, friction, loop.estimator.z, v_est, command, applied, plant.arm_friction())
        out[k, 7] = plant.advance(applied, T)
        out[k, 8:12] = loop.estimator.forces
    return _tape(s, out, states, loop.observer.restarts)


def simulate(*, scenario: Scenario, backend: str = 'auto',
             reference: np.ndarray | None = None) -> Tape:
    """Run ``scenario`` in lockstep and return its tape.

    Parameters
    ----------
    scenario : Scenario
        What to run (furuta_bench.sim.scenario; ``Scenario()`` is the thesis's chapter-5 setup).
    backend : {'auto', 'compiled', 'python'}
        See the module docstring.
    reference : (n_samples, 4) array, optional
        The reference (φ, φ̇, θ, θ̇) at every sample, e.g. a recorded run's; default: the
        scenario's cycle (:func:`reference_table`).
    """
    if reference is None:
        xref = reference_table(scenario)
    else:
        xref = np.ascontiguousarray(reference, dtype=float)
        if xref.shape != (scenario.n_samples, 4) or not np.all(np.isfinite(xref)):
            raise ValueError(f'reference: shape {xref.shape}, finite {bool(np.all(np.isfinite(xref)))}; '
                             f'needs ({scenario.n_samples}, 4) finite values, one row a sample')
    if backend == 'auto':
        backend = 'compiled'
    if backend == 'compiled':
        return _simulate_compiled(scenario, xref)
    if backend == 'python':
        return _simulate_python(scenario, xref)
    raise ValueError(f"backend = {backend!r}: must be 'auto', 'compiled' or 'python'")
