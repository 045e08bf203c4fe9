"""What gad's command lines share: argparse value types (a bad count is refused in one line), ``--version``, and
:func:`run_command`, the one error convention (a typed error is one line on stderr and exit code 2)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from importlib import metadata

from gad.errors import GadError
from motionkit.errors import MotionkitError


def _int(text: str, lo: int, what: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < lo:
        raise argparse.ArgumentTypeError(f"must be {what}, not {v}")
    return v


def positive_int(text: str) -> int:
    """An integer >= 1."""
    return _int(text, 1, "positive")


def non_negative_int(text: str) -> int:
    """An integer >= 0."""
    return _int(text, 0, "0 or more")


def version() -> str:
    """gad's version: that of the installed distribution (``motionkit``, which ships gad), else motionkit's
    ``__version__`` (a source tree that is not installed)."""
    try:
        return metadata.version("motionkit")
    except metadata.PackageNotFoundError:
        import motionkit  # the source tree's version (importing the package is not needed otherwise)

        return motionkit.__version__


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
