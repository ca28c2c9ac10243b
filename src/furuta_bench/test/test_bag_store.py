"""The crash-safe writer and the tolerant column reader, against rosbags' own AnyReader."""

from __future__ import annotations

import pathlib
import shutil

import numpy as np
import pytest
import yaml
from bags import anyreader_payloads

from furuta_bench.bags import bagio, bagread
from furuta_bench.bags.bagwriter import SegmentedBagWriter
from furuta_bench.sim.lockstep import simulate
from furuta_bench.sim.scenario import Scenario
from furuta_ros_support import cdr

STATE = '/furuta/measured_state'
ESTIMATE = '/furuta/friction_estimate'


def write_states(writer: SegmentedBagWriter, clock: list[float], n: int, rate_hz: float) -> np.ndarray:
    """N FurutaStates and FrictionEstimates (model switching half-way) at rate_hz of fake wall time."""
    stamps = (np.arange(n) * 1e9 / rate_hz).astype(np.int64)
    states = np.random.default_rng(1).standard_normal((n, 4))
    rec = cdr.encode_furuta_states(stamps, states)
    half = n // 2
    est = [cdr.encode_friction_estimates(stamps[:half], 'dahl', states[:half, 0], states[:half, 1],
                                         states[:half, 2]),
           cdr.encode_friction_estimates(stamps[half:], 'lugre_freidovich', states[half:, 0],
                                         states[half:, 1], states[half:, 2], frame_id='arm')]
    writer.add_topic(STATE, 'furuta_interfaces/msg/FurutaState')
    writer.add_topic(ESTIMATE, 'furuta_interfaces/msg/FrictionEstimate')
    for k in range(n):
        clock[0] = k / rate_hz
        writer.write(STATE, stamps[k], rec[k].tobytes())
        e = est[0][k] if k < half else est[1][k - half]
        writer.write(ESTIMATE, stamps[k], e.tobytes())
    return states


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_closed_segmented_bag_reads_back_in_anyreader_and_in_columns(
        tmp_path: pathlib.Path, storage: str) -> None:
    """Every message, byte for byte, in both readers; metadata counts add up; marked closed."""
    clock = [0.0]
    bag = tmp_path / 'bag'
    with SegmentedBagWriter(bag, storage=storage, segment_s=0.25, clock=lambda: clock[0]) as w:
        states = write_states(w, clock, 1000, 1000.0)
    assert len(list(bag.glob('bag_*' + ('.mcap' if storage == 'mcap' else '.db3')))) == 4
    ref = anyreader_payloads(bag)
    assert [len(ref[t]) for t in (STATE, ESTIMATE)] == [1000, 1000]
    got = bagread.read_bag(bag)
    assert got.complete, got.problems
    assert got.custom_data['furuta.recording'] == 'closed' and got.metadata_count == 2000
    assert got.topics[STATE].raw() == [p for _, p in ref[STATE]]
    t, x = bagread.furuta_states(got.topics[STATE])
    np.testing.assert_array_equal(x, states)
    np.testing.assert_array_equal(t, [s for s, _ in ref[STATE]])  # log time = stamp here
    t_e, torque, models = bagread.friction_estimates(got.topics[ESTIMATE])
    np.testing.assert_array_equal(torque, states[:, 0])
    assert list(models[[0, 499, 500, 999]]) == ['dahl', 'dahl', 'lugre_freidovich', 'lugre_freidovich']


def test_abandoned_writer_leaves_every_committed_segment_readable(tmp_path: pathlib.Path) -> None:
    """A writer never closed (the process died): AnyReader reads all but the open segment."""
    clock = [0.0]
    bag = tmp_path / 'bag'
    w = SegmentedBagWriter(bag, segment_s=0.5, clock=lambda: clock[0])
    write_states(w, clock, 1700, 1000.0)  # 1.7 s: segments [0, 0.5], (0.5, 1.0], (1.0, 1.5] committed
    ref = anyreader_payloads(bag)
    last = max(s for s, _ in ref[STATE]) * 1e-9
    assert 1.5 - 1e-3 <= last < 1.7  # lost: at most the open segment (< segment_s)
    got = bagread.read_bag(bag)
    assert not got.complete
    assert any('did not close' in p for p in got.problems)
    assert got.topics[STATE].count == len(ref[STATE])
    # the writer's own process buffer never reached the open file: nothing of it is readable
    assert any('.open' in p for p in got.problems)


