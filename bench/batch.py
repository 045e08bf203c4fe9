"""Ray executor vs the process pool on the same files, same run: wall time, overhead, output hashes.

python bench/batch.py [FOLDER_OF_BVH] [--workers 2]   (default: $MOTIONKIT_SHARED_DATA/lafan1)
"""

from __future__ import annotations

import argparse
import hashlib
import os
import tempfile
import time
from pathlib import Path


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("src", nargs="?", default=None)
    p.add_argument("--workers", type=int, default=2)
    a = p.parse_args()
    src = Path(a.src or Path(os.environ.get("MOTIONKIT_SHARED_DATA", "../shared/data")) / "lafan1")
    files = sorted(src.glob("*.bvh"))
    if not files:
        raise SystemExit(f"no BVH files in {src}")
    from motionkit.retarget.batch import RetargetOptions, run_batch

    times, hashes = {}, {}
    import ray

    t0 = time.perf_counter()  # a cluster is started once; `--address auto` then only connects
    ray.init(num_cpus=a.workers, include_dashboard=False, log_to_driver=False, configure_logging=False)
    t_init = time.perf_counter() - t0
    try:
        with tempfile.TemporaryDirectory() as d:
            for ex in ("process", "ray"):
                out = Path(d) / ex
                t0 = time.perf_counter()
                res, _ = run_batch(files, out, RetargetOptions(), executor=ex, workers=a.workers)
                times[ex] = time.perf_counter() - t0
                bad = [r for r in res if not r.ok]
                if bad:
                    raise SystemExit(f"{ex}: {len(bad)} failures, first: {bad[0].error}")
                hashes[ex] = {f.name: hashlib.sha256(f.read_bytes()).hexdigest() for f in sorted(out.glob("*.npz"))}
                frames = sum(r.frames for r in res)
    finally:
        ray.shutdown()
    print(f"{len(files)} files, {frames} frames, {a.workers} workers")
    print(f"  process  {times['process']:7.2f} s  {frames / times['process']:8.0f} frames/s  (pool start included)")
    print(f"  ray      {times['ray']:7.2f} s  {frames / times['ray']:8.0f} frames/s  (Ray running; its workers start in the run)")
    print(f"  ray.init {t_init:7.2f} s  (once per cluster / session)")
    over = (times["ray"] - times["process"]) / times["process"] * 100
    over_init = (times["ray"] + t_init - times["process"]) / times["process"] * 100
    print(f"  ray overhead vs process pool: {over:+.1f}% (with ray.init in this run: {over_init:+.1f}%)")
    print(f"  identical outputs: {hashes['ray'] == hashes['process']} ({len(hashes['ray'])} files)")


if __name__ == "__main__":
    main()
