"""The residual search on a rig's identified plant, each effect it adds judged in closed loop.

``furuta residual EPISODE... --validate EPISODE... --rig DIR``: the rig's episodes become runs of
the Furuta rows (:mod:`furuta_bench.analysis.weakform`, thesis coordinates by the rig's signs),
with the rig's identified plant file as the base model. Its mechanics (``plant:``) and arm
friction (``plant_friction:``, the tanh Coulomb the identification fits) are the model's; what
its ``effects:`` say of the drive and the joints is taken as known (layout of
:data:`furuta_bench.analysis.rig_loop.PARAMETERS`)::

    u = K_V (V(t − d) + V_off) − B φ̇ − k_s φ     the arm's torque beside friction [Nm]
    M_FP = D_P θ̇                                 the pendulum joint's known friction [Nm]

(K_V = k_t/R_m, B = k_t k_m/R_m, the voltage held over each sample and d a dead time). The
search then tests what the plant still lacks, on the episodes' weak-form rows.

Each effect the search adds is judged where a rig's model matters: the held-out episodes are
predicted in closed loop, whole, with the rig's law and plant_sim's plant of the file
(:func:`simulate_on_plant`), without and with the effects found so far (cumulatively, in the
order found), and the prediction score (%NRMSE, R²: :func:`rig_loop.episode_scores`) is
reported before and after each. An effect plant_sim has no term for is said to be not judged.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib

import numpy as np

from furuta_bench.sim.lockstep import dead_time_split
from furuta_bench.sim.scenario import Scenario, with_plant_file
from furuta_controller.filters import FirstOrderLowPass
from furuta_friction.params import FrictionParams
from furuta_plant_sim.kernels import dead_band
from furuta_plant_sim.model import FurutaParams
from furuta_plant_sim.plant import FurutaPlant, PlantEffects

from . import rig as rg
from . import rig_loop as rl
from .compensation import effect_as_plant_effects
from .dataio import DataError, Run


def drive_torque(t: np.ndarray, phi: np.ndarray, volts: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The torque u of the module docstring per sample [Nm]: the held voltage through the dead time.

    Over sample k the voltage acting is V[k − w − 1] for the dead time's fraction f of a
    sample beyond its w whole ones and V[k − w] after it: their mean, weighted by time.
    """
    dt = float(np.median(np.diff(t)))
    whole, frac_s = dead_time_split(p[rl.DELAY], dt)  # as the runners split it
    frac = frac_s / dt
    held = np.concatenate([np.full(whole + 1, volts[0]), volts])
    acting = frac * held[:len(volts)] + (1.0 - frac) * held[1:len(volts) + 1]
    return (p[rl.K_V] * (acting + p[rl.V_OFF]) - p[rl.B] * np.gradient(phi, t) - p[rl.K_S] * phi)


def rig_run(path: str | pathlib.Path, rig: rg.Rig, p: np.ndarray) -> Run:
    """One episode as a run of the Furuta rows on the plant vector ``p``, its start skipped.

    Columns ``phi``, ``theta`` (thesis coordinates), ``torque`` (:func:`drive_torque`) and
    ``pendulum_friction`` (the known D_P θ̇).
    """
    _, data, index = rg.read_columns(path, rig)
    t = data[:, index['t']]
    phi = rig.signs[0] * data[:, index['arm']]
    theta = rig.signs[1] * data[:, index['pendulum']]
    torque = drive_torque(t, phi, data[:, index['input']], p)
    keep = slice(rig.skip_samples, None)
    if len(t) - rig.skip_samples < 100:
        raise DataError(f'{path}: {len(t)} samples, too few after the rig\'s skip_samples = '
                        f'{rig.skip_samples}')
    return Run(str(path), t[keep] - t[rig.skip_samples],
               {'phi': phi[keep], 'theta': theta[keep], 'torque': torque[keep],
                'pendulum_friction': (p[rl.D_P] * np.gradient(theta, t))[keep]}, {'kind': 'furuta'})


def base_friction(p: np.ndarray) -> FrictionParams:
    """The plant file's arm friction, the search's fixed model (its ``coulomb_tanh`` form)."""
    return FrictionParams(F_c_pos=p[rl.F_C], F_c_neg=p[rl.F_C], F_s_pos=p[rl.F_C], F_s_neg=p[rl.F_C],
                          F_v_pos=0.0, F_v_neg=0.0, coulomb_reg_vel=p[rl.EPS])


