"""gad's exception types: user errors the CLI reports in one line (exit code 2)."""

from __future__ import annotations


class GadError(Exception):
    """Base of gad's own errors."""


class CheckpointError(GadError):
    """A checkpoint is missing, corrupt, or not of the expected kind."""


class TrainingError(GadError):
    """Training cannot go on (non-finite losses or parameters, bad configuration)."""


class DatasetMismatch(GadError):
    """A motionkit dataset does not fit the trainer (feature rate, layout, styles, conditioning)."""
