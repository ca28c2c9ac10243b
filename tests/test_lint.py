"""Lint as part of the tests: ruff with pyflakes, pycodestyle and pep257 docstrings."""

import subprocess
import sys

from conftest import WORKSPACE


def test_ruff_is_clean() -> None:
    """`ruff check` over src/, tests/ and tools/ with the rules of pyproject.toml."""
    out = subprocess.run([sys.executable, '-m', 'ruff', 'check', '--no-cache', 'src', 'tests',
                          'tools', 'benchmarks'], cwd=WORKSPACE, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