def plant_changes(effect: str, physical: dict, p: np.ndarray) -> dict | None:
    """An effect found as changes of plant_sim's plant; None where it has no such term.

    The changes are ``effects`` fields, ``friction`` fields and the drive's ``gain_error`` /
    ``lag_s`` (applied to the command). Values are increments on the plant file's. The offset
    and a spring about φ0 become the drive's voltage offset (torque K_V V_off) and the arm
    spring; a dead time adds to the drive's.
    """
    ph = physical
    if effect == 'constant_offset':
        return {'effects': {'motor_voltage_offset_v': ph['offset_nm'] / p[rl.K_V]}}
    if effect == 'position_spring' and math.isfinite(ph.get('spring_zero_rad', math.nan)):
        k = ph['spring_nm_per_rad']
        return {'effects': {'arm_spring_nm_per_rad': k,
                            'motor_voltage_offset_v': k * ph['spring_zero_rad'] / p[rl.K_V]}}
    if effect == 'input_delay' and math.isfinite(ph.get('delay_s', math.nan)):
        return {'effects': {'drive_dead_time_s': ph['delay_s']}}
    if effect == 'motor_gain_error':
        return {'gain_error': ph['gain_error']}
    if effect == 'input_lag':
        return {'lag_s': ph['lag_s']}
    if effect in ('friction_level', 'friction_level_per_direction'):  # F_s with F_c where not its own
        return {'friction': {f'{kind}_{side}': ph.get(f'd{kind}_{side}', ph[f'dF_c_{side}'])
                             for side in ('pos', 'neg') for kind in ('F_c', 'F_s', 'F_v')}}
    if effect == 'viscous_friction':
        return {'friction': {'F_v_pos': ph['viscous_nm_s_per_rad'], 'F_v_neg': ph['viscous_nm_s_per_rad']}}
    mapped = effect_as_plant_effects(effect, ph)
    if effect in ('motor_gain_error', 'input_lag') or not mapped:
        return None
    return {'effects': mapped}


@dataclasses.dataclass(frozen=True)
class RigPlant:
    """plant_sim's plant of a plant file with effects added, and the drive's command errors."""

    plant: FurutaParams
    friction: FrictionParams
    effects: PlantEffects
    gain_error: float = 0.0
    lag_s: float = 0.0

    @classmethod
    def from_file(cls, path: str | pathlib.Path) -> RigPlant:
        """As plant_sim reads the file (its plant:, plant_friction: and effects: sections)."""
        s = with_plant_file(Scenario(), path)
        return cls(s.plant, s.plant_friction, s.effects)

    def with_changes(self, changes: dict) -> RigPlant:
        """Increments of :func:`plant_changes` added; additive where the file has the term."""
        eff = {k: getattr(self.effects, k) + v if k in ADDITIVE else v
               for k, v in changes.get('effects', {}).items()}
        fr = {k: max(0.0, getattr(self.friction, k) + v) for k, v in changes.get('friction', {}).items()}
        for side in ('pos', 'neg'):  # stiction no lower than the Coulomb level it sits on
            if f'F_c_{side}' in fr:
                fr[f'F_s_{side}'] = max(fr[f'F_s_{side}'], fr[f'F_c_{side}'])
        return dataclasses.replace(
            self, effects=dataclasses.replace(self.effects, **eff),
            friction=self.friction.replace(**fr) if fr else self.friction,
            gain_error=self.gain_error + changes.get('gain_error', 0.0),
            lag_s=self.lag_s + changes.get('lag_s', 0.0))


#: effects fields a found effect adds to (the file has them); the others it sets
ADDITIVE = ('motor_voltage_offset_v', 'arm_spring_nm_per_rad', 'drive_dead_time_s', 'pendulum_viscous',
            'pendulum_coulomb')


def simulate_on_plant(plant: RigPlant, episode: rl.Episode, rig: rg.Rig) -> np.ndarray:
    """The rig's law closed around plant_sim's FurutaPlant, as :func:`rig_loop.simulate_episode`.

    Returns the angles (n, 2) in the rig's columns and the voltage applied (column 2).

    The law is :class:`rig_loop.LinearFeedback` as the kernel steps it (encoders' rounding
    included); the voltage V becomes the command torque V / k_u (the file's k_u is 1/K_V),
    through the drive's gain error, lag and dead band, and the plant's drive (offset, dead time). The
    sample before the start is in the drive when the episode starts.
    """
    fp = FurutaPlant(plant.plant, plant.friction, plant.effects, x0=tuple(episode.x0))
    k_u, law = plant.plant.k_u, rig.law
    signs, quantum = np.asarray(rig.signs), np.asarray(rig.quantum)
    lag = FirstOrderLowPass(1.0 / (2 * math.pi * plant.lag_s), law.sample_time_s,
                            initial=episode.previous_volts / k_u) if plant.lag_s > 0 else None
    fp.advance((1.0 + plant.gain_error) * episode.previous_volts / k_u, 0.0)
    state = episode.law_state.copy()
    out = np.empty((len(episode.feedforward), 3))
    for k in range(len(out)):
        out[k, :2] = signs * fp.state[[0, 2]]
        volts, state = law.step(episode.targets[k] - quantum * np.floor(out[k, :2] / quantum + 0.5),
                                state)
        out[k, 2] = np.clip(volts + episode.feedforward[k], -law.u_max, law.u_max)
        command = lag.step(out[k, 2] / k_u) if lag else out[k, 2] / k_u
        fp.advance(dead_band((1.0 + plant.gain_error) * command, plant.effects.drive_dead_band_nm),
                   law.sample_time_s)
        if not np.all(np.isfinite(fp.state)) or abs(fp.state[0]) > 1e3:
            out[k + 1:] = np.nan  # diverged: the score says so
            break
    return out


