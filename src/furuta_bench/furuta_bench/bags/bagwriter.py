"""A crash-safe rosbag2 writer: the bag is committed in short segments, each a complete file.

rosbags' writers make a bag readable only at close (the SQLite3 writer commits once, the MCAP
writer writes its summary and footer last, and metadata.yaml comes after both), so a recorder
killed mid-run leaves nothing a reader accepts. This writer uses rosbag2's own split-bag layout
instead: every ``segment_s`` seconds (wall time) it closes the current storage file, moves it next
to the others and rewrites ``metadata.yaml`` atomically (write, then rename) to list it. After a
SIGKILL every committed segment is a complete file listed in a valid metadata.yaml, so rosbags'
AnyReader and ``ros2 bag`` read all but the last ``segment_s`` seconds; the unfinished segment
stays in its ``*.open`` directory, where :mod:`furuta_bench.bags.bagread` still recovers what it can.

``custom_data['furuta.recording']`` is ``open`` until :meth:`SegmentedBagWriter.close` sets it
to ``closed``; ``furuta bag info`` reports a bag left ``open`` as incomplete.
"""

from __future__ import annotations

import json
import os
import pathlib
import shutil
import time
from collections.abc import Callable

import yaml

from furuta_bench.bags.bagio import STORAGES, typestore
from furuta_bench.bags.mcap_storage import CrcBagWriter

SUFFIX = {'mcap': '.mcap', 'sqlite3': '.db3'}
#: the two lists of metadata.yaml that grow with every segment (kept as text, see _merge)
_LISTS = ('relative_file_paths', 'files')
#: libyaml's loader and dumper where PyYAML has them: a commit every half second rewrites
#: metadata.yaml, and the pure-Python dumper made that as costly as writing the messages
_LOADER = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)
_DUMPER = getattr(yaml, 'CSafeDumper', yaml.SafeDumper)


def _load(text: str) -> dict:
    return yaml.load(text, Loader=_LOADER)  # noqa: S506 (a safe loader)


def _dump(doc: dict, **kwargs: object) -> str:
    return yaml.dump(doc, Dumper=_DUMPER, **kwargs)


