"""Fast, tolerant reading of rosbag2 bags: whole topics as numpy columns, incomplete bags included.

rosbags' readers yield one message at a time and need a complete bag (metadata.yaml, an MCAP
footer). Scoring a 10 kHz run wants whole columns, and a recorder killed mid-run leaves a bag
without them. This reader

- scans MCAP files record by record (a compiled loop over the bytes; no footer or index needed,
  so a file cut off mid-chunk yields every message before the cut) and SQLite3 files by query;
- gathers each topic's payloads into one byte matrix and views it through the topic's fixed CDR
  layout (:mod:`furuta_bench.cdr`), so decoding costs one numpy gather per topic;
- reports what is wrong (no metadata, recorder not closed, truncated file) as problems instead of
  failing, so the callers can say so in one line and use what is there.
"""

from __future__ import annotations

import dataclasses
import pathlib
import sqlite3
import struct
import zlib

import numpy as np
import yaml

from furuta_friction._jit import njit
from furuta_ros_support import cdr

MCAP_MAGIC = b'\x89MCAP0\r\n'
OP_HEADER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_FOOTER = 0x01, 0x03, 0x04, 0x05, 0x06, 0x02
#: in the Header record of files written by furuta_bench.bags.mcap_storage
WRITER_MARK = b'furuta_bench mcap_storage'
#: how a problem that means damaged (not merely unfinished) data begins
DAMAGED = 'damaged'


class BagError(ValueError):
    """A path that cannot be read as a bag at all; the message names the path and the reason."""


@njit
def _scan_records(buf: np.ndarray, start: int, end: int) -> tuple:
    """Opcodes, body offsets and body lengths of the MCAP records in buf[start:end].

    Stops at the first record that runs past ``end`` (a file cut off mid-record) and returns
    where it stopped.
    """
    n_max = (end - start) // 9 + 1
    ops = np.empty(n_max, np.uint8)
    offs = np.empty(n_max, np.int64)
    lens = np.empty(n_max, np.int64)
    k = 0
    pos = start
    while pos + 9 <= end:
        length = np.int64(0)
        for b in range(8):
            length |= np.int64(buf[pos + 1 + b]) << (8 * b)
        if length < 0 or pos + 9 + length > end:
            break
        ops[k] = buf[pos]
        offs[k] = pos + 9
        lens[k] = length
        k += 1
        pos += 9 + length
    return ops[:k], offs[:k], lens[:k], pos


@njit
def _message_heads(buf: np.ndarray, offs: np.ndarray) -> tuple:
    """Channel id and log time of the MCAP message records whose bodies start at ``offs``."""
    n = len(offs)
    channel = np.empty(n, np.int64)
    log_time = np.empty(n, np.int64)
    for i in range(n):
        o = offs[i]
        channel[i] = np.int64(buf[o]) | (np.int64(buf[o + 1]) << 8)
        t = np.int64(0)
        for b in range(8):
            t |= np.int64(buf[o + 6 + b]) << (8 * b)
        log_time[i] = t
    return channel, log_time


def _string(data: memoryview | bytes, pos: int) -> tuple[str, int]:
    (n,) = struct.unpack_from('<I', data, pos)
    return bytes(data[pos + 4:pos + 4 + n]).decode(), pos + 4 + n


@dataclasses.dataclass
class TopicData:
    """All messages of one topic: log times [ns] and payloads (CDR bytes) in file order."""

    msgtype: str
    log_time_ns: list[np.ndarray] = dataclasses.field(default_factory=list)
    payloads: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = dataclasses.field(default_factory=list)

    @property
    def count(self) -> int:
        """Number of messages."""
        return int(sum(len(t) for t in self.log_time_ns))

    def times(self) -> np.ndarray:
        """Log times [ns], concatenated."""
        return np.concatenate(self.log_time_ns) if self.log_time_ns else np.zeros(0, np.int64)

    def raw(self) -> list[bytes]:
        """Every payload as bytes (slow path: for the few messages of marker topics)."""
        out = []
        for buf, offs, lens in self.payloads:
            out.extend(bytes(buf[o:o + n]) for o, n in zip(offs.tolist(), lens.tolist(), strict=True))
        return out

    def records(self, dtype_for: callable) -> np.ndarray:
        """Decode every payload through a fixed CDR layout in one gather per file and size.

        ``dtype_for(first_payload) -> np.dtype`` gives the layout (it depends on string fields);
        payloads whose size differs from the first of their group are decoded with their own.
        """
        parts = []
        for buf, offs, lens in self.payloads:
            for size in np.unique(lens):
                sel = offs[lens == size]
                dtype = dtype_for(bytes(buf[sel[0]:sel[0] + size]))
                if dtype.itemsize != size:
                    raise BagError(f'payload of {size} bytes does not fit layout of {dtype.itemsize}')
                rows = buf[sel[:, None] + np.arange(size)]
                parts.append((sel, rows.view(dtype).ravel()))
        if not parts:
            return np.zeros(0)
        # one layout: keep file order; several: the stamps order them in the callers
        return np.concatenate([p[1] for p in parts]) if len(parts) > 1 else parts[0][1]


