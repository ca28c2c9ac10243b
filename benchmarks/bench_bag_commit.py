"""What one commit of the recorder's metadata.yaml costs as the bag grows, two ways side by side.

    . env.sh && python benchmarks/bench_bag_commit.py [SEGMENTS ...]   # default 100 1000 7200

The recorder commits a segment every ``segment_s`` (0.5 s) and rewrites metadata.yaml, which
lists every segment: 7200 of them after an hour. SegmentedBagWriter keeps the two lists that
grow (relative_file_paths, files) as YAML text written once per segment; a full dump of the
same document (what a plain ``yaml.dump`` of the metadata does) walks every entry again at
every commit. For each bag size this prints the median time of both over 20 commits, their
ratio, and the share of a 0.5 s commit period each takes. Both produce the same document
(checked here on every size).
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time

import yaml

from furuta_bench.bags.bagwriter import SegmentedBagWriter, _dump

SEGMENT_S = 0.5


def writer_with_segments(directory: str, n: int) -> SegmentedBagWriter:
    """A writer whose metadata lists ``n`` segments of 1500 messages (1 kHz states and more)."""
    writer = SegmentedBagWriter(f'{directory}/bag{n}')
    for k in range(n):
        writer._merge({'version': 9, 'storage_identifier': 'mcap', 'message_count': 1500,
                       'starting_time': {'nanoseconds_since_epoch': 10**18 + k * 500_000_000},
                       'duration': {'nanoseconds': 499_000_000}, 'ros_distro': 'rosbags',
                       'compression_format': '', 'compression_mode': '',
                       'topics_with_message_count': [{'message_count': 1500, 'topic_metadata': {
                           'name': '/furuta/measured_state', 'type': 'furuta_interfaces/msg/FurutaState',
                           'serialization_format': 'cdr', 'offered_qos_profiles': ''}}]},
                      f'bag{n}_{k}.mcap')
    return writer


def median_s(fn, repeats: int = 20) -> float:
    """Median wall time of ``fn()`` [s]."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main(argv: list[str]) -> int:
    """Print one row per bag size."""
    sizes = [int(a) for a in argv] or [100, 1000, 7200]
    print(f'{"segments":>9} {"as text [ms]":>13} {"full dump [ms]":>15} {"ratio":>7} '
          f'{"text / 0.5 s":>13} {"dump / 0.5 s":>13}')
    with tempfile.TemporaryDirectory() as directory:
        for n in sizes:
            writer = writer_with_segments(directory, n)
            document = yaml.safe_load(writer.metadata_text('open'))
            assert yaml.safe_load(_dump(document, sort_keys=False)) == document  # the same document
            assert len(document['rosbag2_bagfile_information']['files']) == n
            text_s = median_s(lambda w=writer: w.metadata_text('open'))
            dump_s = median_s(lambda d=document: _dump(d, sort_keys=False))
            print(f'{n:>9} {text_s * 1e3:>13.3f} {dump_s * 1e3:>15.3f} {dump_s / text_s:>7.1f} '
                  f'{text_s / SEGMENT_S:>12.2%} {dump_s / SEGMENT_S:>12.2%}')
            writer.close()
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
