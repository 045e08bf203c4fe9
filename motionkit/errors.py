"""Typed exceptions. Every error says what was wrong and where (file, line, joint)."""

from __future__ import annotations


class MotionkitError(Exception):
    """Base class of every error motionkit raises on bad input."""


class BvhError(MotionkitError):
    """A BVH file that cannot be parsed. Carries the file and the 1-based line."""

    def __init__(self, path: str, line: int | None, message: str) -> None:
        self.path = path
        self.line = line
        where = f"{path}:{line}" if line is not None else path
        super().__init__(f"{where}: {message}")


class SkeletonMappingError(MotionkitError):
    """A skeleton mapping that does not fit the file it is applied to."""


class RobotModelError(MotionkitError):
    """The robot model cannot be found or is not what was expected."""


class RetargetError(MotionkitError):
    """Retargeting cannot proceed on this input."""


class MotionFormatError(MotionkitError):
    """A motion file (CSV, npz, pkl) with the wrong layout."""


class DatasetError(MotionkitError):
    """A dataset that cannot be built or read (schema, hashes, missing styles)."""
