"""Helpers shared by the commands: progress bar, input expansion, argument checks."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from motionkit.errors import MotionkitError

ROOT_HELP = "datasets folder (default: $MOTIONKIT_DATASETS, else $MOTIONKIT_HOME/datasets, else processed/datasets)"


def progress(i: int, n: int, label: str, t0: float) -> None:
    if not sys.stderr.isatty() and i not in (n,) and i % max(1, n // 10):
        return
    width = 30
    done = int(width * i / max(n, 1))
    el = time.perf_counter() - t0
    sys.stderr.write(f"\r[{'#' * done}{'.' * (width - done)}] {i}/{n} {label[:40]:40s} {el:6.1f}s")
    if i == n:
        sys.stderr.write("\n")
    sys.stderr.flush()


def expand(paths: list[str], suffixes: tuple[str, ...]) -> list[Path]:
    out: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            out.extend(sorted(q for q in p.rglob("*") if q.is_file() and q.name.lower().endswith(suffixes)))
        else:
            out.append(p)
    return out


def positive(name: str, value: int) -> int:
    if value < 1:
        raise MotionkitError(f"{name} must be at least 1, got {value}")
    return value
