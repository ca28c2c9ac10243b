"""What an effect the residual search added must be to be kept (docs/residual_closed_loop.md).

The search (:func:`furuta_bench.analysis.residual.find_effects`) adds the candidate that lowers
the held-out error most, while its held-out information gain pays for its parameters. That
alone takes a family that fits for the wrong reason: a "local" friction spot hundreds of radians
wide stands in for a level change, a small gain error rides along beside a real effect. A row's
added effects are therefore checked here; one refused is named with its reason and the row is
searched again without its family (:func:`furuta_bench.analysis.weakform.find_furuta`).
"""

from __future__ import annotations

import math

import numpy as np

from furuta_bench.analysis import residual as rs
from furuta_friction.params import FrictionParams

#: a local effect is local: its width at most this share of the span of φ the data covers
LOCAL_WIDTH_SHARE = 0.5
#: an effect earns its place when its size is at least this many of its standard errors
MIN_SIZE_IN_STD = 6.0


def covered_span(segments: list) -> tuple[float, float]:
    """The span of φ the runs cover: the 1st to the 99th percentile of every sample [rad]."""
    lo = min(float(np.percentile(s.signals['phi'], 1)) for s in segments)
    hi = max(float(np.percentile(s.signals['phi'], 99)) for s in segments)
    return lo, hi


def resolvable_harmonics(segments: list, harmonics: list[float]) -> list[float]:
    """The harmonics of φ (per revolution) that the runs can tell from a level or a slope.

    Over the span covered a harmonic must run through at least half its period (less is one
    monotone stretch or one hump: a friction level, a spring, a bump), and its period must span
    at least two of the largest steps of φ between samples (the sampling's limit in φ).
    """
    lo, hi = covered_span(segments)
    step = max(float(np.max(np.abs(np.diff(s.signals['phi'])))) for s in segments)
    return [n for n in harmonics if math.pi / n <= hi - lo and 2 * math.pi / n >= 2 * step]


def size_in_std(effect: dict, fit: list, added: list[dict]) -> float:
    """How many of its own standard errors the effect's size is (the largest over its terms).

    The coefficients' standard errors of the least-squares fit are for independent rows; the
    weak-form windows overlap, so each is widened by √ℓ, ℓ the fit residual's correlation
    length (rows per independent one). An effect with its coefficient fixed at 1 (a drive lag)
    is sized by its continuous parameter and that one's standard error (``param_std``); one with
    neither (a dead time on its integer grid) has no size to test: ``inf``.
    """
    terms = list(effect['coefficients'])
    if terms:
        chosen = [rs.Added(e['effect'], e['param']) for e in added]
        theta, std, _, _, names, r = rs.fit_model(fit, chosen)
        widen = math.sqrt(rs.correlation_length(r))
        return max(abs(theta[names.index(k)]) / (std[names.index(k)] * widen)
                   if std[names.index(k)] > 0 else math.inf for k in terms)
    if effect.get('param_std') is not None:
        values, stds = np.atleast_1d(effect['param']), np.atleast_1d(effect['param_std'])
        return float(max(abs(v) / s if s > 0 else math.inf for v, s in zip(values, stds, strict=True)))
    return math.inf


def refusal(effect: dict, fit: list, added: list[dict], friction: FrictionParams) -> str | None:
    """Why an added effect is not the finding it claims to be, or None.

    - sized as no plant is: a viscous friction that leaves the total below zero (in closed
      loop the command carries −K φ̇, so a gain error and a viscous term trade off), a
      quadratic drag below zero;
    - outside what its parameters mean: a local friction spot centred off the span of φ the
      runs cover, or wider than :data:`LOCAL_WIDTH_SHARE` of it (a level change, which
      ``friction_level`` is for); a harmonic of φ is kept inside what the runs resolve by
      its grid (:func:`resolvable_harmonics`);
    - smaller than :data:`MIN_SIZE_IN_STD` standard errors (:func:`size_in_std`).
    """
    name, phys = effect['effect'], effect['physical']
    if name == 'viscous_friction':
        if min(friction.F_v_pos, friction.F_v_neg) + phys['viscous_nm_s_per_rad'] < 0.0:
            return f'viscous friction {phys["viscous_nm_s_per_rad"]:.3g} Nm s/rad leaves the total below zero'
    if name == 'quadratic_drag' and phys['drag_nm_s2_per_rad2'] < 0.0:
        return f'drag {phys["drag_nm_s2_per_rad2"]:.3g} Nm s²/rad² drives the arm instead of braking it'
    if name == 'friction_bump':
        lo, hi = covered_span(fit)
        centre, width = phys['bump_centre_rad'], phys['bump_width_rad']
        if not lo <= centre <= hi:
            return f'centre {centre:.3g} rad outside the span of φ covered, {lo:.3g} to {hi:.3g} rad'
        if width > LOCAL_WIDTH_SHARE * (hi - lo):
            return (f'width {width:.3g} rad over {LOCAL_WIDTH_SHARE:g} of the span covered '
                    f'({hi - lo:.3g} rad): a level, not a spot')
    size = size_in_std(effect, fit, added)
    if size < MIN_SIZE_IN_STD:
        return f'its size is {size:.1f} standard errors (under {MIN_SIZE_IN_STD:g})'
    return None
