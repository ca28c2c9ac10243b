"""The compiled kernels' cache is keyed on every kernel file, not only on the calling one."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from furuta_friction import _jit


@pytest.fixture
def kernel_package(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A package ``fake_kernels`` with a kernel module and a plain one, the only one keyed."""
    package = tmp_path / 'fake_kernels'
    package.mkdir()
    (package / '__init__.py').write_text('')
    (package / 'kernels.py').write_text('@njit\ndef step(x):\n    return x + 1.0\n')
    (package / 'plain.py').write_text('def helper():\n    return 1\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(_jit, 'KERNEL_PACKAGES', ('fake_kernels',))
    yield package
    sys.modules.pop('fake_kernels', None)


def test_a_changed_kernel_file_changes_the_cache_key(kernel_package: Path) -> None:
    """Numba keys a loop's cache on the loop's own file: a kernel it inlines must move the key."""
    before = _jit.kernel_sources_key()
    (kernel_package / 'kernels.py').write_text('@njit\ndef step(x):\n    return x + 2.0\n')
    assert _jit.kernel_sources_key() != before


def test_a_file_without_kernels_leaves_the_key(kernel_package: Path) -> None:
    """Editing code that is never compiled does not throw the compiled code away."""
    before = _jit.kernel_sources_key()
    (kernel_package / 'plain.py').write_text('def helper():\n    return 2\n')
    assert _jit.kernel_sources_key() == before


def test_the_cache_directory_carries_the_key(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """A user's NUMBA_CACHE_DIR is kept as the parent of the keyed directory."""
    monkeypatch.setenv('NUMBA_CACHE_DIR', str(tmp_path))
    assert _jit._cache_dir() == str(tmp_path / f'numba-{_jit.kernel_sources_key()}')
