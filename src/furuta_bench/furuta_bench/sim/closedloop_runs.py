"""Closed-loop runs of the whole pendulum as a digital rig records them, for the residual search.

The setup of ``examples/scenario_closed_loop_sensors.yaml``: Table C.2 plant, LQ at 10 kHz, the
pendulum balanced, both angles from 4096-count encoders, device velocities (first difference
and a 50 Hz low-pass), the applied torque reported as commanded, a 4 mNm PRBS dither; recorded
at 1 kHz. A pair is a 60 s chirp run (eq. 3.18, restarting every 20 s) to fit on and a separate
20 s step run to validate on, with the same undeclared plant effects in both.
"""

from __future__ import annotations

import math
import pathlib

import numpy as np

from furuta_bench.analysis.dataio import Run, load_bag
from furuta_bench.sim.scenario import Scenario

ENCODER_4096 = 2 * math.pi / 4096


def closed_loop_scenario(*, effects: dict | None = None, cycle: str = 'chirp',
                         duration_s: float = 60.0, seed: int = 0, quantization: float = ENCODER_4096,
                         estimator: str = 'none') -> Scenario:
    """The scenario of the module docstring with plant ``effects`` (PlantEffects fields) set."""
    base = Scenario(
        name='closed_loop_sensors', duration=duration_s, seed=seed,
        initial_state=(0.0, 0.0, 0.1, 0.0)).with_changes(**{
            'sensor.quantization': quantization, 'sensor.velocity': 'difference',
            'sensor.analog_filter_hz': 50.0, 'sensor.applied_torque': 'commanded',
            'controller.dither_amplitude': 0.004, 'controller.dither_period': 0.01,
            'cycle.kind': cycle, 'cycle.duration': duration_s,
            'cycle.reference.chirp_restart': 20.0, 'estimator.model': estimator})
    changes = {f'effects.{k}': v for k, v in (effects or {}).items()}
    return base.with_changes(**changes) if changes else base


def tape_run(tape, *, decimate: int = 10, source: str = 'tape') -> Run:
    """The Run that :func:`furuta_bench.analysis.dataio.load_bag` reads from this tape's bag, without the bag.

    Every ``decimate``-th sample of the measured state, and of the torque the bag reports as
    applied (the command where the scenario's sensor says ``applied_torque: commanded``).
    """
    s = tape.scenario
    idx = np.arange(0, len(tape.t), decimate)
    torque = tape.arm_torque if s.sensor.applied_torque == 'commanded' else tape.applied_torque
    x = tape.measured_state[idx]
    return Run(source, tape.t[idx] - tape.t[0],
               {'phi': x[:, 0], 'phi_dot': x[:, 1], 'theta': x[:, 2], 'theta_dot': x[:, 3],
                'torque': torque[idx]},
               {'control_sample_time_s': s.sample_time})


def pair_scenarios(effects: dict | None = None, *, seed: int = 0,
                   quantization: float = ENCODER_4096) -> tuple[Scenario, Scenario]:
    """The fit (60 s chirp) and validation (20 s step, next seed) scenarios of a pair."""
    return (closed_loop_scenario(effects=effects, seed=seed, quantization=quantization),
            closed_loop_scenario(effects=effects, cycle='step', duration_s=20.0, seed=seed + 1,
                                 quantization=quantization))


def simulated_pair(effects: dict | None = None, *, seed: int = 0,
                   quantization: float = ENCODER_4096) -> tuple[Run, Run]:
    """The fit and validation runs of the module docstring, in memory (no bags)."""
    from furuta_bench.sim.lockstep import simulate
    fit, val = (tape_run(simulate(scenario=sc), source=name) for sc, name in
                zip(pair_scenarios(effects, seed=seed, quantization=quantization),
                    ('fit', 'validation'), strict=True))
    return fit, val


def record(scenario: Scenario, bag: str | pathlib.Path, *, decimate: int = 10) -> Run:
    """Simulate on the fast runner, write the bag at 1/decimate of the rate, read it back."""
    from furuta_bench.bags.bagio import write_tape
    from furuta_bench.sim.lockstep import simulate
    write_tape(simulate(scenario=scenario), bag, decimate=decimate)
    return load_bag(bag)


def fit_and_validation(out_dir: str | pathlib.Path, effects: dict | None = None, *,
                       seed: int = 0, quantization: float = ENCODER_4096) -> tuple[Run, Run]:
    """The pair of the module docstring as bags under ``out_dir`` (fit/, validation/)."""
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fit, val = (record(sc, out / name) for sc, name in
                zip(pair_scenarios(effects, seed=seed, quantization=quantization),
                    ('fit', 'validation'), strict=True))
    return fit, val
