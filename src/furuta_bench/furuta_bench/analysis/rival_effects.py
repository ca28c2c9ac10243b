"""Two families that can stand in for each other: which one the data hold, or that they cannot tell.

A drive's dead band b applied to a command that moves faster than the record shows (the 10 kHz
loop's own noise, 28 mNm RMS on 4096-count encoders, and the dither) acts on the command's slow
part as a gain: dither linearises a dead zone, to a gain of about 2 b φ(0)/σ for noise σ ≫ b
(φ the normal density). So a 2 mNm band and a −7 % gain error both lower the held-out error, by
similar amounts, and which lowers it more is no evidence of which it is. What tells them apart
is what each explains that the other cannot: fitted together (the band's width profiled), each
family's evidence is ``n_eff ln(MSE of the other alone / MSE of both)`` on the fitting data,
n_eff the fitting windows over the residual's correlation length. The search keeps the family
whose evidence reaches :data:`MIN_RIVAL_EVIDENCE` while the other's does not, adds the first if
both reach it (the next round may add the other), and adds neither where neither does: the
report says the two were not told apart, and the verdict does not say that no structure is left.

Rivals are declared in the registry (``Effect.rivals``); :func:`settle_rivals` is
furuta_bench.analysis.residual.find_effects' ``settle``.
"""

from __future__ import annotations

import math

from furuta_bench.analysis import residual as rs
from furuta_bench.analysis.effect_checks import MIN_SIZE_IN_STD, size_in_std

#: the evidence a family needs beyond its rival: a term worth MIN_SIZE_IN_STD (6) of its own
#: standard errors, whose log-likelihood ratio is its square
MIN_RIVAL_EVIDENCE = MIN_SIZE_IN_STD ** 2


def profiled(fit: list, added: list, name: str, *, innovation: bool | None = None) -> tuple[rs.Added, float]:
    """The family ``name`` at its best grid value (refined) beside ``added``, and the fitting MSE.

    ``innovation``: with the command's innovation as a nuisance column or without
    (residual.fit_model; None: as the model's effects say), the same for every model a
    comparison holds.
    """
    effect = rs.REGISTRY[name]

    def mse(p: float | tuple | None) -> float:
        return rs._fit_mse(fit, [*added, rs.Added(name, p)], innovation=innovation)[0]
    grid = effect.grid(fit)
    p = min(grid, key=mse)
    if effect.refine and p is not None:
        p, _ = rs._refine(fit, added, name, p, grid, mse(p), innovation=innovation)
    return rs.Added(name, p), mse(p)


def rival_evidence(fit: list, added: list, chosen: rs.Added, rival: str) -> dict:
    """What ``chosen`` and ``rival`` each explain beyond the other on the fitting data.

    Returns ``{chosen.name: e, rival: e}`` with ``e = n_eff ln(MSE of the other alone / MSE of
    both)``, both fitted beside ``added``; in the model of both, each parametrised family is
    profiled given the other and the better of the two profiles is taken.
    """
    held = {'innovation': any(rs.REGISTRY[n].through_command
                              for n in (chosen.name, rival, *(a.name for a in added)))}
    m_chosen = rs._fit_mse(fit, [*added, chosen], **held)[0]
    rival_alone, m_rival = profiled(fit, added, rival, **held)
    joints = [profiled(fit, [*added, chosen], rival, **held)]
    if chosen.param is not None:
        joints.append(profiled(fit, [*added, rival_alone], chosen.name, **held))
    m_both = min(min(m for _, m in joints), m_chosen, m_rival)
    best = min(joints, key=lambda j: j[1])[0]
    pair = [*added, chosen, best] if best.name == rival else [*added, rival_alone, best]
    r = rs._fit_mse(fit, pair, **held)[1]
    n_eff = max(len(r) / rs.correlation_length(r), 1.0)
    return {chosen.name: n_eff * math.log(m_rival / m_both),
            rival: n_eff * math.log(m_chosen / m_both)}


def _size(fit: list, added: list, candidate: dict) -> float:
    """The candidate's size in its standard errors beside ``added`` (effect_checks.size_in_std)."""
    chosen = [*added, rs.Added(candidate['effect'], candidate['param'])]
    effect = rs._report(fit, fit, chosen, [], 1.0)['added'][-1]
    return size_in_std(effect, fit, [{'effect': a.name, 'param': a.param} for a in chosen])


def settle_rivals(fit: list, added: list, top: dict, ranked: list[dict],
                  min_gain: float) -> tuple[dict | None, dict | None]:
    """The round's candidate after its rivals are weighed (find_effects' ``settle``).

    The candidate (first ``top``) is weighed against each of its rivals that is a candidate
    too. It stays where its own evidence beyond the rival reaches MIN_RIVAL_EVIDENCE, or where it
    is under MIN_SIZE_IN_STD of its standard errors (no finding to weigh: the size rule refuses
    it). A rival whose evidence reaches it while the candidate's does not takes its place, if
    it passes the search's own rule (held-out BIC gain and ``min_gain``), and is weighed against
    its own rivals in turn. Otherwise neither is added and the note says why.
    """
    scored = {s['effect']: s for s in ranked}
    have = {a.name for a in added}
    current, weighed, note = top, {top['effect']}, None
    while True:
        pending = [r for r in rs.REGISTRY[current['effect']].rivals
                   if r in scored and r not in have and r not in weighed]
        if not pending or _size(fit, added, current) < MIN_SIZE_IN_STD:
            return current, note
        rival = pending[0]
        weighed.add(rival)
        evidence = rival_evidence(fit, added, rs.Added(current['effect'], current['param']), rival)
        own, other = evidence[current['effect']], evidence[rival]
        if own >= MIN_RIVAL_EVIDENCE:
            continue
        name = current['effect']
        told = (f'{name} explains {own:.1f} beyond {rival}, {rival} {other:.1f} beyond {name} '
                f'(n_eff ln of the fitting error ratio; {MIN_RIVAL_EVIDENCE:g} tells)')
        candidate = scored[rival]
        if (other >= MIN_RIVAL_EVIDENCE and candidate['heldout_bic_gain'] >= rs.MIN_BIC_GAIN
                and candidate['reduction'] >= min_gain):
            current = candidate
            note = {'effects': [rival, name], 'evidence': evidence,
                    'reason': f'{rival} in place of {name}: {told}'}
            continue
        return None, {'effects': [name, rival], 'evidence': evidence,
                      'reason': f'{name} and {rival} not told apart, neither added: {told}'}
