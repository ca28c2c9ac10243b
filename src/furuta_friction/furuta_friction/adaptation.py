"""What lugre_adaptive has learnt: checks of an adapted set and its parameters file.

The update law is :func:`furuta_friction.kernels.lugre_adaptive_step`; the estimator is
:class:`furuta_friction.estimators.LugreAdaptive`. Here, pure functions over the adapted forces
(F_c+, F_c-, F_s+, F_s-) [Nm]: the parameter set they make, whether it passes eq. 1.5 and the
dissipativity condition of section 5.2 (reported, never enforced: Table C.2 itself fails eq. 1.5
at small |v|), and a friction_estimator parameters file that starts a node from them.
"""

from __future__ import annotations

import dataclasses
import pathlib

import numpy as np
import yaml

from . import lugre
from .estimators import FrictionEstimator, LugreAdaptive
from .params import FrictionParams

#: the adapted forces, in the kernels' order
FORCE_NAMES = ('F_c_pos', 'F_c_neg', 'F_s_pos', 'F_s_neg')

#: velocities at which an adapted set is checked [rad/s]: both directions, 1e-4 to 10
CHECK_VELOCITIES = np.concatenate([-np.geomspace(10.0, 1e-4, 41), np.geomspace(1e-4, 10.0, 41)])


def adapted_params(params: FrictionParams, forces: tuple[float, ...]) -> FrictionParams:
    """``params`` with its forces replaced by the adapted ones (validated like any set)."""
    return params.replace(**dict(zip(FORCE_NAMES, (float(f) for f in forces), strict=True)))


@dataclasses.dataclass(frozen=True)
class SetChecks:
    """Eq. 1.5 and dissipativity of one parameter set over :data:`CHECK_VELOCITIES`.

    ``passive_below`` / ``dissipative_below``: the largest |v| [rad/s] at which the condition
    fails (0 when it holds everywhere checked).
    """

    passive: bool
    passive_below: float
    dissipative: bool
    dissipative_below: float

    def summary(self) -> str:
        """One line for /furuta/status."""
        def verdict(ok: bool, below: float) -> str:
            return 'holds' if ok else f'fails at |v| <= {below:.3g} rad/s'
        return (f'eq. 1.5 {verdict(self.passive, self.passive_below)}; dissipativity '
                f'{verdict(self.dissipative, self.dissipative_below)}')


def checks(params: FrictionParams) -> SetChecks:
    """Eq. 1.5 (Barabanov and Ortega) and the dissipativity bound of section 5.2 for ``params``."""
    v = CHECK_VELOCITIES
    passive = lugre.passivity_report(params, v)['passive']
    dissipative = lugre.dissipativity_report(params, v)['dissipative']

    def worst(ok: np.ndarray) -> float:
        return float(np.max(np.abs(v[~ok]))) if not ok.all() else 0.0
    return SetChecks(bool(passive.all()), worst(passive), bool(dissipative.all()), worst(dissipative))


def parameters_file_text(params: FrictionParams, *, node_name: str = 'friction_estimator',
                         model: str = 'lugre_adaptive') -> str:
    """A ROS 2 parameters file that starts ``node_name`` with ``model`` and ``params``.

    Loaded with ``--params-file`` (or ``ros2 param load``), the adapted forces become the nominal
    ones: lugre_adaptive starts from them, lugre_freidovich compensates with them.
    """
    values = {'model': model, **{k: float(v) for k, v in params.as_dict().items()}}
    checked = checks(params).summary()
    header = (f'# {node_name} parameters written from the adapted friction forces\n'
              f'# {", ".join(f"{n} = {getattr(params, n):.6g}" for n in FORCE_NAMES)} Nm; {checked}\n')
    return header + yaml.safe_dump({node_name: {'ros__parameters': values}}, sort_keys=False)


def write_parameters_file(path: str | pathlib.Path, params: FrictionParams, **kwargs: str) -> str:
    """Write :func:`parameters_file_text` to ``path`` atomically; return a one-line account.

    Raises OSError (with the path) if the file cannot be written; a file already there is
    replaced only once the new one is complete.
    """
    target = pathlib.Path(path).expanduser()
    partial = target.with_name(target.name + '.partial')
    partial.write_text(parameters_file_text(params, **kwargs))
    partial.replace(target)
    forces = ', '.join(f'{n} {getattr(params, n):.6g}' for n in FORCE_NAMES)
    return f'wrote {target}: {forces} Nm'


def write_adapted(estimator: FrictionEstimator, path: str | pathlib.Path) -> tuple[bool, str]:
    """Write ``estimator``'s forces in use as a parameters file: (success, account or reason)."""
    try:
        return True, write_parameters_file(path, adapted_params(estimator.params, estimator.forces),
                                           model=estimator.name)
    except (OSError, ValueError) as exc:
        return False, f'adapted_file = {str(path)!r}: {exc}'


class StatusValues:
    """/furuta/status values of an estimator: its model, forces and, adapting, their checks.

    The checks of an adapted set are computed once per set (they take about a millisecond).
    """

    def __init__(self) -> None:
        self._checked: tuple[tuple[float, ...] | None, str] = (None, '')

    def __call__(self, estimator: FrictionEstimator) -> dict[str, str]:
        """Key/value pairs for the node's DiagnosticStatus."""
        forces = estimator.forces
        values = {'model': estimator.name,
                  **{name: f'{f:.6g}' for name, f in zip(FORCE_NAMES, forces, strict=True)}}
        if isinstance(estimator, LugreAdaptive):
            if forces != self._checked[0]:
                self._checked = (forces, checks(adapted_params(estimator.params, forces)).summary())
            values['checks'] = self._checked[1]
        return values


class ArmInnovation:
    """φ - φ̂ [rad] of the newest sample whose measured and estimated states have both come.

    On the node graph the measured state and the observer's estimate of the same stamp arrive
    as two messages, in either order; lugre_adaptive's error pairs them by stamp (the value
    stays that of the last pair until the next one is complete, 0 before any).
    """

    KEEP = 64  # stamps kept per side: the observer is a few periods behind at most

    def __init__(self) -> None:
        self.value = 0.0
        self._angles: dict[str, dict[int, float]] = {'measured': {}, 'estimated': {}}

    def add(self, source: str, ns: int, phi_rad: float) -> None:
        """The arm angle of ``source`` ('measured' or 'estimated') stamped ``ns``."""
        mine = self._angles[source]
        other = self._angles['estimated' if source == 'measured' else 'measured']
        if ns in other:
            phi = phi_rad if source == 'measured' else other[ns]
            phi_hat = other[ns] if source == 'measured' else phi_rad
            self.value = phi - phi_hat
            for stamp in [s for s in other if s <= ns]:  # older ones can no longer pair
                del other[stamp]
            return
        mine[ns] = phi_rad
        if len(mine) > self.KEEP:
            del mine[min(mine)]