@dataclasses.dataclass
class Bag:
    """What was read from one bag directory (or one storage file)."""

    path: pathlib.Path
    topics: dict[str, TopicData]
    problems: list[str]
    custom_data: dict[str, str]
    metadata_count: int | None
    #: log-time ranges [ns] of data found damaged and skipped (a CRC that failed, a SQLite error)
    damaged_ns: list[tuple[int, int]] = dataclasses.field(default_factory=list)
    #: messages per topic as metadata.yaml lists them ({} without metadata)
    metadata_topic_counts: dict[str, int] = dataclasses.field(default_factory=dict)

    @property
    def complete(self) -> bool:
        """True when nothing suggests that messages are missing."""
        return not self.problems

    def count(self) -> int:
        """Messages read."""
        return sum(t.count for t in self.topics.values())


def _read_mcap(path: pathlib.Path, topics: dict[str, TopicData], problems: list[str],
               wanted: set[str] | None, damaged_ns: list[tuple[int, int]]) -> None:
    data = np.fromfile(path, dtype=np.uint8)
    if len(data) < len(MCAP_MAGIC) and MCAP_MAGIC.startswith(data.tobytes()):
        problems.append(f'{path.name}: empty (nothing reached the file before the recorder stopped)')
        return
    if data[:8].tobytes() != MCAP_MAGIC:
        raise BagError(f'{path}: not an MCAP file (bad magic)')
    ops, offs, lens, stop = _scan_records(data, 8, len(data))
    channels: dict[int, tuple[str, str]] = {}
    schemas: dict[int, str] = {}
    footer = False
    damaged: list[tuple[str, str, int]] = []  # where, why, how many spans were read before it
    spans: list[tuple[int, int]] = []  # log-time span of each verified run of messages, file order
    # A file from the project's writer, or any file with chunk CRCs, has every message in a CRC'd
    # chunk: there a zero CRC or a message outside a chunk is damage, not an older writer.
    verified_writer = (len(ops) > 0 and ops[0] == OP_HEADER
                       and WRITER_MARK in data[offs[0]:offs[0] + lens[0]].tobytes()) or any(
        n >= 28 and struct.unpack_from('<I', data, o + 24)[0] != 0
        for o, n in zip(offs[ops == OP_CHUNK].tolist(), lens[ops == OP_CHUNK].tolist(), strict=True))

    def take(buf: np.ndarray, r_ops: np.ndarray, r_offs: np.ndarray, r_lens: np.ndarray) -> None:
        meta = np.flatnonzero((r_ops == OP_SCHEMA) | (r_ops == OP_CHANNEL))
        view = memoryview(buf)
        for i in meta.tolist():
            o, end = int(r_offs[i]), int(r_offs[i] + r_lens[i])
            try:
                if r_ops[i] == OP_SCHEMA:
                    (sid,) = struct.unpack_from('<H', view[:end], o)
                    schemas[sid] = _string(view[:end], o + 2)[0]
                else:
                    cid, sid = struct.unpack_from('<HH', view[:end], o)
                    channels[cid] = (_string(view[:end], o + 4)[0], schemas.get(sid, ''))
            except (struct.error, UnicodeDecodeError):
                damaged.append((f'{path.name}: the record at byte {o - 9}', 'does not parse', len(spans)))
        msg = (r_ops == OP_MESSAGE) & (r_lens >= 22)
        if ((r_ops == OP_MESSAGE) & (r_lens < 22)).any():
            damaged.append((f'{path.name}: a message record', 'is shorter than its header', len(spans)))
        if not msg.any():
            return
        m_offs, m_lens = r_offs[msg], r_lens[msg]
        cid, log_time = _message_heads(buf, m_offs)
        spans.append((int(log_time.min()), int(log_time.max())))
        for c in np.unique(cid).tolist():
            if c not in channels:
                problems.append(f'{path.name}: messages on unknown channel {c} skipped')
                continue
            topic, msgtype = channels[c]
            if wanted is not None and topic not in wanted:
                continue
            sel = cid == c
            td = topics.setdefault(topic, TopicData(msgtype))
            td.log_time_ns.append(log_time[sel])
            td.payloads.append((buf, m_offs[sel] + 22, m_lens[sel] - 22))

    def chunk(o: int, available: int) -> None:
        where = f'{path.name}: the chunk at byte {o - 9}'
        if o + 32 > available:
            damaged.append((where, 'is shorter than its header', len(spans)))
            return
        (crc, comp_len) = struct.unpack_from('<II', data, o + 24)
        if o + 32 + comp_len + 8 > available:
            damaged.append((where, 'its header runs past the record', len(spans)))
            return
        try:
            compression = bytes(data[o + 32:o + 32 + comp_len]).decode()
        except UnicodeDecodeError:
            compression = '?'
        body = o + 32 + comp_len + 8
        (size,) = struct.unpack_from('<Q', data, o + 32 + comp_len)
        whole = body + size <= available
        if compression == '':
            buf, b0 = data, body
            size = min(size, available - body)
        elif whole:
            try:
                buf, b0 = _decompress(compression, bytes(data[body:body + size]), path), 0
            except BagError:
                raise
            except Exception as exc:  # noqa: BLE001 (any decoder error means a damaged chunk)
                damaged.append((where, f'does not decompress ({exc})', len(spans)))
                return
            size = len(buf)
        else:
            return  # a compressed chunk cut off cannot be decompressed
        if crc and whole:
            got = zlib.crc32(memoryview(buf)[b0:b0 + size])
            if got != crc:
                damaged.append((where, f'fails its CRC (recorded {crc:#010x}, computed {got:#010x})',
                                len(spans)))
                return
        elif not crc and whole and verified_writer:
            damaged.append((where, 'has no CRC, which this writer always records', len(spans)))
            return
        r_ops, r_offs, r_lens, r_stop = _scan_records(buf, b0, b0 + size)
        if r_stop != b0 + size:
            problems.append(f'{path.name}: a chunk ends mid-record')
        take(buf, r_ops, r_offs, r_lens)

    summary = _verified_summary(data)
    if summary == 'damaged':
        problems.append(f'{DAMAGED}: {path.name}: the summary fails its CRC (not used: every message '
                        'is read from the chunks)')
    elif summary is not None:  # channels from the summary: a damaged first chunk orphans nothing
        s_ops, s_offs, s_lens, _ = _scan_records(data, *summary)
        keep = (s_ops == OP_SCHEMA) | (s_ops == OP_CHANNEL)
        take(data, s_ops[keep], s_offs[keep], s_lens[keep])
    for op, o, n in zip(ops.tolist(), offs.tolist(), lens.tolist(), strict=True):
        if op == OP_CHUNK:
            chunk(o, o + n)
        elif op == OP_MESSAGE and verified_writer:  # this writer puts every message in a chunk
            damaged.append((f'{path.name}: the record at byte {o - 9}',
                            'is a message outside any chunk, which this writer never writes', len(spans)))
        elif op in (OP_SCHEMA, OP_CHANNEL, OP_MESSAGE):
            take(data, np.array([op], np.uint8), np.array([o]), np.array([n]))
        elif op == OP_FOOTER:
            footer = True
    if stop < len(data) and data[stop] == OP_CHUNK and len(data) - stop > 9 + 40:
        chunk(stop + 9, len(data))  # the chunk being written when the file was cut off
    if stop < len(data) - 8 and data[-8:].tobytes() == MCAP_MAGIC:
        # a file that was closed (it ends in the magic) but whose records stop making sense
        damaged.append((f'{path.name}: the record at byte {stop}',
                        f'does not frame (the records after it, to byte {len(data)}, are unreadable)',
                        len(spans)))
    if not footer:
        problems.append(f'{path.name}: no MCAP footer (file not closed; read up to byte {stop} '
                        f'of {len(data)})')
    for where, why, before in damaged:
        # what the skipped bytes held in time lies between the verified messages around them (the
        # writers write in log-time order); the chunk's own time fields have no CRC to trust
        lo = max((s[1] for s in spans[:before]), default=0)
        hi = min((s[0] for s in spans[before:]), default=2 ** 63 - 1)
        problems.append(f'{DAMAGED}: {where} {why}; its messages skipped')
        damaged_ns.append((lo, hi))


