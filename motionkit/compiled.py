"""numba, where it is installed: the project's compiled loops and their fallback.

Each compiled kernel has a numpy (or mink) twin that stays its definition, and a test holds the pair equal.
Without numba the kernels' modules still import (``njit`` returns the function unchanged) and callers take
the other path (:func:`compiled_path`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

try:
    from numba import njit

    HAVE_NUMBA = True
    """numba imports: the compiled paths are there."""
except ImportError:  # a machine without numba (e.g. one without a package registry) runs the numpy paths
    HAVE_NUMBA = False

    def njit(*args: Any, **kwargs: Any) -> Callable:  # type: ignore[no-redef]  # the modules import; their kernels go unused
        return lambda f: f


def compiled_path(wanted: bool) -> bool:
    """Whether a caller that asks for the compiled path (``wanted``) gets it: only where numba is installed."""
    return wanted and HAVE_NUMBA


__all__ = ["HAVE_NUMBA", "compiled_path", "njit"]
