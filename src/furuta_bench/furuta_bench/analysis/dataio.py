"""Measured runs from bags, CSV or MAT files as one record type for identification and residuals.

A :class:`Run` is time plus named columns in SI units (angles rad, velocities rad/s, torques Nm,
voltages V, positions m, forces N). Other labs' files are mapped onto it with a column mapping
(``name=COLUMN``, COLUMN a header name or a 0-based index) and unit factors (``name=deg`` or
``name=0.001``); bags use the topic contract (/furuta/measured_state → phi, phi_dot, theta,
theta_dot; /furuta/applied_torque → torque) and carry their experiment's description in the
custom metadata ``furuta.experiment`` (YAML), which the arm experiments write.
"""

from __future__ import annotations

import dataclasses
import gzip
import math
import pathlib
import zlib

import numpy as np
import yaml

UNITS = {'rad': 1.0, 'deg': math.pi / 180.0, 'rpm': 2 * math.pi / 60.0, 'deg/s': math.pi / 180.0,
         'mm': 1e-3, 'm': 1.0, 'ms': 1e-3, 's': 1.0, 'mNm': 1e-3, 'Nm': 1.0, 'V': 1.0, 'N': 1.0}


class DataError(ValueError):
    """A file or mapping that cannot be read; the message names the file and the field."""


@dataclasses.dataclass
class Run:
    """One recorded run: time [s], columns in SI units, and what it is."""

    source: str
    t: np.ndarray
    columns: dict[str, np.ndarray]
    meta: dict = dataclasses.field(default_factory=dict)
    #: cycle markers of a bag (cdr.decode_cycle_marker fields, ``t`` on the run's time axis [s]),
    #: sorted by time
    markers: list[dict] = dataclasses.field(default_factory=list)

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.columns:
            raise DataError(f'{self.source}: no column {name!r} (has {", ".join(sorted(self.columns))})')
        return self.columns[name]

    def slice(self, start_s: float = -math.inf, end_s: float = math.inf) -> Run:
        """The samples with start_s <= t < end_s."""
        keep = (self.t >= start_s) & (self.t < end_s)
        return Run(self.source, self.t[keep], {k: v[keep] for k, v in self.columns.items()},
                   dict(self.meta))


def parse_mapping(items: list[str] | None, what: str) -> dict[str, str]:
    """``['t=Time', 'phi=theta']`` -> {'t': 'Time', 'phi': 'theta'}; errors name the item."""
    out = {}
    for item in items or []:
        key, sep, value = item.partition('=')
        if not sep or not key or not value:
            raise DataError(f'{what} {item!r}: expected NAME=VALUE')
        out[key.strip()] = value.strip()
    return out


def parse_values(items: list[str] | None, what: str) -> dict[str, float | str]:
    """Like :func:`parse_mapping`, with the values that read as numbers made floats."""
    out: dict[str, float | str] = {}
    for key, value in parse_mapping(items, what).items():
        try:
            out[key] = float(value)
        except ValueError:
            out[key] = value
    return out


def unit_factor(name: str, unit: str) -> float:
    """SI factor of a unit name or a plain number."""
    if unit in UNITS:
        return UNITS[unit]
    try:
        factor = float(unit)
    except ValueError:
        raise DataError(f'units {name}={unit!r}: not a number nor one of {", ".join(UNITS)}') from None
    if not math.isfinite(factor) or factor == 0:
        raise DataError(f'units {name}={unit!r}: must be finite and non-zero')
    return factor


