"""Where a held-out residual of the weak-form rows still has structure: against what, how sure.

The residual search (furuta_bench.analysis.weakform.find_furuta) tests what it leaves against
the states, the command, time and frequency, and against the friction-signed residual; what is
flagged goes into the verdict as structure no effect of the library explains.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from scipy import signal, stats

from furuta_bench.analysis import residual as rs


class WeakSegment(Protocol):
    """What is read of a weak-form segment (furuta_bench.analysis.weakform.WeakSegment)."""

    t: np.ndarray
    signals: dict[str, np.ndarray]

    def project(self, columns: np.ndarray, *, input_based: bool = False) -> np.ndarray:
        """Per-sample columns integrated against the segment's windows."""


#: what a held-out residual is tested against: the states, the command, where a drive's
#: nonlinearity (a dead band, a saturation) shows, and time; name -> (signal, unit, input-based)
STRUCTURE_AXES = {'φ': ('phi', 'rad', False), 'φ̇': ('vel', 'rad/s', False),
                  'θ': ('theta', 'rad', False), 'θ̇': ('theta_dot', 'rad/s', False),
                  'u': ('u', 'Nm', True), 'sgn(u)': ('u', '', True), 't': ('t', 's', False)}
#: the residual times sgn(φ̇) is tested against these too: friction acts against the motion, so
#: a friction that changes with φ, θ or time shows there, where the plain residual averages out
FRICTION_SIGNED_AXES = ('φ', 'θ', 't')
#: how often noise alone flags one R² test of :func:`remaining_structure` (13 per row)
STRUCTURE_FALSE_RATE = 1e-3
#: a row whose tests' noise limit is over this R² could miss an effect that explains half of
#: its residual variance: too few held-out windows to say that no structure is left
BLIND_LIMIT = 0.5


def signed_name(axis: str) -> str:
    """The structure entry's name of the friction-signed test against ``axis``."""
    return f'{axis} (residual × sgn φ̇)'


def structure_axes(segs: list[WeakSegment]) -> dict[str, np.ndarray]:
    """Each axis of :data:`STRUCTURE_AXES` as the windows' means, in the residual's order."""
    out = {}
    for name, (key, _, input_based) in STRUCTURE_AXES.items():
        x = [s.signals[key] for s in segs]
        if name == 'sgn(u)':
            x = [np.sign(v) for v in x]
        out[name] = np.concatenate([s.project(v, input_based=input_based).ravel()
                                    for s, v in zip(segs, x, strict=True)])
    return out


def remaining_structure(segs: list[WeakSegment], r: np.ndarray, *, bins: int = 10) -> list[dict]:
    """Where a held-out residual still depends on the state, the command or frequency.

    Against each of φ, φ̇, θ, θ̇, u, sgn(u) and t (window means, :func:`structure_axes`), and the
    residual times sgn(φ̇) against φ, θ and t (:data:`FRICTION_SIGNED_AXES`): the share of the
    residual's variance explained by its means over ``bins`` quantile bins (R²), flagged where
    it exceeds 0.05 and what independent noise exceeds once in :data:`STRUCTURE_FALSE_RATE`
    tests: R² of k = bins − 1 bin means over n_eff independent samples (the windows over the
    residual's correlation length) is Beta(k/2, (n_eff − k − 1)/2) under noise, mean
    ``noise_r2`` = k / (n_eff − 1). Against frequency: the strongest peak of its spectrum,
    flagged where it stands 30 times above the median level.
    """
    means = structure_axes(segs)
    signed = r * np.sign(means['φ̇'])
    # each residual tested with its effective samples, counted once: the plain and the signed one
    plain, friction = ((res, max(len(res) / rs.correlation_length(res), 1.0)) for res in (r, signed))
    tests = [(name, x, *plain) for name, x in means.items()]
    tests += [(signed_name(name), means[name], *friction) for name in FRICTION_SIGNED_AXES]
    out = []
    for name, x, res, n_eff in tests:
        var = float(np.var(res))
        edges = np.unique(np.quantile(x, np.linspace(0, 1, bins + 1)))
        if len(edges) < 3 or var == 0:
            continue
        b = np.clip(np.searchsorted(edges, x, side='right') - 1, 0, len(edges) - 2)
        counts = np.bincount(b, minlength=len(edges) - 1)
        mean_b = np.bincount(b, weights=res, minlength=len(edges) - 1) / np.maximum(counts, 1)
        r2 = float(np.sum(counts * (mean_b - res.mean()) ** 2) / (len(res) * var))
        k = len(edges) - 2
        dof = max(n_eff - k - 1, 1.0)
        limit = float(stats.beta.isf(STRUCTURE_FALSE_RATE, k / 2, dof / 2))
        out.append({'against': name, 'r2': r2, 'noise_r2': k / (k + dof), 'noise_limit': limit,
                    'flagged': bool(r2 > max(0.05, limit))})
    stride = float(np.median(np.diff(segs[0].t))) if len(segs[0].t) > 1 else 1.0
    if len(r) >= 64:
        f, p = signal.welch(r - r.mean(), fs=1 / stride, nperseg=min(len(r), 256))
        k = int(np.argmax(p[1:])) + 1
        ratio = float(p[k] / max(np.median(p[1:]), 1e-300))
        out.append({'against': 'frequency', 'peak_hz': float(f[k]), 'peak_ratio': ratio,
                    'flagged': bool(ratio > 30)})
    return out


def blind_to_structure(structure: list[dict]) -> float | None:
    """The largest noise limit of a row's R² tests where it is over :data:`BLIND_LIMIT`, else None."""
    worst = max((s['noise_limit'] for s in structure if 'noise_limit' in s), default=0.0)
    return worst if worst > BLIND_LIMIT else None
