"""The frame lines of a BVH file's MOTION section -> (T, C) values, a chunk of lines at a time.

Two passes over line-aligned chunks of the text (:data:`CHUNK_CHARS`): every line's value count first (the first
wrong line is the error), then the numbers into one (T, C) array. Beside the text and that array, memory is one
chunk's work, whatever the take's length. Errors are :class:`~motionkit.errors.BvhError` naming the 1-based line.
"""

from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import NDArray

from motionkit.errors import BvhError

CHUNK_CHARS = 1 << 20
"""Characters of frame lines read at a time (cut at a line's end)."""


def _chunks(text: str, start: int, end: int) -> list[tuple[int, int, int]]:
    """(start, end, first line) of the line-aligned pieces of ``text[start:end]``, each near :data:`CHUNK_CHARS`."""
    out, line = [], 0
    while start < end:
        stop = min(end, start + CHUNK_CHARS)
        if stop < end:
            nl = text.rfind("\n", start, stop)
            stop = nl + 1 if nl >= start else (text.find("\n", stop, end) + 1 or end)  # a line longer than a chunk
        out.append((start, stop, line))
        line += text.count("\n", start, stop)
        start = stop
    return out


def frame_values(text: str, start: int, end: int, n_frames: int, path: str, line0: int, n_channels: int) -> NDArray[np.float64]:
    """(T, C) values of the frame lines ``text[start:end]`` (first at 1-based ``line0``); each line must hold exactly
    ``n_channels`` numbers. Read a chunk at a time: the counts of every line first, then the numbers."""
    chunks = _chunks(text, start, end)
    for a, b, first in chunks:
        counts = _tokens_per_line(text[a:b].encode("utf-8", "surrogatepass"), last=b == end)
        wrong = np.flatnonzero(counts != n_channels)
        if wrong.size:
            r = int(wrong[0])
            raise BvhError(path, line0 + first + r, f"frame has {int(counts[r])} values, expected {n_channels}")
    values = np.empty((n_frames, n_channels))
    for i, (a, b, first) in enumerate(chunks):
        rows = text.count("\n", a, b) + (b == end)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            try:
                flat = np.fromstring(text[a:b], dtype=np.float64, sep=" ")
            except (DeprecationWarning, ValueError):
                flat = None
        if flat is None or flat.size != rows * n_channels:
            _name_non_numeric(text, chunks[i:], path, line0)
            raise BvhError(path, None, "MOTION data could not be read as numbers")
        values[first : first + rows] = flat.reshape(rows, n_channels)
    return values


def _name_non_numeric(text: str, chunks: list[tuple[int, int, int]], path: str, line0: int) -> None:
    """Raise a BvhError naming the first value ``float`` rejects in these chunks (from the one that failed to the
    section's end: numpy rejects a few spellings that ``float`` reads, so the culprit may lie further on)."""
    for a, b, first in chunks:
        for r, ln in enumerate(text[a:b].split("\n")):
            for p in ln.split():
                try:
                    float(p)
                except ValueError:
                    raise BvhError(path, line0 + first + r, f"non-numeric value {p!r}") from None


def check_values(values: NDArray[np.float64], path: str, line0: int, max_abs: float) -> None:
    """Every value finite and within ``max_abs``; the first that is not is a BvhError naming its line."""
    step = max(1, CHUNK_CHARS // (8 * max(1, values.shape[1])))
    for r0 in range(0, values.shape[0], step):
        v = values[r0 : r0 + step]
        bad = ~np.isfinite(v) | (np.abs(v) > max_abs)
        if bad.any():
            row, col = (int(x) for x in np.argwhere(bad)[0])
            x = float(v[row, col])
            what = "non-finite value" if not np.isfinite(x) else f"value {x:g} beyond +-{max_abs:g}"
            raise BvhError(path, line0 + r0 + row, f"{what} in channel {col + 1} of the frame")


def _tokens_per_line(block: bytes, last: bool = True) -> NDArray[np.int64]:
    """Whitespace-separated token count of every line of ``block`` (vectorised, linear time); with ``last`` False
    a newline that ends the block ends its last line (no empty line after it)."""
    b = np.frombuffer(block, dtype=np.uint8)
    space = (b == 32) | (b == 9) | (b == 10) | (b == 13) | (b == 11) | (b == 12)
    starts = ~space
    starts[1:] &= space[:-1]
    line_starts = np.concatenate([[0], np.flatnonzero(b == 10) + 1])
    tail = line_starts[-1] == b.size  # the block ends with a newline (or is empty)
    idx = line_starts[:-1] if tail else line_starts
    counts = np.add.reduceat(starts, idx, dtype=np.int64) if idx.size else np.zeros(0, np.int64)
    return np.concatenate([counts, np.zeros(1, np.int64)]) if tail and last else counts