class SegmentedBagWriter:
    """Write a rosbag2 bag as a sequence of committed segments.

    Parameters
    ----------
    path : path of the bag directory; must not exist.
    storage : ``'mcap'`` (default) or ``'sqlite3'``.
    segment_s : wall time after which the current segment is committed [s]; the most a SIGKILL
        can lose.
    custom_data : extra ``custom_data`` entries of metadata.yaml.
    clock : monotonic wall clock [s] (injectable for tests).
    """

    def __init__(self, path: str | pathlib.Path, *, storage: str = 'mcap', segment_s: float = 0.5,
                 custom_data: dict[str, str] | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if storage not in STORAGES:
            raise ValueError(f'storage = {storage!r}: must be one of {", ".join(STORAGES)}')
        if not segment_s > 0:
            raise ValueError(f'segment_s = {segment_s!r}: must be > 0')
        self.path = pathlib.Path(path)
        if self.path.exists():
            raise FileExistsError(f'{self.path}: exists; the recorder never overwrites a bag')
        self.path.mkdir(parents=True)
        self.storage = storage
        self.segment_s = float(segment_s)
        self.custom_data = dict(custom_data or {})
        self._clock = clock
        self._topics: dict[str, str] = {}
        self._writer: CrcBagWriter | None = None
        self._connections: dict[str, object] = {}
        self._segment_dir: pathlib.Path | None = None
        self._segment_count = 0
        self._segment_opened = 0.0
        self._segment_messages = 0
        self._closing: pathlib.Path | None = None  # a segment closed but not yet listed
        self._meta: dict = {}  # metadata.yaml but for its two lists, which grow a line a segment:
        # relative_file_paths and files as YAML lines, ASCII bytes: an hour of 0.5 s segments
        # (7200) kept in the recorder's memory takes 1.4 MB so, against 4.1 MB as a str per line
        self._path_lines = bytearray()
        self._file_lines = bytearray()
        self.closed = False
        self._write_metadata('open')

    # -- public ----------------------------------------------------------------------------------

    def add_topic(self, topic: str, msgtype: str) -> None:
        """Register a topic; its type must be known to the typestore (the contract's are)."""
        if topic in self._topics:
            if self._topics[topic] != msgtype:
                raise ValueError(f'topic {topic!r}: already recorded as {self._topics[topic]}, '
                                 f'not {msgtype}')
            return
        if msgtype not in typestore().types:
            raise ValueError(f'topic {topic!r}: type {msgtype!r} is not in the typestore')
        self._topics[topic] = msgtype
        if self._writer is not None:
            self._connect(topic, msgtype)

    def write(self, topic: str, stamp_ns: int, data: bytes | memoryview) -> None:
        """Write one serialised message (CDR) with its log time [ns]."""
        if self.closed:
            raise RuntimeError(f'{self.path}: writer is closed')
        if self._writer is None:
            self._open_segment()
        self._writer.write(self._connections[topic], int(stamp_ns), data)
        self._segment_messages += 1
        self.maybe_commit()

    def maybe_commit(self) -> bool:
        """Commit the current segment if it is older than ``segment_s``; True when committed."""
        if self._writer is not None and self._clock() - self._segment_opened >= self.segment_s:
            self.commit()
            return True
        return False

    def commit(self) -> None:
        """Close the current segment and list it in metadata.yaml (no-op without messages)."""
        if self._writer is None or self._segment_messages == 0:
            return
        self._close_segment()
        self._write_metadata('open')

    def close(self) -> None:
        """Commit what is pending and mark the bag closed."""
        if self.closed:
            return
        if self._closing is not None:  # a commit was interrupted (SIGINT in a callback): finish it
            self._list_segment()
        if self._writer is not None and self._segment_messages:
            self._close_segment()
        elif self._writer is not None:
            self._writer.close()
            shutil.rmtree(self._segment_dir)
            self._writer = None
        self.closed = True
        self._write_metadata('closed')

    def __enter__(self) -> SegmentedBagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- segments --------------------------------------------------------------------------------

    def _connect(self, topic: str, msgtype: str) -> None:
        self._connections[topic] = self._writer.add_connection(topic, msgtype, typestore=typestore())

    def _open_segment(self) -> None:
        name = f'{self.path.name}_{self._segment_count}'
        self._segment_dir = self.path / f'{name}.open'
        self._writer = CrcBagWriter(self._segment_dir, version=9, storage_plugin=STORAGES[self.storage])
        for key, value in self.custom_data.items():
            self._writer.set_custom_data(key, value)
        self._writer.open()
        self._connections = {}
        for topic, msgtype in self._topics.items():
            self._connect(topic, msgtype)
        self._segment_opened = self._clock()
        self._segment_messages = 0

    def _close_segment(self) -> None:
        self._writer.close()
        self._writer = None
        self._closing = self._segment_dir
        self._list_segment()

    def _list_segment(self) -> None:
        """Move the closed segment's file into the bag and list it; safe to call again if interrupted.

        A SIGINT reaches the recorder as KeyboardInterrupt wherever its callback is, also here:
        :meth:`close` then calls this again, and each step checks what is already done.
        """
        seg_dir = self._closing
        meta_path = seg_dir / 'metadata.yaml'
        if meta_path.exists():
            seg = _load(meta_path.read_text())['rosbag2_bagfile_information']
            (seg_dir / 'segment.yaml').write_text(_dump(seg))
            meta_path.unlink()
        seg = _load((seg_dir / 'segment.yaml').read_text())
        src = seg_dir / seg['relative_file_paths'][0]
        dst = self.path / f'{self.path.name}_{self._segment_count}{SUFFIX[self.storage]}'
        if src.exists():
            os.replace(src, dst)
        self._closing = None
        self._segment_count += 1
        self._merge(seg, dst.name)
        shutil.rmtree(seg_dir, ignore_errors=True)

    def _merge(self, seg: dict, file_name: str) -> None:
        meta = self._meta
        if not meta:
            meta.update({k: v for k, v in seg.items() if k not in _LISTS + ('custom_data',)})
            meta['topics_with_message_count'] = []
        start = seg['starting_time']['nanoseconds_since_epoch']
        end = start + seg['duration']['nanoseconds']
        if self._file_lines:
            t0 = min(meta['starting_time']['nanoseconds_since_epoch'], start)
            t1 = max(meta['starting_time']['nanoseconds_since_epoch'] + meta['duration']['nanoseconds'],
                     end)
            meta['message_count'] += seg['message_count']
        else:
            t0, t1 = start, end
            meta['message_count'] = seg['message_count']
        meta['starting_time'] = {'nanoseconds_since_epoch': t0}
        meta['duration'] = {'nanoseconds': t1 - t0}
        # each segment's entries as text, once: the commit every segment_s rewrites metadata.yaml,
        # and dumping a list that grows by a segment a commit made the hour's last commits cost
        # the recorder more than its messages (7200 segments in an hour at 0.5 s)
        name = json.dumps(file_name)  # a JSON string is a YAML double-quoted scalar
        self._path_lines += f'  - {name}\n'.encode()
        self._file_lines += (f'  - path: {name}\n    starting_time:\n'
                             f'      nanoseconds_since_epoch: {int(start)}\n    duration:\n'
                             f'      nanoseconds: {int(end - start)}\n'
                             f'    message_count: {int(seg["message_count"])}\n').encode()
        counts = {t['topic_metadata']['name']: t for t in meta['topics_with_message_count']}
        for t in seg['topics_with_message_count']:
            name = t['topic_metadata']['name']
            if name in counts:
                counts[name]['message_count'] += t['message_count']
            else:
                meta['topics_with_message_count'].append(dict(t))

    def metadata_text(self, state: str) -> str:
        """metadata.yaml as it is written now: rosbag2's fields, the segments listed so far."""
        meta = dict(self._meta) if self._meta else {
            'version': 9, 'storage_identifier': self.storage,
            'duration': {'nanoseconds': 0}, 'starting_time': {'nanoseconds_since_epoch': 0},
            'message_count': 0, 'topics_with_message_count': [], 'compression_format': '',
            'compression_mode': '', 'ros_distro': 'rosbags'}
        meta['custom_data'] = {**self.custom_data, 'furuta.recording': state}
        # the dumper's block style (two-space indent, sequences at their key's indent): the two
        # lists continue the mapping of rosbag2_bagfile_information
        head = _dump({'rosbag2_bagfile_information': meta}, sort_keys=False)
        lists = [('relative_file_paths', self._path_lines), ('files', self._file_lines)]
        return head + ''.join(f'  {key}:\n' + lines.decode() if lines else f'  {key}: []\n'
                              for key, lines in lists)

    def _write_metadata(self, state: str) -> None:
        tmp = self.path / 'metadata.yaml.tmp'
        tmp.write_text(self.metadata_text(state))
        os.replace(tmp, self.path / 'metadata.yaml')