def _verified_summary(data: np.ndarray) -> tuple[int, int] | str | None:
    """(start, end) of the summary's records when the footer's summary CRC checks out.

    ``'damaged'`` when it fails, None when the file has no footer or no summary CRC.
    """
    footer = len(data) - 8 - 29  # Footer record: opcode, length, 20 bytes of fields; then the magic
    if footer < 8 or data[footer] != OP_FOOTER or data[-8:].tobytes() != MCAP_MAGIC:
        return None
    summary_start, _, crc = struct.unpack_from('<QQI', data, footer + 9)
    if crc == 0 or not 8 <= summary_start <= footer:
        return None
    if zlib.crc32(memoryview(data)[summary_start:footer + 9 + 16]) != crc:
        return 'damaged'
    return summary_start, footer


def _decompress(compression: str, blob: bytes, path: pathlib.Path) -> np.ndarray:
    if compression == 'zstd':
        try:
            from compression import zstd
        except ImportError:  # Python < 3.14: the backport rosbags depends on
            from backports import zstd
        return np.frombuffer(zstd.decompress(blob), np.uint8)
    if compression == 'lz4':
        from lz4.frame import decompress
        return np.frombuffer(decompress(blob), np.uint8)
    raise BagError(f'{path}: unsupported MCAP chunk compression {compression!r}')


