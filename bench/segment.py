"""Segmentation + AMP features + dataset write over all shared LaFAN1 files (retargeted first).

python bench/segment.py [--workers 2]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from _common import shared_data


def _retarget(args):
    from motionkit.data.formats import write_motion
    from motionkit.retarget import retarget
    from motionkit.source.ingest import load_bvh

    src, out = args
    write_motion(retarget(load_bvh(src)), out)
    return out


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--workers", type=int, default=2)
    a = p.parse_args()
    from motionkit.data.dataset import build_dataset, input_entry
    from motionkit.data.segment import SegmentConfig

    with tempfile.TemporaryDirectory() as d:
        files = sorted((shared_data() / "lafan1").glob("*.bvh"))
        jobs = [(str(f), str(Path(d) / f"{f.stem}.npz")) for f in files]
        t0 = time.perf_counter()
        with ProcessPoolExecutor(a.workers) as ex:
            outs = list(ex.map(_retarget, jobs))
        print(f"retargeted {len(outs)} files in {time.perf_counter() - t0:.1f} s ({a.workers} workers)")
        inputs = [input_entry(o) for o in outs]
        frames = sum(i.motion.num_frames for i in inputs)
        t0 = time.perf_counter()
        res = build_dataset(inputs, SegmentConfig(), root=Path(d) / "ds")
        el = time.perf_counter() - t0
        print(res.summary_text)
        print(
            f"segment + features + dataset write: {frames} frames in {el:.3f} s = {frames / el:,.0f} frames/s; "
            f"{len(res.manifest['clips'])} clips, dataset {res.dataset_id}"
        )


if __name__ == "__main__":
    main()
