"""Optional compilation of the scalar kernels with numba.

``njit`` compiles with numba (cached on disk) when numba is importable; with the environment
variable ``NUMBA_DISABLE_JIT=1`` numba itself leaves the functions as plain Python, which is the
reference path the compiled one is tested against. Without numba the functions stay Python.

numba keys a cached function on its own file's time stamp only, so a loop compiled with kernels
from other files would keep their old code after those files change. The cache directory is
therefore named after a hash of every kernel file (:func:`kernel_sources_key`): a change to any
of them compiles afresh. A ``NUMBA_CACHE_DIR`` of the user's is kept as the parent.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

F = TypeVar('F', bound=Callable[..., Any])

try:
    import numba
except ImportError:  # pragma: no cover - numba is in requirements.txt
    numba = None

#: the packages whose modules hold compiled kernels
KERNEL_PACKAGES = ('furuta_friction', 'furuta_plant_sim', 'furuta_controller', 'furuta_bench')


def kernel_sources_key() -> str:
    """A hash of every module of :data:`KERNEL_PACKAGES` that compiles with numba (12 hex digits)."""
    digest = hashlib.sha256()
    for package in KERNEL_PACKAGES:
        spec = importlib.util.find_spec(package)
        for root in (spec.submodule_search_locations or ()) if spec else ():
            for path in sorted(Path(root).rglob('*.py')):
                text = path.read_bytes()
                if b'@njit' in text:
                    digest.update(path.name.encode() + b'\0' + text)
    return digest.hexdigest()[:12]


def _cache_dir() -> str:
    parent = os.environ.get('NUMBA_CACHE_DIR') or str(Path(__file__).parent / '__pycache__')
    return str(Path(parent) / f'numba-{kernel_sources_key()}')


if numba is not None:
    numba.config.CACHE_DIR = _cache_dir()


def njit(func: F) -> F:
    """Compile ``func`` in nopython mode with an on-disk cache, or return it unchanged.

    ``error_model='numpy'``: no zero check before each float division (the kernels divide only by
    quantities their parameters keep positive); the arithmetic itself is unchanged, so the compiled
    and the plain-Python paths still agree to the last bit.
    """
    if numba is None:
        return func
    return numba.njit(cache=True, error_model='numpy')(func)


def jit_enabled() -> bool:
    """True when kernels run compiled."""
    if numba is None:
        return False
    return not numba.config.DISABLE_JIT
