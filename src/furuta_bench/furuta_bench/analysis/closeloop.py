"""The whole loop with data, end to end: an effect nobody declared, found, taken up, scored.

1. the plant carries ``effects`` (furuta_plant_sim.plant.PlantEffects fields) that the loop's
   model does not have; a fit run (three 20 s chirps) and a validation run (a 20 s step) are
   recorded as bags, with the loop as it is (``scheme`` with the model's friction);
2. ``furuta residual``'s search (the Furuta kind, furuta_bench.analysis.weakform) finds what the
   model lacks in those bags;
3. the extended model is written as the nodes' parameters (``extended.yaml``, as
   ``--model-out``; furuta_bench.analysis.compensation): the friction estimator takes the
   friction-like effects, the controller the drive's gain and lag, the rest is not compensated;
4. the zero, step and chirp cycles are run again on the plant carrying the effects, with the
   loop as it was (``before``) and with the extended model loaded (``after``), and on the plant
   without the effects (``clean``: what a perfect compensation could reach); Q11 (eq. 3.20) of
   each is scored from its bag by furuta_bench.analysis.score.

Two runners make the bags: ``fast`` (the lockstep runner at 10 kHz; fit and validation runs with
the closed-loop sensors of furuta_bench.sim.closedloop_runs, the cycles in the thesis's setup,
recorded at 1 kHz) and ``graph`` (the nodes, the bench and the recorder on the lockstep graph at
1 kHz, angles quantised to 2π/4096; furuta_bench.sim.graph_runs). ``furuta closeloop`` runs it.
"""

from __future__ import annotations

import pathlib

import yaml

from furuta_bench.analysis import weakform as wf
from furuta_bench.analysis.compensation import extended_model, loop_parameters, parameters_file_text
from furuta_bench.analysis.dataio import load_bag
from furuta_bench.analysis.score import score_bag
from furuta_bench.sim.closedloop_runs import ENCODER_4096, closed_loop_scenario
from furuta_friction.params import FrictionParams

CYCLES = ('zero', 'step', 'chirp')
RUNNERS = ('fast', 'graph')
LABELS = ('clean', 'before', 'after')


def _fast_runs(out: pathlib.Path, effects: dict, scheme: str, model: FrictionParams,
               seed: int, fit_s: float) -> tuple[pathlib.Path, pathlib.Path]:
    from furuta_bench.bags.bagio import write_tape
    from furuta_bench.sim.lockstep import simulate
    bags = []
    for name, cycle, duration, k in (('fit', 'chirp', fit_s, 0), ('validation', 'step', 20.0, 1)):
        s = closed_loop_scenario(effects=effects, cycle=cycle, duration_s=duration, seed=seed + k,
                                 estimator=scheme).with_changes(**{'estimator.params': model})
        bags.append(write_tape(simulate(scenario=s), out / name, decimate=10))
    return bags[0], bags[1]


def _fast_cycles(out: pathlib.Path, effects: dict, scheme: str, friction: FrictionParams,
                 controller: dict, seed: int, cycle_s: float) -> list[pathlib.Path]:
    from furuta_bench.bags.bagio import write_tape
    from furuta_bench.sim.lockstep import simulate
    from furuta_bench.sim.scenario import Scenario
    bags = []
    for cycle in CYCLES:
        s = Scenario(duration=cycle_s, seed=seed).with_changes(**{
            'cycle.kind': cycle, 'estimator.model': scheme, 'estimator.params': friction,
            **{f'effects.{k}': v for k, v in effects.items()},
            **{f'controller.{k}': v for k, v in controller.items()}})
        bags.append(write_tape(simulate(scenario=s), out / cycle, decimate=10))
    return bags


def _plant_file(path: pathlib.Path, effects: dict) -> pathlib.Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump({'effects': dict(effects)}))
    return path


