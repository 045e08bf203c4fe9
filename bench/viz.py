"""Rerun recording time for a 5,000-frame clip (source + retargeted) and file size per 1,000 frames.

python bench/viz.py
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np


def main() -> None:
    from motionkit.retarget import retarget
    from motionkit.source.ingest import load_bvh
    from motionkit.source.synthetic import GaitConfig, write_gait_bvh
    from motionkit.views.viz import record

    with tempfile.TemporaryDirectory() as d:
        src = load_bvh(write_gait_bvh(Path(d) / "g.bvh", GaitConfig(duration=5000 / 30.0 + 1.1)))
        r = retarget(src)
        src = src.slice(src.num_frames - r.num_frames)
        n = min(5000, r.num_frames)
        src, r = src.slice(0, n), r.slice(0, n)
        times = []
        for k in range(2):
            t0 = time.perf_counter()
            record(Path(d) / f"c{k}.rrd", source=src, retargeted=r)
            times.append(time.perf_counter() - t0)
        size = (Path(d) / "c0.rrd").stat().st_size
        print(f"{n} frames (source skeleton + H1 meshes + plots): record {min(times):.2f} s (best of 2)")
        print(f"file size {size / 1e6:.1f} MB = {size / 1e6 / n * 1000:.2f} MB per 1,000 frames")
        _ = np


if __name__ == "__main__":
    main()