@pytest.mark.parametrize('where', ['read', 'write', 'unlink', 'replace'])
def test_a_commit_interrupted_by_sigint_is_finished_on_close(
        tmp_path: pathlib.Path, monkeypatch: pytest.MonkeyPatch, where: str) -> None:
    """SIGINT arrives as KeyboardInterrupt inside a segment's commit; close() still lists every message.

    What the recorder met on the graph: the bench stopped it while a subscription callback was
    committing a segment, and the last segment was left unlisted.
    """
    import os as os_module
    clock = [0.0]
    bag = tmp_path / 'bag'
    w = SegmentedBagWriter(bag, segment_s=0.5, clock=lambda: clock[0])
    targets = {'read': (pathlib.Path, 'read_text'), 'write': (pathlib.Path, 'write_text'),
               'unlink': (pathlib.Path, 'unlink'), 'replace': (os_module, 'replace')}
    owner, name = targets[where]
    original = getattr(owner, name)
    armed = [False]

    def interrupted(*args, **kwargs):
        # only in the writer's own steps after rosbags closed the segment (segment.yaml, the move)
        path = str(args[0])
        if armed[0] and '.open' in path and (where in ('read', 'unlink') or 'segment.yaml' in path
                                              or path.endswith('.mcap')):
            armed[0] = False
            raise KeyboardInterrupt
        return original(*args, **kwargs)

    monkeypatch.setattr(owner, name, interrupted)
    write_states(w, clock, 400, 1000.0)
    armed[0] = True
    clock[0] = 1.0
    with pytest.raises(KeyboardInterrupt):
        w.write(STATE, 400_000_000, w_last_state())
    w.close()
    got = bagread.read_bag(bag)
    assert got.complete, got.problems
    assert got.topics[STATE].count == 401 and got.metadata_count == 801


def w_last_state() -> bytes:
    """One more FurutaState, serialised."""
    return cdr.encode_furuta_states(np.array([400_000_000]), np.zeros((1, 4)))[0].tobytes()


def test_mcap_cut_at_any_byte_yields_a_prefix_of_the_messages(tmp_path: pathlib.Path) -> None:
    """A storage file cut off anywhere (no footer) gives exactly the messages before the cut."""
    tape = simulate(scenario=Scenario(duration=0.3))
    bag = bagio.write_tape(tape, tmp_path / 'full')
    full = bagread.read_bag(bag)
    assert full.complete
    mcap = next(bag.glob('*.mcap'))
    data = mcap.read_bytes()
    n_full = full.topics[STATE].count
    counts = []
    for cut in np.linspace(200, len(data) - 1, 7).astype(int):
        cut_dir = tmp_path / f'cut{cut}'
        cut_dir.mkdir()
        (cut_dir / mcap.name).write_bytes(data[:cut])
        got = bagread.read_bag(cut_dir)
        assert not got.complete and any('no metadata.yaml' in p for p in got.problems)
        n = got.topics[STATE].count if STATE in got.topics else 0
        if n:
            _, x = bagread.furuta_states(got.topics[STATE])
            np.testing.assert_array_equal(x, tape.measured_state[:n])
        counts.append(n)
    # messages are recovered up to the cut, inside an unfinished chunk too: the count grows with
    # the cut, and cutting off only the footer loses nothing
    assert all(b > a for a, b in zip(counts[1:], counts[2:], strict=False)) and counts[-1] == n_full


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_column_reader_equals_anyreader_on_a_sim_bag(tmp_path: pathlib.Path, storage: str) -> None:
    """Every topic of a `furuta sim` bag: same payloads and log times as rosbags gives."""
    tape = simulate(scenario=Scenario(duration=0.2).with_changes(**{'estimator.model': 'dahl'}))
    bag = bagio.write_tape(tape, tmp_path / 'b', storage=storage)
    ref = anyreader_payloads(bag)
    got = bagread.read_bag(bag)
    assert got.complete and set(got.topics) == set(ref)
    for topic, msgs in ref.items():
        assert got.topics[topic].raw() == [p for _, p in msgs], topic
        np.testing.assert_array_equal(got.topics[topic].times(), [s for s, _ in msgs])


