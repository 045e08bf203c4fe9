"""Retarget every shared BVH; compare with Unitree's own retarget; segment into the four styles."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pytest

from motionkit.data.formats import read_motion, read_unitree_csv, write_motion


def _retarget_to(args: tuple[str, str]) -> str:
    from motionkit.retarget import retarget
    from motionkit.source.ingest import load_bvh

    src, out = args
    write_motion(retarget(load_bvh(src)), out)
    return out


@pytest.fixture(scope="module")
def retargeted(shared, tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("retargeted")
    files = sorted(shared.rglob("*.bvh"))
    jobs = [(str(f), str(out / f"{f.parent.name}__{f.stem}.npz")) for f in files]
    with ProcessPoolExecutor(2) as ex:
        done = list(ex.map(_retarget_to, jobs))
    return {Path(j[0]).stem: Path(d) for j, d in zip(jobs, done, strict=True)}


def test_every_shared_file_meets_limit_and_penetration_targets(shared, retargeted):
    from motionkit.retarget.quality import evaluate
    from motionkit.source.ingest import load_bvh

    assert len(retargeted) >= 19
    for f in sorted(shared.rglob("*.bvh")):
        m = read_motion(retargeted[f.stem])
        q = evaluate(m, load_bvh(f))
        assert q["limit_violations"] == 0, f
        assert q["penetration_max_m"] < 0.01 and q["penetration_frac_gt_1cm"] == 0.0, f


@pytest.mark.parametrize("take", ["walk4_subject1", "dance1_subject1"])
def test_quality_against_unitree(shared, retargeted, take):
    """Issue 12's targets with Unitree's own retarget of the same frames as the peer, same evaluator."""
    from motionkit.retarget.quality import evaluate
    from motionkit.source.ingest import load_bvh

    src = load_bvh(shared / "lafan1" / f"{take}.bvh")
    ours = read_motion(retargeted[take])
    start = ours.meta["source_start_frame"]
    theirs = read_unitree_csv(shared / "unitree_h1_csv" / f"{take}.csv").slice(start, start + ours.num_frames)
    a = evaluate(ours, src)
    b = evaluate(theirs, src, source_start=start)
    assert a["limit_violations"] == 0 and b["limit_violations"] > 0
    assert a["penetration_max_m"] < 0.01 and a["penetration_frac_gt_1cm"] == 0.0
    assert a["clearance_p90_m"] >= b["clearance_p90_m"]
    assert a["skim_frac"] <= b["skim_frac"]
    assert a["slide_geom_mps"] <= 0.5 * b["slide_geom_mps"]
    assert a["foot_slide_mps"] <= 0.5 * b["foot_slide_mps"]
    assert a["trunk_pitch_err_deg"] <= 3.0
    assert a["keypoint_err_all_m"] <= b["keypoint_err_all_m"]
    assert a["jerk_p95"] <= b["jerk_p95"]


def test_walks_segment_into_all_four_styles(retargeted, tmp_path):
    from motionkit.data.dataset import build_dataset, input_entry
    from motionkit.data.segment import SegmentConfig

    inputs = [input_entry(retargeted[n]) for n in ("walk3_subject4_walk", "walk1_subject1_walk", "run2_subject4_run")]
    res = build_dataset(inputs, SegmentConfig(), root=tmp_path)
    styles = {k for k, v in res.manifest["styles"].items() if v["clips"]}
    assert styles == {"slow", "medium", "fast", "back"}
    assert res.manifest["overlaps"] == []
