"""Where the arm keypoint error comes from: per keypoint, ours beside Unitree's retarget of the same frames.

    python bench/arm_keypoints.py [--takes walk4_subject1,dance1_subject1] [--set arm_root_blend=0.5]

For each shared LaFAN1 take, with Unitree's CSV where one exists: the evaluator's keypoint residuals (robot - s * human, relative to the hip centre
in the hip heading frame after the least-squares uniform scale s, :func:`motionkit.retarget.quality.keypoint_residuals`)
of the shoulders and elbows: mean distance and mean residual vector (x forward, y left, z up). A residual that is
the same for both retargets and for shoulder and elbow is the H1's proportions, not the IK. Then the arm swing: the
upper arm's forward swing angle (elbow minus shoulder, about the hips' lateral axis), its range (5th to 95th
percentile) for the human and each retarget, and each retarget's mean angle error against the human's.
"""

from __future__ import annotations

import argparse

import numpy as np
from _common import shared_data

from motionkit.config_io import apply_overrides
from motionkit.data.formats import read_unitree_csv
from motionkit.retarget import preset_for, retarget
from motionkit.retarget.quality import ROBOT_KEYPOINTS, heading_from_hips, keypoint_residuals, robot_kinematics
from motionkit.robot.h1 import load_h1
from motionkit.rotations import quat_rotate_inv
from motionkit.source.ingest import load_bvh

ARM_POINTS = ("left_shoulder", "right_shoulder", "left_elbow", "right_elbow")


def swing_deg(points_w: dict[str, np.ndarray], side: str) -> np.ndarray:
    """(T,) forward swing of one upper arm in the hip heading frame, deg (0: hanging straight down)."""
    hq = heading_from_hips(points_w["left_hip"], points_w["right_hip"])
    v = quat_rotate_inv(hq, points_w[f"{side}_elbow"] - points_w[f"{side}_shoulder"])
    return np.degrees(np.arctan2(v[:, 0], -v[:, 2]))


def spread(a: np.ndarray) -> float:
    return float(np.percentile(a, 95) - np.percentile(a, 5))


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--takes", default="walk4_subject1,dance1_subject1")
    p.add_argument("--set", action="append", default=[], help="KEY=VALUE override of the retarget config (repeatable)")
    a = p.parse_args()
    shared, h1 = shared_data(), load_h1()
    for take in a.takes.split(","):
        src = load_bvh(shared / "lafan1" / f"{take}.bvh")
        ours = retarget(src, apply_overrides(preset_for(src.mapping.name if src.mapping else None, src.fps), a.set))
        start, n = int(ours.meta["source_start_frame"]), ours.num_frames
        csv = shared / "unitree_h1_csv" / f"{take}.csv"
        retargets = [("ours", ours)] + ([("Unitree", read_unitree_csv(csv).slice(start, start + n))] if csv.exists() else [])
        human = {k: src.slice(start, start + n).canonical(k) for k in ROBOT_KEYPOINTS}
        human_swing = {s: swing_deg(human, s) for s in ("left", "right")}
        print(f"{take} ({n} frames from source frame {start}): error m, mean residual x / y / z m")
        print(f"  human    arm swing range L / R {spread(human_swing['left']):.1f} / {spread(human_swing['right']):.1f} deg")
        for name, motion in retargets:
            points = robot_kinematics(motion, h1).points_w
            res, s = keypoint_residuals(points, human)
            cells = "  ".join(
                f"{k} {np.linalg.norm(res[k], axis=-1).mean():.3f} ({' / '.join(f'{v:+.3f}' for v in res[k].mean(0))})"
                for k in ARM_POINTS
            )
            print(f"  {name:8s} scale {s:.3f}  {cells}")
            swing = {sd: swing_deg(points, sd) for sd in ("left", "right")}
            print(
                f"  {name:8s} arm swing range L / R {spread(swing['left']):.1f} / {spread(swing['right']):.1f} deg, "
                f"mean error {np.abs(swing['left'] - human_swing['left']).mean():.1f} / "
                f"{np.abs(swing['right'] - human_swing['right']).mean():.1f} deg"
            )


if __name__ == "__main__":
    main()
