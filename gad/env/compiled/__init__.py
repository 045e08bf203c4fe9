"""Compiled twins of the env's per-step numpy code: loops over the envs, compiled by numba.

At a few hundred envs the numpy code of a step (reward terms, kinematics of the state, observations)
spends its time in the overhead of about 150 small array operations, not in arithmetic; one compiled
loop over the envs does the same work in a few microseconds. Each module here mirrors one numpy module
of :mod:`gad.env` (``rewards``, ``kinematics``, ``gait``, ``observations``), which stays the definition; a test
under ``tests/gad/env/compiled`` holds each pair equal. The env takes this path when numba is installed
and :attr:`gad.env.config.EnvConfig.compiled` is on (the default), and the numpy one otherwise.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

try:
    from numba import njit

    HAVE_NUMBA = True
    """numba imports: the compiled path is there."""
except ImportError:  # a machine without numba (e.g. one without a package registry) runs the numpy path
    HAVE_NUMBA = False

    def njit(*args: Any, **kwargs: Any) -> Callable:  # type: ignore[no-redef]  # the modules import; their kernels go unused
        return lambda f: f


def compiled_path(wanted: bool) -> bool:
    """Whether a caller that asks for the compiled path (``wanted``) gets it: only where numba is installed."""
    return wanted and HAVE_NUMBA


__all__ = ["HAVE_NUMBA", "compiled_path", "njit"]
