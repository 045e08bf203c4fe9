"""Argument types and the version string that every command line (``motionkit`` and ``python -m gad.*``) shares:
a bad count or rate is refused by argparse in one line, with exit code 2."""

from __future__ import annotations

import argparse
from importlib import metadata

import motionkit


def _number(text: str, kind: type, lo: float, strict: bool, what: str):
    try:
        v = kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not {'an integer' if kind is int else 'a number'}") from None
    if v < lo or (strict and v == lo) or v != v:  # v != v: NaN
        raise argparse.ArgumentTypeError(f"must be {what}, not {text}")
    return v


def positive_int(text: str) -> int:
    """An integer >= 1."""
    return _number(text, int, 1, False, "positive")


def non_negative_int(text: str) -> int:
    """An integer >= 0."""
    return _number(text, int, 0, False, "0 or more")


def positive_float(text: str) -> float:
    """A number > 0."""
    return _number(text, float, 0.0, True, "positive")


def version() -> str:
    """The installed distribution's version (``motionkit``, which ships gad), else the package's ``__version__``
    (a source tree that is not installed)."""
    try:
        return metadata.version("motionkit")
    except metadata.PackageNotFoundError:
        return motionkit.__version__