def _finish(source: str, raw: dict[str, np.ndarray], units: dict[str, str], meta: dict) -> Run:
    if 't' not in raw:
        raise DataError(f'{source}: no time column (map one with t=COLUMN)')
    cols = {}
    for name, values in raw.items():
        v = np.asarray(values, dtype=float).ravel() * unit_factor(name, units.get(name, '1'))
        bad = ~np.isfinite(v)
        if bad.any():
            raise DataError(f'{source}: column {name!r} has {int(bad.sum())} non-finite values '
                            f'(first at row {int(np.flatnonzero(bad)[0])})')
        cols[name] = v
    lengths = {k: len(v) for k, v in cols.items()}
    if len(set(lengths.values())) != 1:
        raise DataError(f'{source}: columns differ in length: {lengths}')
    t = cols.pop('t')
    if len(t) < 2 or np.any(np.diff(t) <= 0):
        raise DataError(f'{source}: time must increase strictly ({len(t)} samples)')
    return Run(source, t, cols, meta)


def load_csv(path: str | pathlib.Path, columns: dict[str, str], units: dict[str, str] | None = None,
             meta: dict | None = None) -> Run:
    """A CSV with a header row; ``columns`` maps our names to header names or 0-based indices.

    A name ending in ``.csv.gz`` is read through gzip as it is (how the repository keeps its data).
    """
    path = pathlib.Path(path)
    header, data = read_csv_table(path)
    raw = {}
    for name, col in columns.items():
        idx = int(col) if col.isdigit() else (header.index(col) if col in header else None)
        if idx is None or idx >= data.shape[1]:
            raise DataError(f'{path}: column {col!r} (for {name}) not found; header: {", ".join(header)}')
        raw[name] = data[:, idx]
    return _finish(str(path), raw, units or {}, dict(meta or {}))


def read_csv_table(path: pathlib.Path) -> tuple[list[str], np.ndarray]:
    """The header names and the rows (2-D) of a CSV or .csv.gz; unreadable: DataError naming it."""
    opener = gzip.open if is_gzip_csv(path) else open
    try:
        with opener(path, 'rt') as f:
            header = [h.strip() for h in f.readline().split(',')]
            data = np.loadtxt(f, delimiter=',', ndmin=2)
    except (OSError, ValueError, EOFError, zlib.error) as exc:
        raise DataError(f'{path}: not a readable CSV ({exc})') from exc
    return header, data


def is_gzip_csv(path: str | pathlib.Path) -> bool:
    """Whether a file name is a gzip-compressed CSV (``.csv.gz``)."""
    return [x.lower() for x in pathlib.Path(path).suffixes[-2:]] == ['.csv', '.gz']


def load_mat(path: str | pathlib.Path, columns: dict[str, str], units: dict[str, str] | None = None,
             meta: dict | None = None) -> Run:
    """A MATLAB file (scipy.io.loadmat); ``columns`` maps our names to variable names.

    Scalars (like EMPS's ``gtau``) go into ``meta`` under their variable name.
    """
    from scipy.io import loadmat
    path = pathlib.Path(path)
    try:
        data = loadmat(path)
    except (OSError, ValueError, NotImplementedError) as exc:
        raise DataError(f'{path}: not a readable MAT file ({exc})') from exc
    raw, meta = {}, dict(meta or {})
    for key, value in data.items():
        if not key.startswith('__') and np.size(value) == 1:
            meta[key] = float(np.asarray(value).ravel()[0])
    for name, var in columns.items():
        if var not in data:
            names = [k for k in data if not k.startswith('__')]
            raise DataError(f'{path}: no variable {var!r} (for {name}); has {", ".join(names)}')
        raw[name] = np.asarray(data[var]).ravel()
    return _finish(str(path), raw, units or {}, meta)


