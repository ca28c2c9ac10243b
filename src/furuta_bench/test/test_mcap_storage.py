"""The CRC MCAP writer: what rosbags and the official ``mcap`` reader read back, and its checksums."""

from __future__ import annotations

import pathlib
import struct
import zlib

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, DataEnd, Footer
from mcap.stream_reader import CRCValidationError, StreamReader
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer

from furuta_bench.bags import bagio, mcap_storage
from furuta_bench.bags.bagwriter import SegmentedBagWriter
from furuta_ros_support import cdr

STATE, TORQUE, CYCLE = '/furuta/measured_state', '/furuta/arm_torque', '/furuta/cycle'


def _streams(n: int, seed: int = 0) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    rng = np.random.default_rng(seed)
    stamps = np.arange(n, dtype=np.int64) * 1_000_000 + 5
    return stamps, {STATE: cdr.encode_furuta_states(stamps, rng.normal(size=(n, 4))),
                    TORQUE: cdr.encode_wrench_torques(stamps, rng.normal(size=n))}


def _events(stamps: np.ndarray) -> list[tuple[int, str, bytes]]:
    """A marker at the start, one between two samples, one after the last sample."""
    marks = [int(stamps[0]), int(stamps[len(stamps) // 3]) + 1, int(stamps[-1]) + 10]
    return [(ns, CYCLE, bagio.cycle_marker(k % 2, ns, 'step', 'none', 0, 1.0))
            for k, ns in enumerate(marks)]


def _by_rosbags_writer(path: pathlib.Path, stamps: np.ndarray, streams: dict[str, np.ndarray],
                       events: list[tuple[int, str, bytes]]) -> None:
    """The same messages in the same order through rosbags' own writer, one call each."""
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {t: writer.add_connection(t, bagio.CONTRACT[t], typestore=bagio.typestore())
                 for t in [*streams, CYCLE]}
        pending = sorted(events)
        for k, stamp in enumerate(stamps.tolist()):
            while pending and pending[0][0] <= stamp:
                ns, topic, payload = pending.pop(0)
                writer.write(conns[topic], ns, payload)
            for topic, rec in streams.items():
                writer.write(conns[topic], stamp, rec[k:k + 1].tobytes())
        for ns, topic, payload in pending:
            writer.write(conns[topic], ns, payload)


def _anyreader(path: pathlib.Path) -> list[tuple[str, int, bytes]]:
    with AnyReader([path], default_typestore=bagio.typestore()) as reader:
        return [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]


def _official(path: pathlib.Path) -> list:
    """Every record, the chunks broken up, all CRCs checked by the official reader."""
    with open(path, 'rb') as f:
        return list(StreamReader(f, validate_crcs=True).records)


def _chunks(path: pathlib.Path) -> list[Chunk]:
    with open(path, 'rb') as f:
        return [r for r in StreamReader(f, emit_chunks=True).records if isinstance(r, Chunk)]


@pytest.mark.parametrize('n', [1, 7, 20_000])
def test_bulk_writer_matches_rosbags_writer_message_for_message(tmp_path, n):
    """The bulk path writes what rosbags' writer writes, in the same order."""
    stamps, streams = _streams(n)
    events = _events(stamps)
    bagio.write_streams(tmp_path / 'ours', stamps, streams, events=events)
    _by_rosbags_writer(tmp_path / 'theirs', stamps, streams, events)
    ours, theirs = _anyreader(tmp_path / 'ours'), _anyreader(tmp_path / 'theirs')
    assert len(ours) == 2 * n + 3
    assert ours == theirs


def test_every_crc_is_recorded_and_checks_out(tmp_path):
    """Chunk, data-section and summary CRCs are non-zero and verified by the official reader."""
    stamps, streams = _streams(20_000)  # several 1 MiB chunks
    bagio.write_streams(tmp_path / 'bag', stamps, streams, events=_events(stamps))
    path = tmp_path / 'bag' / 'bag.mcap'
    records = _official(path)  # raises CRCValidationError on any chunk or data-section mismatch
    chunks = _chunks(path)
    assert len(chunks) >= 3
    assert all(c.uncompressed_crc == zlib.crc32(c.data) != 0 for c in chunks)
    data_end = next(r for r in records if isinstance(r, DataEnd))
    blob = path.read_bytes()
    footer = next(r for r in records if isinstance(r, Footer))
    # DataEnd's CRC covers the magic and every record before DataEnd (13 bytes long, before summary)
    assert data_end.data_section_crc == zlib.crc32(blob[:footer.summary_start - 13]) != 0
    # the footer's CRC covers the summary and the footer up to summary_offset_start
    assert footer.summary_crc == zlib.crc32(blob[footer.summary_start:len(blob) - 8 - 4])
    with open(path, 'rb') as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert summary.statistics.message_count == 2 * 20_000 + 3
        assert summary.statistics.chunk_count == len(chunks)
        assert sum(1 for _ in reader.iter_messages()) == 2 * 20_000 + 3


def test_a_flipped_byte_in_a_chunk_fails_its_crc(tmp_path):
    """The official reader refuses a chunk with one changed byte."""
    stamps, streams = _streams(3000)
    bagio.write_streams(tmp_path / 'bag', stamps, streams)
    path = tmp_path / 'bag' / 'bag.mcap'
    chunk = _chunks(path)[0]
    blob = bytearray(path.read_bytes())
    at = blob.index(chunk.data[1000:1032]) + 16
    blob[at] ^= 0x10
    path.write_bytes(bytes(blob))
    with pytest.raises(CRCValidationError):
        _official(path)


def test_rosbags_writer_leaves_crcs_at_zero(tmp_path):
    """Why the project has its own writer: rosbags' gives no reader a way to check a chunk."""
    stamps, streams = _streams(100)
    _by_rosbags_writer(tmp_path / 'theirs', stamps, streams, [])
    chunks = _chunks(tmp_path / 'theirs' / 'theirs.mcap')
    assert chunks and all(c.uncompressed_crc == 0 for c in chunks)


def test_segmented_recorder_segments_carry_crcs(tmp_path):
    """The recorder's per-message path writes CRCs in every segment."""
    clock = iter(np.arange(0, 100, 0.2)).__next__
    stamps, streams = _streams(30)
    with SegmentedBagWriter(tmp_path / 'rec', segment_s=0.5, clock=clock) as writer:
        for topic in streams:
            writer.add_topic(topic, bagio.CONTRACT[topic])
        for k, stamp in enumerate(stamps.tolist()):
            for topic, rec in streams.items():
                writer.write(topic, stamp, rec[k:k + 1].tobytes())
    files = sorted((tmp_path / 'rec').glob('*.mcap'))
    assert len(files) > 3
    for f in files:
        _official(f)
        chunks = _chunks(f)
        assert chunks and all(c.uncompressed_crc != 0 for c in chunks)
    got = _anyreader(tmp_path / 'rec')
    assert len(got) == 60
    assert [t for topic, t, _ in got if topic == STATE] == stamps.tolist()


def test_write_rows_refuses_a_column_of_the_wrong_length(tmp_path):
    """A payload column shorter than the stamps is refused by channel and counts."""
    stamps, streams = _streams(10)
    with mcap_storage.CrcBagWriter(tmp_path / 'bag', version=9,
                                   storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection(STATE, bagio.CONTRACT[STATE], typestore=bagio.typestore())
        rows = streams[STATE].view(np.uint8).reshape(10, -1)
        with pytest.raises(ValueError, match=rf'channel {conn.id}: 9 payloads for 10 stamps'):
            writer.write_rows(stamps, [(conn, rows[:9])])
    assert _anyreader(tmp_path / 'bag') == []


def test_write_streams_on_sqlite3_keeps_the_same_messages(tmp_path):
    """SQLite3 storage (no bulk path) holds the same messages as MCAP."""
    stamps, streams = _streams(50)
    events = _events(stamps)
    bagio.write_streams(tmp_path / 'db', stamps, streams, events=events, storage='sqlite3')
    bagio.write_streams(tmp_path / 'mcap', stamps, streams, events=events)
    assert sorted(_anyreader(tmp_path / 'db')) == sorted(_anyreader(tmp_path / 'mcap'))


def test_chunk_compression_is_refused_by_name(tmp_path):
    """Chunk compression is refused, naming the mode."""
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

    writer = mcap_storage.CrcBagWriter(tmp_path / 'bag', version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with pytest.raises(ValueError, match='compression = STORAGE'):
        writer.open()


def test_header_names_the_writer(tmp_path):
    """The Header record names the writer, which the reader uses to expect CRCs."""
    stamps, streams = _streams(3)
    bagio.write_streams(tmp_path / 'bag', stamps, streams)
    blob = (tmp_path / 'bag' / 'bag.mcap').read_bytes()
    assert blob[:8] == mcap_storage.MAGIC and blob[8] == mcap_storage.OP_HEADER
    (length,) = struct.unpack_from('<Q', blob, 9)
    assert b'furuta_bench mcap_storage' in blob[17:17 + length]
