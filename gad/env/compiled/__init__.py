"""Compiled twins of the env's per-step numpy code: loops over the envs, compiled by numba.

At a few hundred envs the numpy code of a step (reward terms, kinematics of the state, observations)
spends its time in the overhead of about 150 small array operations, not in arithmetic; one compiled
loop over the envs does the same work in a few microseconds. Each module here mirrors one numpy module
of :mod:`gad.env` (``rewards``, ``kinematics``, ``gait``, ``observations``), which stays the definition; a test
under ``tests/gad/env/compiled`` holds each pair equal. The env takes this path when numba is installed
and :attr:`gad.env.config.EnvConfig.compiled` is on (the default), and the numpy one otherwise.
"""

from __future__ import annotations

from motionkit.compiled import HAVE_NUMBA, compiled_path, njit

__all__ = ["HAVE_NUMBA", "compiled_path", "njit"]