def _read_sqlite3(path: pathlib.Path, topics: dict[str, TopicData], problems: list[str],
                  wanted: set[str] | None, damaged_ns: list[tuple[int, int]]) -> None:
    """SQLite3 keeps no checksums: a damaged page is found only where SQLite trips over it."""
    try:
        con = sqlite3.connect(f'file:{path}?mode=ro', uri=True)
        rows = con.execute('SELECT id, name, type FROM topics').fetchall()
    except sqlite3.DatabaseError as exc:
        raise BagError(f'{path}: not a readable SQLite3 bag ({exc})') from exc
    try:
        _read_sqlite3_topics(con, rows, topics, wanted)
    except sqlite3.DatabaseError as exc:
        problems.append(f'{DAMAGED}: {path.name}: SQLite3 reports {exc}; the messages after it skipped')
        damaged_ns.append((0, 2 ** 63 - 1))  # where in time cannot be told
    finally:
        con.close()


def _read_sqlite3_topics(con: sqlite3.Connection, rows: list, topics: dict[str, TopicData],
                         wanted: set[str] | None) -> None:
    for tid, name, msgtype in rows:
        if wanted is not None and name not in wanted:
            continue
        got = con.execute('SELECT timestamp, data FROM messages WHERE topic_id = ? ORDER BY id',
                          (tid,)).fetchall()
        if not got:
            topics.setdefault(name, TopicData(msgtype))
            continue
        stamps = np.fromiter((r[0] for r in got), np.int64, len(got))
        lens = np.fromiter((len(r[1]) for r in got), np.int64, len(got))
        buf = np.frombuffer(b''.join(r[1] for r in got), np.uint8)
        offs = np.concatenate([[0], np.cumsum(lens)[:-1]])
        td = topics.setdefault(name, TopicData(msgtype))
        td.log_time_ns.append(stamps)
        td.payloads.append((buf, offs, lens))


def storage_files(path: pathlib.Path) -> tuple[list[pathlib.Path], dict, list[str]]:
    """The storage files of a bag, its metadata (or {}) and problems found on the way."""
    problems: list[str] = []
    if path.is_file():
        return [path], {}, [f'{path.name}: a storage file without its bag directory']
    if not path.is_dir():
        raise BagError(f'{path}: no such bag directory')
    meta_path = path / 'metadata.yaml'
    meta: dict = {}
    if meta_path.exists():
        try:
            meta = (yaml.safe_load(meta_path.read_text()) or {}).get('rosbag2_bagfile_information', {})
        except yaml.YAMLError as exc:
            problems.append(f'metadata.yaml unreadable ({str(exc).splitlines()[0]})')
    found = sorted(p for p in path.rglob('*') if p.suffix in ('.mcap', '.db3') and p.is_file())
    if not meta:
        if not found:
            raise BagError(f'{path}: not a rosbag2 bag (no metadata.yaml, no .mcap or .db3 files)')
        if not problems:
            problems.append('no metadata.yaml (the recorder did not close the bag)')
        return found, {}, problems
    listed = [path / p for p in meta.get('relative_file_paths', [])]
    missing = [p.name for p in listed if not p.exists()]
    if missing:
        problems.append(f'files listed in metadata.yaml are missing: {", ".join(missing)}')
    extra = [p for p in found if p not in listed]
    if extra:
        problems.append(f'{len(extra)} storage file(s) not in metadata.yaml (unfinished segment: '
                        f'{", ".join(p.relative_to(path).as_posix() for p in extra)})')
    custom = meta.get('custom_data') or {}
    if custom.get('furuta.recording') == 'open':
        problems.append('the recorder did not close the bag (killed or crashed)')
    return [p for p in listed if p.exists()] + extra, meta, problems


