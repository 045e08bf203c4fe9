"""What the swing floor does to a gait whose foot barely clears the floor: the synthetic stiff-knee limp.

    python bench/swing_floor.py [--clearances 0,0.015,0.025,0.03,0.035,0.04]

The three synthetic limp walks of ``gad.limp`` (a stiff right knee, the foot swung out low), retargeted at
each ``contact.swing_clearance``: the retargeted clips' left/right asymmetry (stance-time ratio, knee flexion
range ratio) and the evaluator's foot slide in geometry contact, skimming and keypoint error, averaged over
the walks. A floor the stiff leg can only clear by bending its knee takes the limp out of the clips.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
from pathlib import Path

import numpy as np

from gad.distill.limp import SPEEDS, limp_retarget_config
from gad.metrics.style_metric import gait_asymmetry
from motionkit.config_io import apply_overrides
from motionkit.retarget import retarget
from motionkit.retarget.quality import evaluate
from motionkit.source.ingest import load_bvh
from motionkit.source.synthetic import GaitConfig, write_gait_bvh


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--clearances", default="0,0.015,0.025,0.03,0.035,0.04")
    p.add_argument("--set", action="append", default=[], help="KEY=VALUE config override for every row (repeatable)")
    a = p.parse_args()
    with tempfile.TemporaryDirectory() as d:
        walks = [GaitConfig(speed=v, duration=8.0, seed=k, style="limp") for k, v in enumerate(SPEEDS)]
        srcs = [load_bvh(write_gait_bvh(Path(d) / f"limp_{k}.bvh", g)) for k, g in enumerate(walks)]
    base = apply_overrides(limp_retarget_config(), a.set)  # the limp's own retarget; --set to vary it
    print(
        f"{'clearance m':>11s} {'stance L/R':>10s} {'knee L/R':>9s} {'slide m/s':>10s} {'skim':>6s} {'kp all m':>9s} {'clear/human':>11s}"
    )
    for c in (float(x) for x in a.clearances.split(",")):
        cfg = dataclasses.replace(base, contact=dataclasses.replace(base.contact, swing_clearance=c))
        out = [retarget(s, cfg) for s in srcs]
        asym = gait_asymmetry(np.concatenate([m.joint_pos for m in out]), np.concatenate([m.contacts for m in out]))
        q = [evaluate(m, s) for m, s in zip(out, srcs, strict=True)]
        mean = {
            k: float(np.mean([x[k] for x in q])) for k in ("slide_geom_mps", "skim_frac", "keypoint_err_all_m", "clearance_ratio")
        }
        print(
            f"{c:11.3f} {asym.stance_ratio:10.3f} {asym.knee_range_ratio:9.3f} {mean['slide_geom_mps']:10.3f} "
            f"{mean['skim_frac']:6.3f} {mean['keypoint_err_all_m']:9.3f} {mean['clearance_ratio']:11.2f}"
        )


if __name__ == "__main__":
    main()
