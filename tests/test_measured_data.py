"""The measured data the project uses is in its own tree, with source and licence.

A user's clone has nothing beside it: no file of the project may read or name the workspace's
sibling folder of shared inputs, every data folder carries its SOURCE.txt and LICENSE, the whole
stays small enough to clone (20 MB), and every compressed file reads back whole.
"""

from __future__ import annotations

import gzip
import pathlib
import re
import subprocess

import pytest
from conftest import WORKSPACE

DATA = WORKSPACE / 'data'
# built from parts so that this file does not name what it looks for
SIBLING = re.compile(re.escape('..' + '/' + 'shared') + r'\b|' + re.escape('shared' + '/data') + '|'
                     + re.escape('shared' + '/notes'))
SKIP_DIRS = {'.git', '.venv', 'build', 'install', 'log', 'out', '__pycache__', '.pytest_cache',
             '.ruff_cache'}


def tree_files() -> list[pathlib.Path]:
    """The project's files: git's list where the tree is a clone, else a walk without build output."""
    try:
        out = subprocess.run(['git', 'ls-files', '-z'], cwd=WORKSPACE, capture_output=True,
                             check=True, timeout=30).stdout
        return [WORKSPACE / name for name in out.decode().split('\0') if name]
    except (OSError, subprocess.CalledProcessError):
        return [p for p in WORKSPACE.rglob('*')
                if p.is_file() and not SKIP_DIRS & set(p.relative_to(WORKSPACE).parts)]


def test_nothing_in_the_tree_names_the_shared_folder() -> None:
    """No text file of the project reads or names the sibling folder only a developer has."""
    hits = []
    for path in tree_files():
        if path.suffix in {'.gz', '.mat', '.png', '.pdf'} or not path.is_file():
            continue
        try:
            text = path.read_text()
        except UnicodeDecodeError:
            continue
        hits += [f'{path.relative_to(WORKSPACE)}:{i + 1}' for i, line in
                 enumerate(text.splitlines()) if SIBLING.search(line)]
    assert hits == []


def test_the_finder_sees_a_named_sibling(tmp_path: pathlib.Path) -> None:
    """The pattern above matches the ways a path to it is written."""
    for text in ('..' + '/shared' + '/data/emps', 'x = "' + 'shared' + '/data/qube"',
                 'see ' + '..' + '/shared'):
        assert SIBLING.search(text), text
    assert not SIBLING.search('shared memory; the shared machine; data/emps')


def data_folders() -> list[pathlib.Path]:
    """One folder per source under data/."""
    return sorted(p for p in DATA.iterdir() if p.is_dir())


def test_the_data_fits_a_clone() -> None:
    """At most 20 MB in all."""
    total = sum(p.stat().st_size for p in DATA.rglob('*') if p.is_file())
    assert total <= 20e6, f'data/ holds {total / 1e6:.1f} MB'


@pytest.mark.parametrize('folder', data_folders(), ids=lambda p: p.name)
def test_each_source_has_its_provenance_and_licence(folder: pathlib.Path) -> None:
    """SOURCE.txt names the repository and licence; LICENSE is there; README.md lists it."""
    source = (folder / 'SOURCE.txt').read_text()
    assert re.search(r'^Repo|^Source', source, re.MULTILINE), f'{folder.name}: no repository line'
    assert re.search(r'licen[cs]e', source, re.IGNORECASE), f'{folder.name}: no licence line'
    assert (folder / 'LICENSE').stat().st_size > 500
    assert f'`{folder.name}`' in (DATA / 'README.md').read_text()


@pytest.mark.parametrize('path', sorted(DATA.rglob('*.csv.gz')), ids=lambda p: p.name)
def test_each_compressed_file_reads_back_whole(path: pathlib.Path) -> None:
    """The gzip stream ends cleanly (a truncated copy would raise) and has a header row."""
    with gzip.open(path, 'rt') as f:
        header = f.readline()
        rows = sum(1 for _ in f)
    assert ',' in header and rows > 100
