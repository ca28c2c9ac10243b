"""An MCAP storage writer for rosbags' ``Writer`` that records every CRC the format has.

rosbags' own MCAP writer leaves the chunk CRCs, the data-section CRC and the summary CRC at 0
("not computed" in the MCAP specification), so no reader can tell a damaged chunk from a whole
one. This writer produces the same records (schemas and channels in the first chunk and again in
the summary, one message index per channel and chunk, chunk / metadata / statistics indexes,
summary offsets) and fills in

- each Chunk's ``uncompressed_crc``: CRC-32 of the chunk's records;
- DataEnd's ``data_section_crc``: CRC-32 of every byte from the magic up to DataEnd;
- the Footer's ``summary_crc``: CRC-32 from the summary's start through the footer's
  ``summary_offset_start``.

It also writes fixed-size messages in bulk (:meth:`CrcMcapStorage.write_rows`): a lockstep tape
of 140 000 messages is laid out by numpy in one pass instead of one Python call per message.

Record layouts follow the MCAP specification (mcap.dev/spec, format version 0).
"""

from __future__ import annotations

import struct
import zlib
from collections import defaultdict
from importlib.metadata import version
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from rosbags.interfaces import MessageDefinitionFormat
from rosbags.rosbag2 import StoragePlugin, Writer

if TYPE_CHECKING:
    from rosbags.interfaces import Connection
    from rosbags.rosbag2.enums import CompressionMode

MAGIC = b'\x89MCAP0\r\n'
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE = 0x01, 0x02, 0x03, 0x04, 0x05
OP_CHUNK, OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_STATISTICS = 0x06, 0x07, 0x08, 0x0B
OP_METADATA, OP_METADATA_INDEX, OP_SUMMARY_OFFSET, OP_DATA_END = 0x0C, 0x0D, 0x0E, 0x0F
#: a chunk is closed once its records pass this size (rosbags' writer uses the same)
CHUNK_BYTES = 1 << 20
#: opcode, record length, channel id, sequence, log time, publish time
_MESSAGE_HEAD = struct.Struct('<BQHIQQ')
_MESSAGE_HEAD_BYTES = _MESSAGE_HEAD.size  # 31: 9 of record framing, 22 of message fields


def _string(text: str) -> bytes:
    data = text.encode()
    return struct.pack('<I', len(data)) + data


def _string_map(pairs: dict[str, str]) -> bytes:
    body = b''.join(_string(k) + _string(v) for k, v in pairs.items())
    return struct.pack('<I', len(body)) + body


def _record(opcode: int, body: bytes) -> bytes:
    return struct.pack('<BQ', opcode, len(body)) + body


def message_row_dtype(payload_sizes: list[int]) -> np.dtype:
    """Packed layout of one row of message records, one per payload size, back to back."""
    fields: list[tuple] = []
    for j, n in enumerate(payload_sizes):
        fields += [(f'op{j}', 'u1'), (f'len{j}', '<u8'), (f'ch{j}', '<u2'), (f'seq{j}', '<u4'),
                   (f'log{j}', '<i8'), (f'pub{j}', '<i8'), (f'data{j}', 'u1', (n,))]
    return np.dtype(fields)


