"""Mapping inference time per file: every shared BVH (or the files given), best of 5 runs each.

python bench/automap.py [FILES...]   (default: $MOTIONKIT_SHARED_DATA/*/*.bvh)
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from motionkit.source.automap import infer_mapping
from motionkit.source.bvh import read_bvh


def main() -> None:
    files = [Path(f) for f in sys.argv[1:]] or sorted(
        Path(os.environ.get("MOTIONKIT_SHARED_DATA", "../shared/data")).glob("*/*.bvh")
    )
    if not files:
        raise SystemExit("no BVH files given and none under $MOTIONKIT_SHARED_DATA")
    worst = 0.0
    for f in files:
        data = read_bvh(f)
        best = min(_timed(data) for _ in range(5))
        worst = max(worst, best)
        print(f"{f.name:40s} {len(data.joints):3d} joints  {best * 1e3:6.1f} ms")
    print(f"{len(files)} files: slowest inference {worst * 1e3:.1f} ms (target < 50 ms)")


def _timed(data) -> float:
    t0 = time.perf_counter()
    infer_mapping(data)
    return time.perf_counter() - t0


if __name__ == "__main__":
    main()
