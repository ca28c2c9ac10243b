"""Runs that show lugre_adaptive against fixed compensation (the thesis's outlook, section 7.2).

The plant's friction is Table C.2 with its forces scaled (section 6.1.1's ±30 %), optionally
drifting or stepping during the run (PlantEffects.friction_drift_rate, friction_step_*); the
estimators start from the nominal Table C.2 set. Scores are Q11 (eq. 3.20) over a time span
of the run, on the measured state. Used by tests and ``benchmarks/bench_adaptive.py``.
"""

from __future__ import annotations

import numpy as np

from furuta_bench.sim.closedloop_runs import ENCODER_4096
from furuta_bench.sim.lockstep import Tape
from furuta_bench.sim.scenario import Scenario
from furuta_controller.metrics import error_matrix
from furuta_friction.params import FrictionParams

#: angle noise of the noisy runs [rad]
ANGLE_NOISE_RAD = 1e-4

#: the schemes the comparison table holds, in its column order
SCHEMES = ('none', 'lugre_freidovich', 'lugre_observer_shiriaev', 'lugre_observer_freidovich',
           'lugre_adaptive')


def adaptive_scenario(*, cycle: str, plant_factor: float, model: str, duration_s: float,
                      estimator_params: FrictionParams | None = None, drift_per_s: float = 0.0,
                      noisy: bool = False, seed: int = 0) -> Scenario:
    """The thesis's chapter-5 loop, reference ``cycle`` from t = 0, over ``duration_s``.

    The plant's forces are ``plant_factor`` × Table C.2 (scaling the whole friction by
    (1 + drift t) on top); the estimator ``model`` gets ``estimator_params`` (Table C.2).
    ``noisy``: angle noise 1e-4 rad, 2π/4096 encoders, velocities by first differences (what a
    digital board does), the controller on the high-gain observer's estimate.
    """
    changes = {
        'duration': duration_s, 'seed': seed, 'cycle.kind': cycle, 'cycle.duration': duration_s,
        'plant_friction': FrictionParams().scaled_forces(plant_factor),
        'effects.friction_drift_rate': drift_per_s,
        'estimator.model': model, 'estimator.params': estimator_params or FrictionParams(),
    }
    if noisy:
        changes.update({'sensor.quantization': ENCODER_4096, 'sensor.velocity': 'difference',
                        'sensor.noise_std': (ANGLE_NOISE_RAD, 0.0, ANGLE_NOISE_RAD, 0.0),
                        'controller.feedback': 'observer'})
    return Scenario().with_changes(**changes)


def q11_between(tape: Tape, start_s: float, end_s: float) -> float:
    """Q11 of eq. 3.20 (mean squared arm error [rad²]) over [start_s, end_s) of the run."""
    T = tape.scenario.sample_time
    window = slice(int(round(start_s / T)), int(round(end_s / T)))
    return float(error_matrix(tape.measured_state[window], tape.reference[window])[0, 0])


def gap_recovered(q_nominal: float, q_scheme: float, q_true: float) -> float:
    """Share of the Q11 gap between fixed-nominal and true-parameter LuGre a scheme closes [-]."""
    return (q_nominal - q_scheme) / (q_nominal - q_true)


def force_ratios(tape: Tape) -> np.ndarray:
    """The estimator's (F_c+, F_c-, F_s+, F_s-) over nominal at every sample (n, 4) [-]."""
    nominal = np.asarray(tape.scenario.estimator.params.vector[:4])
    return tape.estimator_forces / nominal