def test_cycle_marker_decoder_matches_the_generic_serialiser() -> None:
    """The marker parse reads back what rosbags serialises, for odd string lengths too."""
    for cycle, scheme, repeat in [('zero', 'none', 0), ('chirp', 'lugre_observer_freidovich', 7),
                                  ('st', 'x', 4294967295)]:
        raw = bagio.cycle_marker(1, 12_345_678_901, cycle, scheme, repeat, 20.5)
        assert cdr.decode_cycle_marker(raw) == {
            'stamp_ns': 12_345_678_901, 'event': 1, 'cycle': cycle, 'scheme': scheme,
            'repeat': repeat, 'duration_s': 20.5}
    with pytest.raises(ValueError, match='not a CycleMarker'):
        cdr.decode_cycle_marker(b'\x00\x01\x00\x00\x01')


def test_reader_names_what_is_not_a_bag(tmp_path: pathlib.Path) -> None:
    """No directory, an empty directory, a file that is no MCAP: errors naming the path."""
    with pytest.raises(bagread.BagError, match='no such bag directory'):
        bagread.read_bag(tmp_path / 'nope')
    (tmp_path / 'empty').mkdir()
    with pytest.raises(bagread.BagError, match='not a rosbag2 bag'):
        bagread.read_bag(tmp_path / 'empty')
    junk = tmp_path / 'junk'
    junk.mkdir()
    (junk / 'x.mcap').write_bytes(b'hello world, not mcap')
    with pytest.raises(bagread.BagError, match='bad magic'):
        bagread.read_bag(junk)


def test_writer_refuses_to_overwrite_and_bad_settings(tmp_path: pathlib.Path) -> None:
    """An existing bag is never overwritten; bad storage and segment length are named."""
    (tmp_path / 'b').mkdir()
    with pytest.raises(FileExistsError, match='never overwrites'):
        SegmentedBagWriter(tmp_path / 'b')
    with pytest.raises(ValueError, match="storage = 'zip'"):
        SegmentedBagWriter(tmp_path / 'c', storage='zip')
    with pytest.raises(ValueError, match='segment_s = 0'):
        SegmentedBagWriter(tmp_path / 'd', segment_s=0)
    w = SegmentedBagWriter(tmp_path / 'e')
    with pytest.raises(ValueError, match="type 'nope/msg/X'"):
        w.add_topic('/x', 'nope/msg/X')
    w.close()
    shutil.rmtree(tmp_path / 'e')


@pytest.mark.parametrize('name', ['bag', 'run: 1 # "x"'])
def test_metadata_lists_every_segment_as_a_full_dump_would(tmp_path: pathlib.Path, name: str) -> None:
    """metadata.yaml, kept as text for its two growing lists, loads as rosbag2's structure.

    40 segments: relative_file_paths names each file in order, files gives each one's start,
    duration and count (adding up to the bag's), for a bag name that YAML would have to quote;
    an empty bag lists none. rosbags' own reader opens it.
    """
    from rosbags.rosbag2 import Reader

    clock = [0.0]
    bag = tmp_path / name
    empty = SegmentedBagWriter(tmp_path / 'empty', clock=lambda: clock[0])
    empty.close()
    meta = yaml.safe_load((tmp_path / 'empty' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['relative_file_paths'] == [] and meta['files'] == [] and meta['message_count'] == 0
    with SegmentedBagWriter(bag, segment_s=0.05, clock=lambda: clock[0]) as w:
        write_states(w, clock, 2000, 1000.0)
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    names = [f'{name}_{k}.mcap' for k in range(40)]
    assert meta['relative_file_paths'] == names and [f['path'] for f in meta['files']] == names
    assert sum(f['message_count'] for f in meta['files']) == meta['message_count'] == 4000
    starts = [f['starting_time']['nanoseconds_since_epoch'] for f in meta['files']]
    assert starts == sorted(starts) and starts[0] == meta['starting_time']['nanoseconds_since_epoch']
    last = meta['files'][-1]
    assert (last['starting_time']['nanoseconds_since_epoch'] + last['duration']['nanoseconds']
            == starts[0] + meta['duration']['nanoseconds'])
    assert meta['custom_data']['furuta.recording'] == 'closed'
    with Reader(bag) as reader:
        assert reader.message_count == 4000
