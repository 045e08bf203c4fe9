"""Retarget fidelity on locomotion with a known foot height profile (the synthetic walker), and the
alignment facts every output keeps (first source frame, nominal fps, T-pose trim switch)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from motionkit.retarget import preset_for, retarget
from motionkit.retarget.keypoints import human_foot_heights
from motionkit.retarget.quality import evaluate
from motionkit.source.ingest import load_bvh
from motionkit.source.synthetic import GaitConfig, write_gait_bvh


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    p = write_gait_bvh(tmp_path_factory.mktemp("walk") / "walk.bvh", GaitConfig(speed=1.2, duration=6.0))
    m = load_bvh(p)
    return m, retarget(m)


def test_swing_height_is_kept_and_the_trunk_upright(walk):
    m, r = walk
    q = evaluate(r, m)
    assert q["human_clearance_p90_m"] > 0.02  # the walker lifts its feet: the profile is known and nonzero
    assert q["clearance_p90_m"] >= 0.8 * q["human_clearance_p90_m"]
    assert q["trunk_pitch_err_deg"] <= 3.0 and q["trunk_roll_err_deg"] <= 3.0
    assert q["penetration_max_m"] < 0.01 and q["limit_violations"] == 0


def test_holding_the_stance_foot_in_place_while_it_lifts_cuts_slide(walk):
    """Kills the horizontal hold: without it the foot slides along the floor as it lifts and sets down."""
    m, r = walk
    base = preset_for("lafan1")
    no_hold = dataclasses.replace(base, contact=dataclasses.replace(base.contact, hold_frames=0))
    a, b = evaluate(r, m), evaluate(retarget(m, no_hold), m)
    assert a["slide_geom_mps"] < 0.5 * b["slide_geom_mps"] and a["skim_frac"] <= b["skim_frac"]


def test_a_one_frame_swing_ramp_cuts_slide(walk):
    """Kills the short ramp of the swing floor: rising over 3 frames from each stance edge, the foot brushes the
    floor at speed as it lifts and lands."""
    m, r = walk
    base = preset_for("lafan1")
    assert base.contact.swing_ramp_frames == 1
    long_ramp = dataclasses.replace(base, contact=dataclasses.replace(base.contact, swing_ramp_frames=3))
    assert evaluate(r, m)["slide_geom_mps"] < 0.7 * evaluate(retarget(m, long_ramp), m)["slide_geom_mps"]


def test_human_foot_heights_follow_the_lower_of_heel_and_toe(walk):
    m, _ = walk
    h = human_foot_heights(m, 1.0)
    a = m.canonical("left_ankle")[:, 2]
    t = m.canonical("left_toe")[:, 2]
    from motionkit.retarget.contacts import floor_level

    np.testing.assert_allclose(h[:, 0], np.maximum(np.minimum(a - floor_level(a), t - floor_level(t)), 0))


def test_toe_off_does_not_drive_the_toe_into_the_floor(walk):
    """The H1 foot copies toe-up pitch only: in late stance the foot stays flat, its front at or above the floor."""
    m, r = walk
    from motionkit.retarget.quality import robot_kinematics

    kin = robot_kinematics(r)
    assert kin.feet_low.min() > -1e-6
    toe_down = dataclasses.replace(preset_for("lafan1"), toe_down_gain=1.0)
    q_flat, q_down = evaluate(r, m), evaluate(retarget(m, toe_down), m)
    assert q_flat["clearance_p90_m"] > q_down["clearance_p90_m"]


def test_trunk_target_from_the_neck_is_upright_where_the_spine_frame_leans(walk):
    """A spine joint that sways fore and aft under an upright neck (as LaFAN1's spine frames do): the neck-based
    trunk target keeps the robot's torso with the human trunk (hip centre -> neck); a spine-based one follows the sway."""
    m, _ = walk
    pos = m.positions_w.copy()
    t = np.arange(m.num_frames) / m.fps
    pos[:, m.index(m.mapping.joints["spine"]), 0] += 0.06 * np.sin(2 * np.pi * t / 1.5)
    sway = dataclasses.replace(m, positions_w=pos)
    base = preset_for("lafan1")
    neck = evaluate(retarget(sway, base), sway)["trunk_pitch_err_deg"]
    spine = evaluate(retarget(sway, dataclasses.replace(base, trunk_up="spine")), sway)["trunk_pitch_err_deg"]
    assert neck <= 3.0 and spine > neck + 1.0


def test_alignment_facts_and_tpose_switch(walk):
    m, r = walk
    assert m.fps == 30.0  # nominal: the file's frame time is 0.0333333 s
    start = r.meta["source_start_frame"]
    assert start > 0 and r.num_frames == m.num_frames - start and r.meta["source_fps"] == 30.0
    keep = retarget(m, dataclasses.replace(preset_for("lafan1"), skip_tpose=False))
    assert keep.meta["source_start_frame"] == 0 and keep.num_frames == m.num_frames


def test_keypoint_residuals_are_in_the_hip_heading_frame_after_the_uniform_scale():
    from motionkit.retarget.quality import ROBOT_KEYPOINTS, keypoint_errors, keypoint_residuals

    rng = np.random.default_rng(0)
    human = {k: rng.normal(size=(50, 3)) for k in ROBOT_KEYPOINTS}
    human["left_hip"], human["right_hip"] = np.tile([0.0, 0.1, 1.0], (50, 1)), np.tile([0.0, -0.1, 1.0], (50, 1))
    robot = {k: 0.8 * v for k, v in human.items()}  # the same pose at 0.8 the size
    res, s = keypoint_residuals(robot, human)
    assert s == pytest.approx(0.8) and max(float(np.abs(d).max()) for d in res.values()) < 1e-9
    yaw90 = {k: np.stack([-v[:, 1], v[:, 0], v[:, 2]], 1) for k, v in robot.items()}  # robot turned to face +y
    yaw90["left_elbow"] = yaw90["left_elbow"] + np.array([0.0, 0.05, 0.0])  # 5 cm along its own forward axis
    res, _ = keypoint_residuals(yaw90, human)
    assert res["left_elbow"].mean(0)[0] == pytest.approx(0.05, abs=0.01)  # read as forward, not as left
    assert keypoint_errors(yaw90, human)["keypoint_err_arms_m"] > keypoint_errors(robot, human)["keypoint_err_arms_m"]


def test_the_swing_floor_lifts_a_swing_foot_that_brushes_the_floor(tmp_path):
    low_walk = load_bvh(write_gait_bvh(tmp_path / "shuffle.bvh", GaitConfig(speed=1.0, duration=4.0, style="limp")))
    base = preset_for("lafan1")
    off = dataclasses.replace(base, contact=dataclasses.replace(base.contact, swing_clearance=0.0))
    on = dataclasses.replace(base, contact=dataclasses.replace(base.contact, swing_clearance=0.04))
    q_off, q_on = evaluate(retarget(low_walk, off), low_walk), evaluate(retarget(low_walk, on), low_walk)
    assert q_off["skim_frac"] > 0.02  # the limp's stiff leg swings its foot just above the floor
    assert q_on["skim_frac"] < 0.5 * q_off["skim_frac"] and q_on["slide_geom_mps"] < 0.5 * q_off["slide_geom_mps"]
    assert q_on["penetration_max_m"] < 0.005


def test_the_swing_ceiling_keeps_a_flat_foot_nearer_the_human_foots_lowest_point(tmp_path):
    """A slow synthetic walk rolls its foot over the toe; the flat H1 foot that follows the ankle lifts higher."""
    walk = load_bvh(write_gait_bvh(tmp_path / "walk.bvh", GaitConfig(speed=0.6, duration=4.0)))
    base = preset_for("lafan1")
    off = dataclasses.replace(base, contact=dataclasses.replace(base.contact, swing_ceiling=0.0))
    q_off, q_on = evaluate(retarget(walk, off), walk), evaluate(retarget(walk, base), walk)
    assert q_on["clearance_ratio"] < 0.95 * q_off["clearance_ratio"]
    assert q_on["penetration_max_m"] < 0.005