def close_the_loop(*, effects: dict, out_dir: str | pathlib.Path, runner: str = 'fast',
                   scheme: str = 'lugre_freidovich', model: FrictionParams | None = None,
                   seed: int = 0, fit_chirps: int = 3, cycle_s: float = 20.0,
                   labels: tuple[str, ...] = LABELS, env: dict[str, str] | None = None) -> dict:
    """Steps 1-4 of the module docstring; returns the report, the extended model and Q11.

    The fit run is ``fit_chirps`` chirps of 20 s, the validation run a 20 s step, each cycle
    ``cycle_s`` long. ``q11[cycle][label]`` [rad²] for each of ``labels`` (``clean``,
    ``before``, ``after``); ``bags`` names every bag written under ``out_dir``.
    """
    if runner not in RUNNERS:
        raise ValueError(f'runner = {runner!r}: must be one of {", ".join(RUNNERS)}')
    if not (isinstance(fit_chirps, int) and fit_chirps >= 1):
        raise ValueError(f'fit_chirps = {fit_chirps!r}: must be a whole number >= 1')
    if not cycle_s > 0:
        raise ValueError(f'cycle_s = {cycle_s!r}: must be > 0 s')
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    model = model or FrictionParams()
    base = out / 'model.yaml'  # the loop as it is, as the nodes' parameters
    base.write_text(parameters_file_text(extended_model({'added': []}, {'friction': model},
                                                        estimator_model=scheme)))
    if runner == 'graph':
        from furuta_bench.sim.graph_runs import bench_on_graph
        plant_file = _plant_file(out / 'plant_effects.yaml', effects)
        run = dict(scheme=scheme, quantization_rad=ENCODER_4096, env=env, loop_params_file=base)
        fit = bench_on_graph(out / 'fit', cycles=['chirp'], repeats=fit_chirps, duration_s=20.0,
                             plant_params_file=plant_file, **run)
        val = bench_on_graph(out / 'validation', cycles=['step'], duration_s=20.0,
                             plant_params_file=plant_file, **run)
    else:
        fit, val = _fast_runs(out, effects, scheme, model, seed, 20.0 * fit_chirps)
    report = wf.find_furuta([wf.prepared_run(load_bag(fit))], [wf.prepared_run(load_bag(val))],
                            plant=wf.FurutaParams(), friction=model)
    ext = extended_model(report, {'friction': model}, estimator_model=scheme)
    ext_path = out / 'extended.yaml'
    ext_path.write_text(parameters_file_text(ext))
    friction_after, _, controller_after = loop_parameters(yaml.safe_load(ext_path.read_text()))
    q11: dict[str, dict[str, float]] = {c: {} for c in CYCLES}
    bags = {'fit': str(fit), 'validation': str(val)}
    problems: list[str] = []  # what the scorer reported of the bags (read as far as they go)
    for label in labels:
        plant_effects = {} if label == 'clean' else effects
        if runner == 'graph':
            written = [bench_on_graph(
                out / 'cycles' / label, cycles=list(CYCLES), duration_s=cycle_s, scheme=scheme,
                plant_params_file=_plant_file(out / f'plant_{label}.yaml', plant_effects),
                quantization_rad=ENCODER_4096, env=env,
                loop_params_file=ext_path if label == 'after' else base)]
        else:
            friction, ctrl = (friction_after, controller_after) if label == 'after' else (model, {})
            written = _fast_cycles(out / 'cycles' / label, plant_effects, scheme, friction, ctrl,
                                   seed + 2, cycle_s)
        for bag in written:
            for w in score_bag(bag, problems=problems):
                q11[w.cycle][label] = w.Q11
        missing = [c for c in CYCLES if label not in q11[c]]
        if missing:  # a bag that lost a window is reported, never scored as if whole
            raise ValueError(f'{label} cycles: no scored window of {", ".join(missing)}; '
                             + '; '.join(problems))
        bags[label] = [str(b) for b in written]
    return {'report': report, 'extended_model': ext, 'extended_yaml': str(ext_path),
            'q11': q11, 'bags': bags, 'runner': runner, 'effects': dict(effects),
            'problems': problems}