def load_bag(path: str | pathlib.Path) -> Run:
    """Arm and pendulum columns of a bag on the topic contract, stamps as time."""
    from furuta_bench.bags.bagread import BagError, furuta_states, read_bag, wrench_torques
    from furuta_ros_support import cdr
    try:
        bag = read_bag(path, topics=['/furuta/measured_state', '/furuta/applied_torque',
                                     '/furuta/arm_torque', '/furuta/cycle'])
    except BagError as exc:
        raise DataError(str(exc)) from exc
    if '/furuta/measured_state' not in bag.topics:
        raise DataError(f'{path}: no /furuta/measured_state in the bag')
    t_ns, x = furuta_states(bag.topics['/furuta/measured_state'])
    # a lockstep plant re-sends its state while the graph is idle: one sample per stamp
    t_ns, first = np.unique(t_ns, return_index=True)
    x = x[first]
    raw = {'t': (t_ns - t_ns[0]) * 1e-9, 'phi': x[:, 0], 'phi_dot': x[:, 1], 'theta': x[:, 2],
           'theta_dot': x[:, 3]}
    for topic in ('/furuta/applied_torque', '/furuta/arm_torque'):
        if topic in bag.topics and bag.topics[topic].count:
            tt, tq = wrench_torques(bag.topics[topic])
            # the torque held over each state's period: the latest command at or before it
            idx = np.clip(np.searchsorted(tt, t_ns, side='right') - 1, 0, None)
            raw['torque'] = tq[idx]
            break
    meta = yaml.safe_load(bag.custom_data.get('furuta.experiment', '{}')) or {}
    if 'furuta.scenario' in bag.custom_data:  # written by the fast runner: its control period
        scenario = yaml.safe_load(bag.custom_data['furuta.scenario']) or {}
        if isinstance(scenario, dict) and 'sample_time' in scenario:
            meta['control_sample_time_s'] = float(scenario['sample_time'])
    run = _finish(str(path), raw, {}, meta)
    if '/furuta/cycle' in bag.topics:
        markers = [cdr.decode_cycle_marker(p) for p in bag.topics['/furuta/cycle'].raw()]
        run.markers = sorted(({**m, 't': (m['stamp_ns'] - int(t_ns[0])) * 1e-9} for m in markers),
                             key=lambda m: m['t'])
    return run


#: marker ``cycle`` names of identification runs -> the meta key their ``scheme`` (level) fills
ID_LEVEL_KEYS = {'ramp': 'amplitude_nm', 'constant': 'torque_nm', 'presliding': 'top_nm',
                 'p_oscillation': 'K_p', 'velocity': 'v_ref'}


def split_by_markers(run: Run) -> list[Run]:
    """The identification windows of a bench bag, one Run each (the run whole without them).

    The bench marks each run with START/END whose ``cycle`` is the experiment kind and whose
    ``scheme`` is its level.
    """
    out, start = [], {}
    for m in run.markers:
        if m['cycle'] not in ID_LEVEL_KEYS:
            continue
        key = (m['cycle'], m['scheme'], m['repeat'])
        if m['event'] == 0:
            start[key] = m['t']
        elif key in start:
            piece = run.slice(start.pop(key), m['t'])
            piece.meta.update({'kind': m['cycle'], ID_LEVEL_KEYS[m['cycle']]: float(m['scheme']),
                               'repeat': m['repeat']})
            piece.source = f'{run.source}#{m["cycle"]}={m["scheme"]}/r{m["repeat"]}'
            out.append(piece)
    return out or [run]


def load_runs(path: str | pathlib.Path, **kwargs) -> list[Run]:
    """Like :func:`load_run`, but a bench bag of identification runs gives one Run per run."""
    return split_by_markers(load_run(path, **kwargs))


def load_run(path: str | pathlib.Path, *, columns: dict[str, str] | None = None,
             units: dict[str, str] | None = None, meta: dict | None = None) -> Run:
    """Any of the three by what the path is: a directory (bag), ``.csv`` or ``.mat``."""
    path = pathlib.Path(path)
    if path.is_dir():
        run = load_bag(path)
        run.meta.update(meta or {})
        return run
    if not path.exists():
        raise DataError(f'{path}: no such file or bag directory')
    if path.suffix.lower() == '.csv' or is_gzip_csv(path):
        return load_csv(path, columns or {}, units, meta)
    if path.suffix.lower() == '.mat':
        return load_mat(path, columns or {}, units, meta)
    raise DataError(f'{path}: unknown format (a bag directory, .csv, .csv.gz or .mat)')
