"""argparse value types and options shared by gad's command lines: a bad count is refused in one line."""

from __future__ import annotations

import argparse
from importlib import metadata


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
        from motionkit import __version__

        return __version__


def add_version(p: argparse.ArgumentParser) -> None:
    """``--version``: print ``gad X`` and exit."""
    p.add_argument("--version", action="version", version=f"gad {version()}")
