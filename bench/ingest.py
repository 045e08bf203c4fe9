"""Parse + FK throughput on the largest shared LaFAN1 file and on the whole shared LaFAN1 set.

python bench/ingest.py
"""

from __future__ import annotations

import time

from _common import shared_data

from motionkit.source.bvh import parse_bvh_text
from motionkit.source.ingest import bvh_to_motion


def main() -> None:
    files = sorted((shared_data() / "lafan1").glob("*.bvh"), key=lambda p: p.stat().st_size)
    largest = files[-1]
    text = largest.read_text()
    best_parse = best_fk = float("inf")
    for _ in range(5):
        t0 = time.perf_counter()
        data = parse_bvh_text(text, str(largest))
        t1 = time.perf_counter()
        bvh_to_motion(data, 0.01, "y")
        t2 = time.perf_counter()
        best_parse, best_fk = min(best_parse, t1 - t0), min(best_fk, t2 - t1)
    n = data.num_frames
    print(f"largest file: {largest.name} ({n} frames, {len(data.joints)} joints)")
    print(f"  parse {best_parse * 1e3:7.1f} ms   FK {best_fk * 1e3:7.1f} ms   total {(best_parse + best_fk) * 1e3:7.1f} ms")
    print(
        f"  parse+FK {n / (best_parse + best_fk):,.0f} frames/s  (parse alone {n / best_parse:,.0f}, FK alone {n / best_fk:,.0f})"
    )
    texts = [f.read_text() for f in files]
    t0 = time.perf_counter()
    total = 0
    for f, t in zip(files, texts, strict=True):
        total += bvh_to_motion(parse_bvh_text(t, str(f)), 0.01, "y").num_frames
    el = time.perf_counter() - t0
    print(f"all shared LaFAN1: {len(files)} files, {total} frames in {el:.2f} s = {total / el:,.0f} frames/s (text already read)")


if __name__ == "__main__":
    main()
