"""What gad's command lines share: argparse value types (a bad count is refused in one line), ``--version``, and
:func:`run_command`, the one error convention (a typed error is one line on stderr and exit code 2)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

from gad.errors import GadError
from motionkit.cli.argtypes import non_negative_int, positive_float, positive_int, version
from motionkit.errors import MotionkitError

__all__ = ["add_version", "non_negative_int", "positive_float", "positive_int", "run_command", "version"]


def add_version(p: argparse.ArgumentParser) -> None:
    """``--version``: print ``gad X`` and exit."""
    p.add_argument("--version", action="version", version=f"gad {version()}")


def run_command(run: Callable[[argparse.Namespace], object], a: argparse.Namespace) -> int:
    """``run(a)``; 0, or 2 after one ``error: ...`` line on stderr for a :class:`GadError` or :class:`MotionkitError`."""
    try:
        run(a)
    except (GadError, MotionkitError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0
