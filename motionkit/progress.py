"""A one-line progress display on a terminal: ``label  k/n  elapsed, ETA``, redrawn in place.

It writes only when its stream is a terminal (logs and pipes get nothing), and at most ten times a
second, so long loops (an evaluation's steps, a batch's files) show they are moving at no cost elsewhere.
``MOTIONKIT_NO_PROGRESS=1`` silences it (the batch's worker processes set it: their lines would mix).
"""

from __future__ import annotations

import os
import sys
import time
from typing import TextIO

NO_PROGRESS_ENV = "MOTIONKIT_NO_PROGRESS"
"""Set (not "0") to silence every progress line of this process."""


class Progress:
    """``with Progress(n, "evaluating") as p: ... p.advance()``; silent unless ``stream`` is a terminal."""

    def __init__(self, total: int, label: str, stream: TextIO | None = None, min_interval_s: float = 0.1) -> None:
        self.total, self.label = max(int(total), 1), label
        self.stream = stream if stream is not None else sys.stderr
        quiet = os.environ.get(NO_PROGRESS_ENV, "") not in ("", "0")
        self.enabled = not quiet and bool(getattr(self.stream, "isatty", lambda: False)())
        self.done, self.min_interval_s = 0, min_interval_s
        self._t0 = time.perf_counter()
        self._last = -1.0

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def line(self) -> str:
        """The text shown now."""
        el = time.perf_counter() - self._t0
        eta = el / self.done * (self.total - self.done) if self.done else float("nan")
        eta_txt = f", ETA {eta:.0f} s" if self.done and self.done < self.total else ""
        return f"{self.label}  {self.done}/{self.total}  {el:.0f} s{eta_txt}"

    def advance(self, k: int = 1) -> None:
        self.done = min(self.done + k, self.total)
        now = time.perf_counter()
        if self.enabled and (now - self._last >= self.min_interval_s or self.done == self.total):
            self._last = now
            self.stream.write("\r" + self.line() + "\033[K")
            self.stream.flush()

    def close(self) -> None:
        """End the line (the next output starts on a fresh one)."""
        if self.enabled and self._last >= 0:
            self.stream.write("\r\033[K")
            self.stream.flush()
