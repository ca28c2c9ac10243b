"""Offline scoring of test-cycle bags: Q (eq. 3.20) per window, statistics over repeats (3.21).

Pure functions over bag columns (:mod:`furuta_bench.bags.bagread`), the same for bags from the node
graph (recorder) and from ``furuta sim``:

- windows come from /furuta/cycle: each START is paired with the next END of the same cycle,
  scheme and repeat (section 3.2.1);
- Δx is the measured state minus the reference in force at each state's stamp (the latest
  reference stamped at or before it, zero-order hold), over the states stamped in the window;
- per (cycle, scheme): Q11 of each repeat, their mean and sample standard deviation (eq. 3.21);
- schemes are compared per cycle with Welch's t-test on log Q11 (Q11 is positive and its spread
  grows with its size, so the log is closer to normal with equal spread than Q11 itself).

Nothing here raises on bad data: each problem becomes one line in ``problems`` and whatever can be
scored is.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import pathlib

import numpy as np
from scipy import stats

from furuta_bench.bags.bagread import DAMAGED, BagError, friction_estimates, furuta_states, read_bag
from furuta_controller.metrics import error_matrix, repeat_statistics
from furuta_ros_support import cdr

STATE_TOPIC = '/furuta/measured_state'
REFERENCE_TOPIC = '/furuta/reference'
CYCLE_TOPIC = '/furuta/cycle'
ESTIMATE_TOPIC = '/furuta/friction_estimate'


@dataclasses.dataclass(frozen=True)
class WindowScore:
    """Q of one evaluation window."""

    bag: str
    cycle: str
    scheme: str
    repeat: int
    start_s: float
    end_s: float
    samples: int
    Q: np.ndarray

    @property
    def Q11(self) -> float:
        """Mean squared arm error [rad²]."""
        return float(self.Q[0, 0])


@dataclasses.dataclass(frozen=True)
class GroupScore:
    """One (cycle, scheme) over its repeats."""

    cycle: str
    scheme: str
    Q11: tuple[float, ...]
    Q_mean: np.ndarray
    Q_std: np.ndarray

    @property
    def n(self) -> int:
        """Repeats."""
        return len(self.Q11)


@dataclasses.dataclass(frozen=True)
class Comparison:
    """Welch's t-test on log Q11 between two schemes on one cycle."""

    cycle: str
    scheme_a: str
    scheme_b: str
    ratio: float      # mean Q11 of a / mean Q11 of b
    p_value: float    # NaN when either has fewer than 2 repeats or no spread at all


def pair_windows(markers: list[dict], problems: list[str], where: str) -> list[dict]:
    """START/END pairs (sorted by stamp) as windows; unpaired markers become problems."""
    open_: dict[tuple, dict] = {}
    windows = []
    for m in sorted(markers, key=lambda m: m['stamp_ns']):
        key = (m['cycle'], m['scheme'], m['repeat'])
        if m['event'] == 0:
            if key in open_:
                problems.append(f'{where}: START of {_label(key)} at {m["stamp_ns"] * 1e-9:.3f} s '
                                f'without the END of the previous one; the earlier START is dropped')
            open_[key] = m
        elif m['event'] == 1:
            start = open_.pop(key, None)
            if start is None:
                problems.append(f'{where}: END of {_label(key)} at {m["stamp_ns"] * 1e-9:.3f} s '
                                'without a START; ignored')
                continue
            windows.append({'cycle': key[0], 'scheme': key[1], 'repeat': key[2],
                            'start_ns': start['stamp_ns'], 'end_ns': m['stamp_ns']})
        else:
            problems.append(f'{where}: marker event {m["event"]} is neither START (0) nor END (1)')
    for key, m in open_.items():
        problems.append(f'{where}: window {_label(key)} opened at {m["stamp_ns"] * 1e-9:.3f} s has no '
                        'END (bag ends first); not scored')
    return windows


def _label(key: tuple) -> str:
    return f'{key[0]}/{key[1]} repeat {key[2]}'


