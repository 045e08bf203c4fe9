"""Where the arm keypoint error comes from: per keypoint, ours beside Unitree's retarget of the same frames.

    python bench/arm_keypoints.py [--takes walk4_subject1,dance1_subject1]

For each shared take with a Unitree CSV: the evaluator's keypoint residuals (robot - s * human, relative to the hip centre
in the hip heading frame after the least-squares uniform scale s, :func:`motionkit.retarget.quality.keypoint_residuals`)
of the shoulders and elbows: mean distance and mean residual vector (x forward, y left, z up). A residual that is
the same for both retargets and for shoulder and elbow is the H1's proportions, not the IK.
"""

from __future__ import annotations

import argparse

import numpy as np
from _common import shared_data

from motionkit.data.formats import read_unitree_csv
from motionkit.retarget import retarget
from motionkit.retarget.quality import ROBOT_KEYPOINTS, keypoint_residuals, robot_kinematics
from motionkit.robot.h1 import load_h1
from motionkit.source.ingest import load_bvh

ARM_POINTS = ("left_shoulder", "right_shoulder", "left_elbow", "right_elbow")


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--takes", default="walk4_subject1,dance1_subject1")
    a = p.parse_args()
    shared, h1 = shared_data(), load_h1()
    for take in a.takes.split(","):
        src = load_bvh(shared / "lafan1" / f"{take}.bvh")
        ours = retarget(src)
        start, n = int(ours.meta["source_start_frame"]), ours.num_frames
        theirs = read_unitree_csv(shared / "unitree_h1_csv" / f"{take}.csv").slice(start, start + n)
        human = {k: src.slice(start, start + n).canonical(k) for k in ROBOT_KEYPOINTS}
        print(f"{take} ({n} frames from source frame {start}): error m, mean residual x / y / z m")
        for name, motion in (("ours", ours), ("Unitree", theirs)):
            res, s = keypoint_residuals(robot_kinematics(motion, h1).points_w, human)
            cells = "  ".join(
                f"{k} {np.linalg.norm(res[k], axis=-1).mean():.3f} ({' / '.join(f'{v:+.3f}' for v in res[k].mean(0))})"
                for k in ARM_POINTS
            )
            print(f"  {name:8s} scale {s:.3f}  {cells}")


if __name__ == "__main__":
    main()