class CrcMcapStorage:
    """rosbags ``StorageWriter`` for MCAP with chunk, data-section and summary CRCs.

    Parameters
    ----------
    path : the bag directory (rosbags' Writer creates it); the file is ``<name>.mcap`` in it.
    compression : rosbags' compression mode; only ``NONE`` and ``MESSAGE`` (done by the Writer)
        are supported here, since the project writes uncompressed chunks.
    """

    def __init__(self, path: Path, compression: CompressionMode) -> None:
        if compression.name == 'STORAGE':
            raise ValueError(f'compression = {compression.name}: chunk compression is not supported '
                             'by the CRC MCAP writer (use NONE)')
        self.path = path / f'{path.name}.mcap'
        self._file = self.path.open('xb')
        self._crc = 0  # running CRC-32 of the data section
        self._offset = 0
        self._emit(MAGIC + _record(OP_HEADER, _string('ros2') + _string(
            f'furuta_bench mcap_storage, rosbags-{version("rosbags")}')))
        self._schemas: list[bytes] = []
        self._schema_ids: dict[str, int] = {}
        self._channels: list[bytes] = []
        self._chunk_indexes: list[bytes] = []
        self._channel_counts: dict[int, int] = {}
        self._start_ns, self._end_ns = 2 ** 63 - 1, 0
        self._new_chunk()

    # -- rosbags' StorageWriter protocol ----------------------------------------------------------

    def add_msgtype(self, connection: Connection) -> None:
        """Register the connection's message type as a Schema record."""
        sid = len(self._schemas) + 1
        encoding = 'ros2msg' if connection.msgdef.format == MessageDefinitionFormat.MSG else 'ros2idl'
        data = connection.msgdef.data.encode()
        record = _record(OP_SCHEMA, struct.pack('<H', sid) + _string(connection.msgtype)
                         + _string(encoding) + struct.pack('<I', len(data)) + data)
        self._schemas.append(record)
        self._schema_ids[connection.msgtype] = sid
        self._append(record)

    def add_connection(self, connection: Connection, offered_qos_profiles: str) -> None:
        """Register a connection as a Channel record (rosbag2's QoS metadata)."""
        record = _record(OP_CHANNEL, struct.pack('<HH', connection.id,
                                                 self._schema_ids[connection.msgtype])
                         + _string(connection.topic)
                         + _string(connection.ext.serialization_format)
                         + _string_map({'offered_qos_profiles': offered_qos_profiles}))
        self._channels.append(record)
        self._channel_counts[connection.id] = 0
        self._append(record)

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        """Write one message (log time = publish time = ``timestamp`` [ns])."""
        cid = connection.id
        self._index[cid].append((timestamp, self._size))
        self._append(_MESSAGE_HEAD.pack(OP_MESSAGE, 22 + len(data), cid, 0, timestamp, timestamp))
        self._append(data)
        self._note(cid, 1, timestamp, timestamp)
        if self._size > CHUNK_BYTES:
            self._close_chunk()

    def close(self, version: int, metadata: str) -> None:  # noqa: ARG002 (protocol signature)
        """Write the last chunk, DataEnd, the summary and the footer; close the file."""
        if self._size:
            self._close_chunk()
        metadata_start = self._offset
        self._emit(_record(OP_METADATA, _string('rosbag2') + _string_map({'serialized_metadata': metadata})))
        metadata_end = self._offset
        self._emit(_record(OP_DATA_END, struct.pack('<I', self._crc)))

        summary_start = self._offset
        self._crc = 0  # from here on: the summary's CRC
        groups = []
        for opcode, records in ((OP_SCHEMA, self._schemas), (OP_CHANNEL, self._channels),
                                (OP_CHUNK_INDEX, self._chunk_indexes)):
            start = self._offset
            for record in records:
                self._emit(record)
            if records:
                groups.append((opcode, start, self._offset - start))
        start = self._offset
        self._emit(_record(OP_METADATA_INDEX, struct.pack('<QQ', metadata_start,
                                                          metadata_end - metadata_start)
                           + _string('rosbag2')))
        groups.append((OP_METADATA_INDEX, start, self._offset - start))
        start = self._offset
        counts = b''.join(struct.pack('<HQ', cid, n) for cid, n in sorted(self._channel_counts.items()))
        start_ns = self._start_ns if sum(self._channel_counts.values()) else 0
        self._emit(_record(OP_STATISTICS, struct.pack(
            '<QHIIIIQQI', sum(self._channel_counts.values()), len(self._schemas), len(self._channels),
            0, 1, len(self._chunk_indexes), start_ns, self._end_ns, len(counts)) + counts))
        groups.append((OP_STATISTICS, start, self._offset - start))
        summary_offset_start = self._offset
        for opcode, start, length in groups:
            self._emit(_record(OP_SUMMARY_OFFSET, struct.pack('<BQQ', opcode, start, length)))
        footer_head = struct.pack('<BQQQ', OP_FOOTER, 20, summary_start, summary_offset_start)
        self._emit(footer_head)
        self._emit(struct.pack('<I', self._crc) + MAGIC)
        self._file.close()

    def abort(self) -> None:
        """Close the file as it is (no summary): readers see an unclosed recording."""
        self._file.close()

    # -- bulk ------------------------------------------------------------------------------------

    def write_rows(self, stamps_ns: np.ndarray, columns: list[tuple[int, np.ndarray]]) -> None:
        """Write one message per stamp on each channel, the channels of a stamp back to back.

        ``columns`` holds (channel id, payloads as a (n, size) uint8 array) in the order their
        messages follow each other within a stamp; ``stamps_ns`` must not decrease.
        """
        stamps = np.asarray(stamps_ns, np.int64)
        n = len(stamps)
        if n == 0:
            return
        sizes = [int(p.shape[1]) for _, p in columns]
        for cid, payloads in columns:
            if payloads.shape[0] != n:
                raise ValueError(f'channel {cid}: {payloads.shape[0]} payloads for {n} stamps')
        dtype = message_row_dtype(sizes)
        row_bytes = dtype.itemsize
        field_offsets = [dtype.fields[f'op{j}'][1] for j in range(len(columns))]
        k = 0
        while k < n:
            room = max(1, (CHUNK_BYTES - self._size) // row_bytes + 1)
            block = slice(k, min(n, k + room))
            t = stamps[block]
            rows = np.empty(len(t), dtype)
            for j, ((cid, payloads), size) in enumerate(zip(columns, sizes, strict=True)):
                rows[f'op{j}'], rows[f'len{j}'], rows[f'ch{j}'] = OP_MESSAGE, 22 + size, cid
                rows[f'seq{j}'] = 0
                rows[f'log{j}'] = rows[f'pub{j}'] = t
                rows[f'data{j}'] = payloads[block]
                offsets = self._size + field_offsets[j] + row_bytes * np.arange(len(t), dtype=np.int64)
                self._index_blocks[cid].append(np.stack([t, offsets], axis=1))
                self._note(cid, len(t), int(t.min()), int(t.max()))
            self._append(rows.tobytes())
            k = block.stop
            if self._size > CHUNK_BYTES:
                self._close_chunk()

    # -- chunks ----------------------------------------------------------------------------------

    def _emit(self, data: bytes) -> None:
        self._file.write(data)
        self._crc = zlib.crc32(data, self._crc)
        self._offset += len(data)

    def _append(self, data: bytes | memoryview) -> None:
        self._pieces.append(data)
        self._size += len(data)

    def _note(self, cid: int, count: int, first_ns: int, last_ns: int) -> None:
        self._channel_counts[cid] += count
        self._chunk_messages += count
        self._chunk_start_ns = min(self._chunk_start_ns, first_ns)
        self._chunk_end_ns = max(self._chunk_end_ns, last_ns)

    def _new_chunk(self) -> None:
        self._pieces: list[bytes | memoryview] = []
        self._size = 0
        self._index: defaultdict[int, list[tuple[int, int]]] = defaultdict(list)
        self._index_blocks: defaultdict[int, list[np.ndarray]] = defaultdict(list)
        self._chunk_start_ns, self._chunk_end_ns = 2 ** 63 - 1, 0
        self._chunk_messages = 0

    def _close_chunk(self) -> None:
        body = b''.join(self._pieces)
        has_messages = self._chunk_messages > 0
        start_ns, end_ns = (self._chunk_start_ns, self._chunk_end_ns) if has_messages else (0, 0)
        chunk_start = self._offset
        self._emit(_record(OP_CHUNK, struct.pack('<QQQI', start_ns, end_ns, len(body), zlib.crc32(body))
                           + _string('') + struct.pack('<Q', len(body)) + body))
        chunk_end = self._offset
        index_offsets = []
        for cid in sorted(set(self._index) | set(self._index_blocks)):
            blocks = list(self._index_blocks[cid])
            if self._index[cid]:
                blocks.append(np.array(self._index[cid], np.int64))
            if not blocks:
                continue
            entries = np.concatenate(blocks)
            entries = entries[np.lexsort((entries[:, 1], entries[:, 0]))].astype('<u8')  # by time
            index_offsets.append((cid, self._offset))
            self._emit(_record(OP_MESSAGE_INDEX, struct.pack('<HI', cid, entries.nbytes)
                               + entries.tobytes()))
        offsets = b''.join(struct.pack('<HQ', cid, off) for cid, off in index_offsets)
        self._chunk_indexes.append(_record(OP_CHUNK_INDEX, struct.pack(
            '<QQQQI', start_ns, end_ns, chunk_start, chunk_end - chunk_start, len(offsets)) + offsets
            + struct.pack('<Q', self._offset - chunk_end) + _string('')
            + struct.pack('<QQ', len(body), len(body))))
        self._start_ns = min(self._start_ns, start_ns) if has_messages else self._start_ns
        self._end_ns = max(self._end_ns, end_ns)
        self._new_chunk()


class CrcBagWriter(Writer):
    """rosbags' rosbag2 ``Writer`` whose MCAP storage is :class:`CrcMcapStorage`.

    Adds :meth:`write_rows`, the bulk path for fixed-size messages, which keeps the Writer's
    per-connection counts and time range (written to metadata.yaml at close) as ``write`` does.
    """

    STORAGE_PLUGINS = {**Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: CrcMcapStorage}

    def write_rows(self, stamps_ns: np.ndarray, columns: list[tuple[Connection, np.ndarray]]) -> None:
        """Write one message per stamp on each connection (payloads as (n, size) uint8 arrays).

        On SQLite3 storage (no bulk path) the messages go through ``write`` one by one.
        """
        stamps = np.asarray(stamps_ns, np.int64)
        if len(stamps) == 0:
            return
        if not isinstance(self.storage, CrcMcapStorage):
            for k, stamp in enumerate(stamps.tolist()):
                for connection, payloads in columns:
                    self.write(connection, stamp, payloads[k].tobytes())
            return
        for connection, _ in columns:
            if connection not in self.connections:
                raise ValueError(f'connection {connection.topic!r}: not added to this writer')
        self.storage.write_rows(stamps, [(c.id, np.ascontiguousarray(p)) for c, p in columns])
        for connection, _ in columns:
            self.counts[connection.id] += len(stamps)
        self.min_timestamp = min(self.min_timestamp, int(stamps.min()))
        self.max_timestamp = max(self.max_timestamp, int(stamps.max()))
