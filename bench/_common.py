"""Helpers for the benchmark scripts (each prints its numbers)."""

from __future__ import annotations

import os
import sys
from pathlib import Path


def shared_data() -> Path:
    p = os.environ.get("MOTIONKIT_SHARED_DATA", str(Path(__file__).resolve().parents[1].parent / "shared" / "data"))
    path = Path(p)
    if not path.is_dir():
        sys.exit(f"set MOTIONKIT_SHARED_DATA to the shared data folder (tried {path})")
    return path