def read_bag(path: str | pathlib.Path, topics: list[str] | None = None) -> Bag:
    """Read a bag directory (complete or not) into per-topic columns.

    Raises :class:`BagError` only when nothing at ``path`` can be read as a bag; every lesser
    problem is listed in ``Bag.problems``.
    """
    path = pathlib.Path(path)
    files, meta, problems = storage_files(path)
    wanted = set(topics) if topics is not None else None
    out: dict[str, TopicData] = {}
    failures = []
    damaged_ns: list[tuple[int, int]] = []
    for f in files:
        try:
            (_read_mcap if f.suffix == '.mcap' else _read_sqlite3)(f, out, problems, wanted, damaged_ns)
        except BagError as exc:
            failures.append(str(exc))
    if failures and len(failures) == len(files):
        raise BagError('; '.join(failures))
    problems.extend(failures)
    custom = {str(k): str(v) for k, v in (meta.get('custom_data') or {}).items()}
    listed = {}
    for entry in meta.get('topics_with_message_count') or []:
        try:
            listed[str(entry['topic_metadata']['name'])] = int(entry['message_count'])
        except (KeyError, TypeError, ValueError):
            problems.append(f'metadata.yaml: a topic entry without name or count ({entry!r:.80})')
    return Bag(path, out, problems, custom, meta.get('message_count'), damaged_ns, listed)


def _header_dtype_for(make: callable) -> callable:
    """Layout factory reading the header's frame_id from the first payload."""
    def dtype_for(payload: bytes) -> np.dtype:
        (n,) = struct.unpack_from('<I', payload, 12)
        return make(payload[16:16 + n - 1].decode(errors='replace'), payload, 16 + n)
    return dtype_for


def stamps_ns(rec: np.ndarray) -> np.ndarray:
    """Header stamps [ns] of decoded records."""
    return rec['sec'].astype(np.int64) * 1_000_000_000 + rec['nanosec'].astype(np.int64)


def furuta_states(td: TopicData) -> tuple[np.ndarray, np.ndarray]:
    """(stamps [ns], states (n, 4)) of a FurutaState topic, sorted by stamp."""
    rec = td.records(_header_dtype_for(lambda frame, _p, _e: cdr.furuta_state_dtype(frame)))
    if len(rec) == 0:
        return np.zeros(0, np.int64), np.zeros((0, 4))
    t = stamps_ns(rec)
    x = np.stack([rec[k] for k in ('phi', 'phi_dot', 'theta', 'theta_dot')], axis=1)
    order = np.argsort(t, kind='stable')
    return t[order], x[order]


def wrench_torques(td: TopicData) -> tuple[np.ndarray, np.ndarray]:
    """(stamps [ns], torque.z [Nm]) of a WrenchStamped topic, sorted by stamp."""
    rec = td.records(_header_dtype_for(lambda frame, _p, _e: cdr.wrench_stamped_dtype(frame)))
    if len(rec) == 0:
        return np.zeros(0, np.int64), np.zeros(0)
    t = stamps_ns(rec)
    order = np.argsort(t, kind='stable')
    return t[order], np.asarray(rec['torque_z'])[order]


def friction_estimates(td: TopicData) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(stamps [ns], torque [Nm], model name per message) of a FrictionEstimate topic."""
    def make(frame: str, payload: bytes, end: int) -> np.dtype:
        start = 4 + (end - 4 + 3) // 4 * 4  # the model string is 4-aligned in CDR offsets
        (n,) = struct.unpack_from('<I', payload, start)
        return cdr.friction_estimate_dtype(payload[start + 4:start + 4 + n - 1].decode(), frame)
    rec = td.records(_header_dtype_for(make))
    if len(rec) == 0:
        return np.zeros(0, np.int64), np.zeros(0), np.zeros(0, dtype=object)
    t = stamps_ns(rec)
    order = np.argsort(t, kind='stable')
    models = np.char.decode(np.asarray(rec['model_chars']), errors='replace').astype(object)
    return t[order], np.asarray(rec['torque'])[order], models[order]
