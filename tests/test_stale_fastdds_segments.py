"""The graph tests' clean-up of Fast DDS files left by killed processes (conftest)."""

from __future__ import annotations

import mmap
import pathlib

from conftest import remove_stale_fastdds_segments


def test_only_fast_dds_files_no_process_uses_are_removed(tmp_path: pathlib.Path) -> None:
    """A file this process has open, one it has mapped, and another program's file stay."""
    names = ('fastrtps_port7413', 'sem.fastrtps_port7413_mutex', 'fastrtps_0123456789abcdef',
             'fastrtps_0123456789abcdef_el', 'fastrtps_port7415', 'fastrtps_port7417', 'other_shm')
    for name in names:
        (tmp_path / name).write_bytes(b'\0' * mmap.PAGESIZE)
    with open(tmp_path / 'fastrtps_port7415', 'rb') as held, \
            open(tmp_path / 'fastrtps_port7417', 'r+b') as f:
        mapped = mmap.mmap(f.fileno(), 0)
        f.close()  # mapped only: /proc/self/maps, not fd
        removed = remove_stale_fastdds_segments(str(tmp_path))
        mapped.close()
        assert not held.closed
    assert sorted(removed) == sorted(names[:4])
    assert sorted(p.name for p in tmp_path.iterdir()) == ['fastrtps_port7415', 'fastrtps_port7417',
                                                          'other_shm']
