"""Damaged bags: a chunk that fails its CRC is reported and skipped, never read as values.

The fuzz here is the suite's share (a few hundred bags); ``benchmarks/fuzz_bags.py N`` runs the
same cases for as many bags as asked.
"""

from __future__ import annotations

import pathlib
import shutil
import sqlite3

import numpy as np
import pytest

from furuta_bench.analysis import score
from furuta_bench.bags import bagio, bagread, damage, mcap_storage
from furuta_ros_support import cdr


@pytest.fixture(scope='module')
def small_chunks():
    """16 KiB chunks, so that one damage spoils a small part of a window, not the whole bag."""
    saved = mcap_storage.CHUNK_BYTES
    mcap_storage.CHUNK_BYTES = 16 << 10
    yield
    mcap_storage.CHUNK_BYTES = saved


@pytest.fixture(scope='module')
def whole_bag(tmp_path_factory, small_chunks) -> pathlib.Path:
    """The undamaged three-window bag, written once for the module."""
    path = tmp_path_factory.mktemp('whole') / 'bag'
    damage.write_three_window_bag(path)
    return path


def _copy_and_its_chunks(whole_bag: pathlib.Path, tmp_path: pathlib.Path) -> tuple:
    """A copy of the bag to damage: bag, its .mcap, the bytes, record offsets and lengths, chunks.

    The offsets and lengths are those of the records' bodies; chunks are the indexes of the chunk
    records among them.
    """
    bag = tmp_path / 'bag'
    shutil.copytree(whole_bag, bag)
    path = bag / 'bag.mcap'
    data = np.fromfile(path, np.uint8)
    ops, offs, lens, _ = bagread._scan_records(data, 8, len(data))
    return bag, path, data, offs, lens, np.flatnonzero(ops == bagread.OP_CHUNK)


def _scored(path: pathlib.Path) -> tuple[dict[tuple, np.ndarray], list[str]]:
    problems: list[str] = []
    windows = score.score_bag(path, problems=problems)
    return {(w.cycle, w.scheme, w.repeat): w.Q for w in windows}, problems


def test_the_undamaged_bag_scores_every_window_with_no_problem(whole_bag):
    """The reference: three windows, no problem, many small chunks."""
    got, problems = _scored(whole_bag)
    assert problems == []
    assert len(got) == 3
    data = np.fromfile(whole_bag / 'bag.mcap', np.uint8)
    ops, _, _, _ = bagread._scan_records(data, 8, len(data))
    assert (ops == bagread.OP_CHUNK).sum() > 20  # one damage spoils a part, not the whole


def test_a_chunk_failing_its_crc_is_named_with_its_offset_and_its_window_not_scored(whole_bag, tmp_path):
    """One flipped bit in a middle chunk: that chunk named by offset, its window left out."""
    bag, path, data, offs, lens, chunks = _copy_and_its_chunks(whole_bag, tmp_path)
    middle = chunks[len(chunks) // 2]  # a chunk of the middle window's states
    at = int(offs[middle] + lens[middle] // 2)
    data[at] ^= 0x01
    data.tofile(path)
    got, problems = _scored(bag)
    reference, _ = _scored(whole_bag)
    damaged = [p for p in problems if 'fails its CRC' in p]
    assert len(damaged) == 1, problems
    offset = int(damaged[0].split('the chunk at byte ')[1].split()[0])
    assert offset == offs[middle] - 9
    assert data[offset] == mcap_storage.OP_CHUNK
    assert len(got) == 2
    for key, q in got.items():
        np.testing.assert_array_equal(q, reference[key])
    assert any('holds data skipped as damaged; not scored' in p for p in problems)


def test_a_chunk_whose_crc_was_zeroed_is_damage_in_a_file_of_this_writer(whole_bag, tmp_path):
    """A zeroed CRC field cannot pass a chunk off as unverified in this writer's file."""
    bag, path, data, offs, _, chunks = _copy_and_its_chunks(whole_bag, tmp_path)
    o = int(offs[chunks[5]])
    data[o + 24:o + 28] = 0
    data.tofile(path)
    got, problems = _scored(bag)
    assert any('has no CRC, which this writer always records' in p for p in problems)
    assert len(got) < 3


@pytest.mark.parametrize('kind', damage.KINDS)
def test_fuzz_scored_windows_equal_the_undamaged_bag(whole_bag, tmp_path, kind):
    """Random damage of one kind, 80 bags each: nothing raises, nothing scored differs."""
    reference, _ = _scored(whole_bag)
    original = (whole_bag / 'bag.mcap').read_bytes()
    rng = np.random.default_rng(sum(map(ord, kind)))
    lost = 0
    for case in range(80):
        bag = tmp_path / f'{case}'
        shutil.copytree(whole_bag, bag)
        (bag / 'bag.mcap').write_bytes(damage.damage(original, kind, rng))
        got, problems = _scored(bag)  # raises nothing: every damage is a problem line
        for key, q in got.items():
            np.testing.assert_array_equal(q, reference[key], err_msg=f'{kind} case {case}: {key}')
        if len(got) < len(reference):
            lost += 1
            assert problems, f'{kind} case {case}: windows lost without a word'
        shutil.rmtree(bag)
    assert lost > 0  # the damage does reach the data


def test_fuzz_on_rosbags_writer_bags_is_not_checked_but_does_not_raise(tmp_path):
    """A bag without CRCs (rosbags' own writer) cannot be verified; damage must still not raise."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    stamps = np.arange(3000, dtype=np.int64) * 1_000_000
    states = cdr.encode_furuta_states(stamps, np.zeros((3000, 4)))
    with Writer(tmp_path / 'theirs', version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection('/furuta/measured_state', bagio.CONTRACT['/furuta/measured_state'],
                                     typestore=bagio.typestore())
        for k, stamp in enumerate(stamps.tolist()):
            writer.write(conn, stamp, states[k:k + 1].tobytes())
    original = (tmp_path / 'theirs' / 'theirs.mcap').read_bytes()
    rng = np.random.default_rng(7)
    for case in range(60):
        damaged = damage.damage(original, damage.KINDS[case % 3], rng)
        (tmp_path / 'theirs' / 'theirs.mcap').write_bytes(damaged)
        try:
            bagread.read_bag(tmp_path / 'theirs')
        except bagread.BagError:
            pass


def test_a_damaged_sqlite3_bag_is_reported_not_a_traceback(tmp_path):
    """Zeroed pages of a SQLite3 bag: a problem line, where plain sqlite3 raises."""
    stamps = np.arange(2000, dtype=np.int64) * 1_000_000
    states = cdr.encode_furuta_states(stamps, np.zeros((2000, 4)))
    bagio.write_streams(tmp_path / 'db', stamps, {'/furuta/measured_state': states}, storage='sqlite3')
    path = tmp_path / 'db' / 'db.db3'
    blob = bytearray(path.read_bytes())
    page = 4096
    for k in range(page * 3, len(blob) - page, page * 2):  # every other page after the schema
        blob[k:k + 200] = bytes(200)
    path.write_bytes(bytes(blob))
    problems: list[str] = []
    try:
        bag = bagread.read_bag(tmp_path / 'db')
        problems = bag.problems
    except bagread.BagError as exc:
        problems = [str(exc)]
    assert problems and any('SQLite' in p or 'damaged' in p for p in problems), problems
    with pytest.raises(sqlite3.DatabaseError):  # what the reader turned into a problem line
        sqlite3.connect(path).execute('SELECT count(*), sum(length(data)) FROM messages').fetchall()
