"""Source geometry for the targets: the re-rooted arms and their root blend."""

from __future__ import annotations

import dataclasses

import numpy as np

from motionkit.retarget import preset_for, retarget
from motionkit.retarget.keypoints import keypoints, rerooted_arms, trunk_frames
from motionkit.retarget.quality import ROBOT_KEYPOINTS, keypoint_residuals, robot_kinematics
from motionkit.robot.h1 import load_h1
from motionkit.source.ingest import load_bvh
from motionkit.source.synthetic import GaitConfig, write_gait_bvh


def _walk(tmp_path):
    return load_bvh(write_gait_bvh(tmp_path / "walk.bvh", GaitConfig(duration=3.0)))


def test_the_root_blend_moves_the_arm_from_the_h1_shoulder_to_the_scaled_human_shoulder(tmp_path):
    m = _walk(tmp_path)
    kp = keypoints(m, 1.05, 0.93, 0.0)
    torso = trunk_frames(m)["torso"]
    arms = {b: rerooted_arms(m, kp["hip_center"], torso, 1.1, kp, b) for b in (0.0, 0.5, 1.0)}
    c = m.canonical
    for side in ("left", "right"):
        sh = f"{side}_shoulder"
        assert np.array_equal(arms[0.0][sh], arms[1.0][sh])  # the H1's shoulder target never moves
        assert np.abs(arms[0.0][sh] - kp[sh]).max() > 0.05  # and it is not the scaled human's
        for j in ("elbow", "wrist"):
            k = f"{side}_{j}"
            np.testing.assert_allclose(arms[0.0][k] - arms[0.0][sh], 1.1 * (c(k) - c(sh)), atol=1e-12)
            np.testing.assert_allclose(arms[1.0][k] - kp[sh], 1.1 * (c(k) - c(sh)), atol=1e-12)
            np.testing.assert_allclose(arms[0.5][k], 0.5 * (arms[0.0][k] + arms[1.0][k]), atol=1e-12)


def test_a_full_root_blend_brings_the_retargeted_elbows_nearer_the_scaled_human_elbows(tmp_path):
    m, h1 = _walk(tmp_path), load_h1()
    human = {k: m.canonical(k) for k in ROBOT_KEYPOINTS}
    err = {}
    for b in (0.0, 1.0):
        robot = retarget(m, dataclasses.replace(preset_for("lafan1"), arm_root_blend=b))
        start = int(robot.meta["source_start_frame"])
        res, _ = keypoint_residuals(
            robot_kinematics(robot, h1).points_w, {k: v[start : start + robot.num_frames] for k, v in human.items()}
        )
        err[b] = np.mean([np.linalg.norm(res[f"{s}_elbow"], axis=-1).mean() for s in ("left", "right")])
    assert err[1.0] < err[0.0] - 0.005