def judge_in_closed_loop(added: list[dict], plant_file: str | pathlib.Path, episodes: list[rl.Episode],
                         rig: rg.Rig, p: np.ndarray) -> list[dict]:
    """Per effect found, in order: the held-out prediction before and after adding it.

    Greedy: an effect is kept when it lowers the %NRMSE of every held-out episode (a change
    within what the episodes' spread allows goes both ways), and the next one is judged on the
    plant with the ones kept so far. Rows ``{'effect', 'row',
    'physical', 'judged', 'kept', 'nrmse_before', 'nrmse_after', 'r2_before', 'r2_after',
    'diverged_after'}`` (means over the episodes that did not diverge); an effect plant_sim has
    no term for, or one no plant can have (a negative drag), is not judged (``why``). The first
    row is the plant file itself.
    """
    def score(plant: RigPlant) -> tuple[float, float, int, np.ndarray]:
        s = [rl.episode_scores(simulate_on_plant(plant, ep, rig)[:, :2], ep.measured) for ep in episodes]
        ok = [x for x in s if not x['diverged'] and math.isfinite(x['nrmse_pct'])]
        each = np.array([x['nrmse_pct'] if x in ok else math.inf for x in s])
        return (float(np.mean([x['nrmse_pct'] for x in ok])) if ok else math.nan,
                float(np.mean([x['r2'] for x in ok])) if ok else math.nan, len(s) - len(ok), each)

    plant = RigPlant.from_file(plant_file)
    now = score(plant)
    rows = [{'effect': 'base (the plant file)', 'row': '', 'judged': True, 'kept': True,
             'nrmse_after': now[0], 'r2_after': now[1], 'diverged_after': now[2]}]
    for e in added:
        changes = plant_changes(e['effect'], e['physical'], p)
        row = {'effect': e['effect'], 'row': e.get('row', ''), 'physical': e['physical'],
               'judged': False, 'kept': False, 'nrmse_before': now[0], 'r2_before': now[1]}
        rows.append(row)
        if changes is None:
            row['why'] = 'plant_sim has no term for it'
            continue
        try:
            candidate = plant.with_changes(changes)
        except ValueError as exc:  # e.g. a negative drag: no plant has it
            row['why'] = f'outside what a plant can be: {exc}'
            continue
        after = score(candidate)
        row.update(judged=True, nrmse_after=after[0], r2_after=after[1], diverged_after=after[2],
                   kept=bool(after[2] == 0 and np.all(after[3] < now[3])))
        if row['kept']:
            plant, now = candidate, after
    return rows


def format_judgement(rows: list[dict]) -> str:
    """The table of :func:`judge_in_closed_loop` as text, and which effects it kept."""
    lines = ['closed-loop prediction of the held-out episodes (%NRMSE, R²), each effect on the plant '
             'with those kept before it:']
    for r in rows:
        if 'nrmse_before' not in r:
            lines.append(f'  {r["effect"]}: {r["nrmse_after"]:.3f} %, R² {r["r2_after"]:.4f}')
        elif not r['judged']:
            lines.append(f'  + {r["effect"]} ({r["row"]} row): not judged: {r["why"]}')
        else:
            lines.append(f'  + {r["effect"]} ({r["row"]} row): {r["nrmse_before"]:.3f} -> '
                         f'{r["nrmse_after"]:.3f} %, R² {r["r2_before"]:.4f} -> {r["r2_after"]:.4f}'
                         + (f', {r["diverged_after"]} diverged' if r['diverged_after'] else '')
                         + ('  kept' if r['kept'] else '  not kept: not better on every episode'))
    kept = [r['effect'] for r in rows[1:] if r['kept']]
    lines.append('  kept by the closed-loop prediction: ' + (', '.join(kept) if kept else
                 'nothing: the plant file predicts the held-out episodes as well as any addition'))
    return '\n'.join(lines)
