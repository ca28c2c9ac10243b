"""Optional compilation of the scalar kernels with numba.

``njit`` compiles with numba (cached on disk) when numba is importable; with the environment
variable ``NUMBA_DISABLE_JIT=1`` numba itself leaves the functions as plain Python, which is the
reference path the compiled one is tested against. Without numba the functions stay Python.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

F = TypeVar('F', bound=Callable[..., Any])

try:
    import numba
except ImportError:  # pragma: no cover - numba is in requirements.txt
    numba = None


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