def reference_at(t_ref: np.ndarray, x_ref: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order hold of the reference at stamps t; returns (values, mask of t covered)."""
    idx = np.searchsorted(t_ref, t, side='right') - 1
    covered = idx >= 0
    return x_ref[np.clip(idx, 0, None)], covered


def missing_states(t_ns: np.ndarray, period_ns: float) -> int:
    """States missing from stamps ``t_ns`` that should come every ``period_ns`` (gaps over 1.5 periods)."""
    if len(t_ns) < 2 or not period_ns > 0:
        return 0
    steps = np.diff(t_ns)
    gaps = steps[steps > 1.5 * period_ns]
    return int(np.sum(np.round(gaps / period_ns) - 1))


def score_bag(path: str | pathlib.Path, *, state_topic: str = STATE_TOPIC,
              problems: list[str] | None = None) -> list[WindowScore]:
    """Q over every marked window of one bag; problems are appended to ``problems``."""
    problems = problems if problems is not None else []
    where = str(path)
    try:
        bag = read_bag(path, topics=[state_topic, REFERENCE_TOPIC, CYCLE_TOPIC, ESTIMATE_TOPIC])
    except BagError as exc:
        problems.append(str(exc))
        return []
    problems.extend(f'{where}: {p}; scoring what was read' for p in bag.problems)
    if state_topic not in bag.topics or bag.topics[state_topic].count == 0:
        problems.append(f'{where}: no {state_topic} messages: nothing to score')
        return []
    t, x = furuta_states(bag.topics[state_topic])
    # a lockstep plant_sim resends the state it holds while the graph does not answer it: the
    # same stamp again is that one sample once more, not a new one
    resent = np.concatenate(([False], np.diff(t) == 0))
    t, x = t[~resent], x[~resent]
    if REFERENCE_TOPIC in bag.topics and bag.topics[REFERENCE_TOPIC].count:
        t_ref, x_ref = furuta_states(bag.topics[REFERENCE_TOPIC])
    else:
        problems.append(f'{where}: no {REFERENCE_TOPIC} messages: scoring against a zero reference')
        t_ref, x_ref = np.array([np.iinfo(np.int64).min]), np.zeros((1, 4))
    markers = []
    for raw in (bag.topics[CYCLE_TOPIC].raw() if CYCLE_TOPIC in bag.topics else []):
        try:
            markers.append(cdr.decode_cycle_marker(raw))
        except ValueError as exc:
            problems.append(f'{where}: {CYCLE_TOPIC}: {exc}; skipped')
    if markers:
        windows = pair_windows(markers, problems, where)
    elif (listed := bag.metadata_topic_counts.get(CYCLE_TOPIC, 0)) > 0:
        problems.append(f'{where}: metadata.yaml lists {listed} {CYCLE_TOPIC} markers and none could be '
                        'read: nothing scored')
        return []
    else:
        scheme = 'unknown'
        if ESTIMATE_TOPIC in bag.topics and bag.topics[ESTIMATE_TOPIC].count:
            models = set(friction_estimates(bag.topics[ESTIMATE_TOPIC])[2])
            scheme = models.pop() if len(models) == 1 else 'mixed'
        problems.append(f'{where}: no {CYCLE_TOPIC} markers: the whole bag is scored as one window')
        windows = [{'cycle': 'unmarked', 'scheme': scheme, 'repeat': 0,
                    'start_ns': int(t[0]), 'end_ns': int(t[-1]) + 1}]
    steps = np.diff(t)
    period = float(np.median(steps[steps > 0])) if np.any(steps > 0) else 0.0
    out = []
    for w in windows:
        # the window is [start, end): the END marker carries the first stamp after the cycle
        i0, i1 = np.searchsorted(t, [w['start_ns'], w['end_ns']], side='left')
        ref, covered = reference_at(t_ref, x_ref, t[i0:i1])
        label = f'{where}: window {_label((w["cycle"], w["scheme"], w["repeat"]))}'
        lost = missing_states(t[i0:i1], period)
        if any(lo <= w['end_ns'] and hi >= w['start_ns'] for lo, hi in bag.damaged_ns) or (
                bag.damaged_ns and lost > 0):
            problems.append(f'{DAMAGED}: {label} ({w["start_ns"] * 1e-9:.3f}-{w["end_ns"] * 1e-9:.3f} s) '
                            'holds data skipped as damaged; not scored')
            continue
        if lost > 0:
            problems.append(f'{label}: {lost} states missing inside it (the recording has gaps, the '
                            f'longest {np.diff(t[i0:i1]).max() * 1e-6:.0f} ms); scored on those recorded')
        if not covered.all():
            problems.append(f'{label}: {int((~covered).sum())} states before the first reference; '
                            'left out')
        if not covered.any():
            problems.append(f'{label} ({w["start_ns"] * 1e-9:.3f}-{w["end_ns"] * 1e-9:.3f} s): '
                            'no states in it; not scored')
            continue
        q = error_matrix(x[i0:i1][covered], ref[covered])
        out.append(WindowScore(where, w['cycle'], w['scheme'], w['repeat'], w['start_ns'] * 1e-9,
                               w['end_ns'] * 1e-9, int(covered.sum()), q))
    return out


def group_scores(windows: list[WindowScore]) -> list[GroupScore]:
    """Per (cycle, scheme), in first-seen order: Q11 of each repeat, mean and std of Q (3.21)."""
    groups: dict[tuple[str, str], list[WindowScore]] = {}
    for w in windows:
        groups.setdefault((w.cycle, w.scheme), []).append(w)
    out = []
    for (cycle, scheme), ws in groups.items():
        mean, std = repeat_statistics([w.Q for w in ws])
        out.append(GroupScore(cycle, scheme, tuple(w.Q11 for w in ws), mean, std))
    return out


def compare(a: GroupScore, b: GroupScore) -> Comparison:
    """Welch's t-test on log Q11 of two schemes on the same cycle."""
    ratio = float(np.mean(a.Q11) / np.mean(b.Q11)) if np.mean(b.Q11) > 0 else math.inf
    p = math.nan
    la, lb = np.log(np.maximum(a.Q11, 1e-300)), np.log(np.maximum(b.Q11, 1e-300))
    if a.n >= 2 and b.n >= 2 and (np.ptp(la) > 0 or np.ptp(lb) > 0):
        p = float(stats.ttest_ind(la, lb, equal_var=False).pvalue)
    return Comparison(a.cycle, a.scheme, b.scheme, ratio, p)


def comparisons(groups: list[GroupScore]) -> list[Comparison]:
    """Every pair of schemes within each cycle."""
    out = []
    by_cycle: dict[str, list[GroupScore]] = {}
    for g in groups:
        by_cycle.setdefault(g.cycle, []).append(g)
    for gs in by_cycle.values():
        out.extend(compare(a, b) for a, b in itertools.combinations(gs, 2))
    return out


def to_mapping(windows: list[WindowScore], groups: list[GroupScore], tests: list[Comparison],
               problems: list[str]) -> dict:
    """JSON-ready summary."""
    def num(v: float) -> float | None:
        return None if not math.isfinite(v) else float(v)
    return {
        'windows': [{'bag': w.bag, 'cycle': w.cycle, 'scheme': w.scheme, 'repeat': w.repeat,
                     'start_s': w.start_s, 'end_s': w.end_s, 'samples': w.samples, 'Q11': w.Q11,
                     'Q': w.Q.tolist()} for w in windows],
        'groups': [{'cycle': g.cycle, 'scheme': g.scheme, 'n': g.n, 'Q11': list(g.Q11),
                    'Q11_mean': float(g.Q_mean[0, 0]), 'Q11_std': num(g.Q_std[0, 0]),
                    'Q_mean': g.Q_mean.tolist(),
                    'Q_std': [[num(v) for v in row] for row in g.Q_std.tolist()]} for g in groups],
        'comparisons': [{'cycle': c.cycle, 'a': c.scheme_a, 'b': c.scheme_b, 'ratio': num(c.ratio),
                         'p_value': num(c.p_value)} for c in tests],
        'problems': list(problems),
    }


def format_table(groups: list[GroupScore], tests: list[Comparison]) -> str:
    """Per cycle: scheme, repeats, Q11 mean ± std, ratio and p against 'none' when present."""
    lines = []
    p_none = {(c.cycle, c.scheme_b if c.scheme_a == 'none' else c.scheme_a): c for c in tests
              if 'none' in (c.scheme_a, c.scheme_b)}
    for cycle in dict.fromkeys(g.cycle for g in groups):
        lines.append(f'cycle {cycle}: Q11 [rad²] over the window (eq. 3.20), mean ± sample std over '
                     'repeats (3.21)')
        lines.append(f"  {'scheme':<28}{'n':>3}{'Q11 mean':>13}{'std':>11}{'vs none':>10}{'p':>9}")
        for g in (g for g in groups if g.cycle == cycle):
            std = g.Q_std[0, 0]
            c = p_none.get((cycle, g.scheme))
            ratio = p = ''
            if c is not None:
                r = c.ratio if c.scheme_a == g.scheme else 1.0 / c.ratio
                ratio = f'{r:.3g}x'
                p = 'n/a' if math.isnan(c.p_value) else f'{c.p_value:.2g}'
            lines.append(f'  {g.scheme:<28}{g.n:>3}{g.Q_mean[0, 0]:>13.3e}'
                         f'{"" if math.isnan(std) else f"{std:.2e}":>11}{ratio:>10}{p:>9}')
    return '\n'.join(lines)


def plot_groups(groups: list[GroupScore], path: str | pathlib.Path) -> None:
    """Bar chart per cycle of mean Q11 with ±std whiskers over repeats (like Figs. 6.8-6.13)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    cycles = list(dict.fromkeys(g.cycle for g in groups))
    fig, axes = plt.subplots(1, len(cycles), figsize=(4.5 * len(cycles), 4.2), squeeze=False)
    for ax, cycle in zip(axes[0], cycles, strict=True):
        gs = [g for g in groups if g.cycle == cycle]
        mean = [g.Q_mean[0, 0] for g in gs]
        std = [0.0 if math.isnan(g.Q_std[0, 0]) else g.Q_std[0, 0] for g in gs]
        ax.bar(range(len(gs)), mean, yerr=std, capsize=4, color='tab:blue', alpha=0.8)
        ax.set_xticks(range(len(gs)), [g.scheme for g in gs], rotation=35, ha='right', fontsize=8)
        ax.set_yscale('log')
        ax.set_title(f'{cycle} cycle (n = {max(g.n for g in gs)})')
        ax.set_ylabel('Q11 [rad²]')
        ax.grid(axis='y', which='both', alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


@dataclasses.dataclass
class ScoreReport:
    """Everything ``furuta score`` and the bench report about a set of bags."""

    windows: list[WindowScore]
    groups: list[GroupScore]
    tests: list[Comparison]
    problems: list[str]

    def table(self) -> str:
        """The per-cycle table (:func:`format_table`)."""
        return format_table(self.groups, self.tests)

    def mapping(self) -> dict:
        """The JSON summary (:func:`to_mapping`)."""
        return to_mapping(self.windows, self.groups, self.tests, self.problems)


def score_bags(paths: list[str | pathlib.Path], *, state_topic: str = STATE_TOPIC) -> ScoreReport:
    """Score every window of every bag, group by cycle and scheme, compare the schemes."""
    problems: list[str] = []
    windows = [w for path in paths for w in score_bag(path, state_topic=state_topic,
                                                      problems=problems)]
    groups = group_scores(windows)
    return ScoreReport(windows, groups, comparisons(groups), problems)


def write_beside(report: ScoreReport, bag: str | pathlib.Path) -> list[pathlib.Path]:
    """``<bag>.score.json`` and the Q11 plot ``<bag>.q11.png`` next to the bag directory.

    Beside it, not inside: a rosbag2 directory holds what its metadata lists. The plot only when
    something was scored. Returns the files written.
    """
    import json
    bag = pathlib.Path(bag)
    json_path = bag.with_name(bag.name + '.score.json')
    json_path.write_text(json.dumps(report.mapping(), indent=1) + '\n')
    written = [json_path]
    if report.groups:
        plot_groups(report.groups, bag.with_name(bag.name + '.q11.png'))
        written.append(bag.with_name(bag.name + '.q11.png'))
    return written


def bench_report(bags: list[str]) -> list[str]:
    """Score ``bags`` and write each one's files beside it; the lines the bench logs."""
    lines: list[str] = []
    for bag in bags:
        report = score_bags([bag])
        lines += [f'score {bag}: {p}' for p in report.problems]
        if report.windows:
            lines += [f'score {bag}:', *report.table().splitlines()]
        lines += [f'score written: {p}' for p in write_beside(report, bag)]
    return lines
