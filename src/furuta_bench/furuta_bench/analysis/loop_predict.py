"""A recorded run of the project's own loop, predicted in closed loop on a plant file.

A run of the node graph or of ``furuta sim`` (a bag on the topic contract) is simulated whole by
the lockstep runner from the run's first measured state, with the run's own loop — the LQ or the
energy swing-up with its switch to LQ, the high-gain observer, the friction estimator, the
command filter, the drive correction and the dither, all as its scenario gives them and designed
for the plant they were designed for (``controller_plant``, else the scenario's plant) — on the
plant, plant friction and effects of a plant file, driven by the recorded reference. The score is
the closed-loop prediction score of :func:`furuta_bench.analysis.rig_loop.episode_scores`
(%NRMSE = RMSE / max|measured| × 100 and R², the mean over φ and θ).

The law is checked before it is trusted: replayed on the recorded measured states, the run's
loop must give the recorded commands (:func:`replay_error`); a loop that does not is another
loop than the one that ran, and its prediction says nothing of the plant.

The prediction's sensors have the run's resolution and no noise (the run's noise is not known
again); the reference between recorded states is the latest one recorded (exact for a run
recorded at every period).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from furuta_bench.sim.lockstep import replay_commands, simulate
from furuta_bench.sim.scenario import Scenario

from .dataio import DataError
from .rig_loop import episode_scores

#: a recorded stamp may sit this many control periods off the loop's grid
GRID_TOLERANCE_PERIODS = 0.25


@dataclasses.dataclass(frozen=True)
class LoopRun:
    """One recorded run of the loop, one row per recorded state.

    Attributes
    ----------
    source : str
        Where it was read from.
    t : (m,) array
        Time of each recorded state from the first [s].
    measured, reference : (m, 4) arrays
        /furuta/measured_state and the /furuta/reference in force at it, (φ, φ̇, θ, θ̇).
    arm_torque : (m,) array
        The /furuta/arm_torque command answering each state [Nm] (NaN where none was recorded).
    """

    source: str
    t: np.ndarray
    measured: np.ndarray
    reference: np.ndarray
    arm_torque: np.ndarray


def loop_samples(run: LoopRun, sample_time: float) -> np.ndarray:
    """The control period k of each recorded state, t = k T; refused where one is off the grid."""
    if len(run.t) < 2:
        raise DataError(f'{run.source}: {len(run.t)} recorded states, too few to predict')
    periods = run.t / sample_time
    k = np.round(periods).astype(np.int64)
    off = np.abs(periods - k)
    if off.max() > GRID_TOLERANCE_PERIODS or np.any(np.diff(k) < 1):
        i = int(np.argmax(off)) if off.max() > GRID_TOLERANCE_PERIODS else int(np.argmin(np.diff(k)))
        raise DataError(f'{run.source}: the state at t = {run.t[i]:.9g} s is not on the loop\'s '
                        f'period sample_time = {sample_time!r} s (scenario): a run of another rate')
    return k


def prediction_scenario(loop: Scenario, plant: Scenario, run: LoopRun) -> Scenario:
    """The run's loop on ``plant``'s plant, from the run's first measured state, without noise."""
    k = loop_samples(run, loop.sample_time)
    return dataclasses.replace(
        loop, plant=plant.plant, plant_friction=plant.plant_friction, effects=plant.effects,
        controller_plant=loop.design_plant, initial_state=tuple(float(v) for v in run.measured[0]),
        duration=float(k[-1] + 1) * loop.sample_time,
        sensor=dataclasses.replace(loop.sensor, noise_std=(0.0, 0.0, 0.0, 0.0)))


def loop_reference(run: LoopRun, samples: np.ndarray, n: int) -> np.ndarray:
    """The reference (n, 4) at every control period: the latest recorded at or before it."""
    held = np.clip(np.searchsorted(samples, np.arange(n), side='right') - 1, 0, None)
    return run.reference[held]


def predict_loop_run(*, loop: Scenario, plant: Scenario,
                     run: LoopRun) -> tuple[np.ndarray, dict[str, float]]:
    """Predicted states (m, 4) at the run's recorded states, and the prediction's scores.

    Parameters
    ----------
    loop : Scenario
        The run's loop (what ran: controller, observer, estimator, sensor resolution, seed,
        sample time, the plant it was designed for).
    plant : Scenario
        The plant to predict with: its ``plant``, ``plant_friction`` and ``effects``
        (:func:`furuta_bench.sim.scenario.with_plant_file`).
    run : LoopRun
        The recorded run.
    """
    s = prediction_scenario(loop, plant, run)
    k = loop_samples(run, loop.sample_time)
    tape = simulate(scenario=s, reference=loop_reference(run, k, s.n_samples))
    predicted = tape.true_state[k]
    return predicted, episode_scores(predicted[:, [0, 2]], run.measured[:, [0, 2]])


def replay_error(loop: Scenario, run: LoopRun) -> dict[str, float] | None:
    """How far the loop's commands, replayed on the recorded states, are from the recorded ones.

    None where the run cannot be replayed: not every period recorded (the observer and the
    estimator need each one) or a command missing. Otherwise the largest and the RMS difference
    [Nm] and where the largest is.
    """
    k = loop_samples(run, loop.sample_time)
    if k[0] != 0 or not np.array_equal(k, np.arange(len(k))) or not np.all(np.isfinite(run.arm_torque)):
        return None
    replayed = replay_commands(scenario=loop, measured=run.measured, reference=run.reference)
    diff = np.abs(replayed - run.arm_torque)
    i = int(np.argmax(diff))
    return {'replay_max_abs_nm': float(diff[i]), 'replay_rms_nm': float(np.sqrt(np.mean(diff ** 2))),
            'replay_max_at_s': float(run.t[i])}
