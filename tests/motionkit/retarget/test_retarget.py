"""Retargeting: analytic (robot-shaped source), limits, contacts, formats, bad input."""

from __future__ import annotations

import dataclasses
import tracemalloc

import mujoco
import numpy as np
import pytest

from motionkit.data.formats import read_motion, read_unitree_csv, write_motion
from motionkit.errors import MotionFormatError, RetargetError
from motionkit.retarget import pipeline, preset_for, retarget
from motionkit.retarget.config import ContactConfig
from motionkit.retarget.contacts import (
    blend_locked,
    clean_mask,
    detect_stance,
    frames_from_stance,
    held_runs,
    lock_feet,
    lock_weights,
    lowest_foot_height,
    run_weights,
    runs,
    swing_ceiling,
    swing_floor,
)
from motionkit.retarget.quality import evaluate
from motionkit.retarget.targets import build_targets
from motionkit.robot.h1 import h1_tree, load_h1
from motionkit.robot.kinematics import forward_kinematics
from motionkit.robot.motion import RobotMotion
from motionkit.source.ingest import load_bvh
from motionkit.source.mapping import CANONICAL_JOINTS, SkeletonMapping
from motionkit.source.motion import Motion
from motionkit.source.synthetic import GaitConfig, write_gait_bvh

# canonical joint <- (H1 body or site, offset in its frame)
ROBOT_POINTS = {
    "pelvis": ("pelvis", (0.0, 0.0, 0.0)),
    "left_hip": ("left_hip_pitch_link", (0.0, 0.0, 0.0)),
    "right_hip": ("right_hip_pitch_link", (0.0, 0.0, 0.0)),
    "left_knee": ("left_knee_link", (0.0, 0.0, 0.0)),
    "right_knee": ("right_knee_link", (0.0, 0.0, 0.0)),
    "left_ankle": ("left_ankle_link", (0.0, 0.0, 0.0)),
    "right_ankle": ("right_ankle_link", (0.0, 0.0, 0.0)),
    "left_toe": ("left_ankle_link", (0.15, 0.0, -0.05)),
    "right_toe": ("right_ankle_link", (0.15, 0.0, -0.05)),
    "spine": ("pelvis", (0.039468, 0.0, 0.2)),
    "chest": ("torso_link", (0.039468, 0.0, 0.35)),
    "neck": ("torso_link", (0.039468, 0.0, 0.5)),
    "head": ("head", (0.0, 0.0, 0.0)),
    "left_shoulder": ("left_shoulder_roll_link", (0.0, 0.0, 0.0)),
    "right_shoulder": ("right_shoulder_roll_link", (0.0, 0.0, 0.0)),
    "left_elbow": ("left_elbow_link", (0.0, 0.0, 0.0)),
    "right_elbow": ("right_elbow_link", (0.0, 0.0, 0.0)),
    "left_wrist": ("left_hand", (0.0, 0.0, 0.0)),
    "right_wrist": ("right_hand", (0.0, 0.0, 0.0)),
}


def robot_shaped_motion(n: int = 60, fps: float = 30.0) -> tuple[Motion, np.ndarray]:
    """A source made from the H1's own FK: standing, feet fixed, arms and knees moving."""
    h1 = load_h1()
    m, d = h1.model, mujoco.MjData(h1.model)
    t = np.arange(n) / fps
    qs = np.zeros((n, m.nq))
    qs[:, 3] = 1.0
    idx = {j: 7 + k for k, j in enumerate(h1.joint_names)}
    bend = 0.25 + 0.15 * np.sin(2 * np.pi * 0.5 * t)
    for side in ("left", "right"):
        qs[:, idx[f"{side}_hip_pitch"]] = -bend
        qs[:, idx[f"{side}_knee"]] = 2 * bend
        qs[:, idx[f"{side}_ankle"]] = -bend
        qs[:, idx[f"{side}_shoulder_pitch"]] = 0.4 * np.sin(2 * np.pi * 0.7 * t)
        qs[:, idx[f"{side}_elbow"]] = 0.8 + 0.3 * np.sin(2 * np.pi * 0.5 * t)
    qs[:, idx["left_shoulder_roll"]] = 0.2
    qs[:, idx["right_shoulder_roll"]] = -0.2
    pos = np.zeros((n, len(CANONICAL_JOINTS), 3))
    for i in range(n):
        d.qpos[:] = qs[i]
        mujoco.mj_kinematics(m, d)
        sole = min(d.site("left_sole").xpos[2], d.site("right_sole").xpos[2])
        d.qpos[2] -= sole
        qs[i, 2] = d.qpos[2]
        mujoco.mj_kinematics(m, d)
        for k, c in enumerate(CANONICAL_JOINTS):
            name, off = ROBOT_POINTS[c]
            sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, name)
            if sid >= 0:
                xp, xm = d.site_xpos[sid], d.site_xmat[sid].reshape(3, 3)
            else:
                b = m.body(name).id
                xp, xm = d.xpos[b], d.xmat[b].reshape(3, 3)
            pos[i, k] = xp + xm @ np.array(off)
    mapping = SkeletonMapping("h1_points", 1.0, "z", {c: c for c in CANONICAL_JOINTS})
    quats = np.tile([1.0, 0, 0, 0], (n, len(CANONICAL_JOINTS), 1))
    motion = Motion(
        CANONICAL_JOINTS, np.full(len(CANONICAL_JOINTS), -1), fps, np.zeros((19, 3)), pos, quats, "robot_shaped", mapping
    )
    return motion, qs


def test_robot_shaped_source_retargets_with_near_zero_error():
    motion, _ = robot_shaped_motion()
    cfg = dataclasses.replace(preset_for(None), scale=1.0, leg_scale=1.0, skip_tpose=False, smoothing_sigma=0.0)
    r = retarget(motion, cfg)
    q = evaluate(r, motion, cfg)
    assert q["keypoint_err_legs_m"] < 0.01
    assert q["keypoint_err_arms_m"] < 0.02
    assert q["limit_violations"] == 0
    assert q["penetration_max_m"] < 1e-6


def test_limits_hold_on_a_clip_built_to_push_them(tmp_path):
    # deep squat-walk at high speed and a sharp turn: IK would want knees and hips past their range
    p = write_gait_bvh(tmp_path / "fast.bvh", GaitConfig(speed=3.5, duration=2.0, yaw_rate=2.5))
    motion = load_bvh(p)
    cfg = dataclasses.replace(preset_for("lafan1"), scale=0.6, leg_scale=1.4)  # proportions far off
    r = retarget(motion, cfg)
    h1 = load_h1()
    assert (r.joint_pos >= h1.joint_limits[:, 0] - 1e-9).all() and (r.joint_pos <= h1.joint_limits[:, 1] + 1e-9).all()
    dq = np.abs(np.diff(r.joint_pos, axis=0)) * r.fps
    assert (dq <= h1.velocity_limits * 1.05 + 1e-6).all()


def test_stance_feet_stay_put(tmp_path):
    p = write_gait_bvh(tmp_path / "walk.bvh", GaitConfig(speed=1.0, duration=4.0))
    motion = load_bvh(p)
    r = retarget(motion)
    q = evaluate(r, motion)
    assert q["stance_frac"] > 0.2
    assert q["foot_slide_mps"] < 0.1
    assert q["penetration_max_m"] < 0.01 and q["penetration_frac_gt_1cm"] == 0.0
    assert q["limit_violations"] == 0


def test_contact_helpers():
    m = np.array([0, 1, 1, 0, 1, 1, 1, 0, 0, 0, 1, 0], bool)
    assert runs(m) == [(1, 3), (4, 7), (10, 11)]
    c = clean_mask(m, min_run=2, max_gap=1)
    assert runs(c) == [(1, 7)]
    w = lock_weights(np.array([0, 0, 1, 1, 0, 0, 0], bool), blend_frames=2)
    np.testing.assert_allclose(w[0], [1 / 3, 2 / 3, 1, 1, 2 / 3, 1 / 3, 0])
    # a short swing between two stances: overlapping ramps are normalised, no jump
    w2 = lock_weights(np.array([1, 1, 0, 0, 1, 1], bool), blend_frames=2)
    np.testing.assert_allclose(w2.sum(axis=0), 1.0)
    np.testing.assert_allclose(w2[0], [1, 1, 2 / 3, 1 / 3, 0, 0])


def test_a_swing_foot_keeps_its_clearance_from_the_floor():
    stance = np.array([1, 1, 0, 0, 0, 0, 0, 0, 1, 1], bool)
    np.testing.assert_array_equal(frames_from_stance(stance), [0, 0, 1, 2, 3, 3, 2, 1, 0, 0])
    z = np.full(10, 0.07)  # a flat foot frame at its standing height throughout: a swing that never lifts
    low = np.full(10, -0.07)  # its lowest point 7 cm below the frame
    lifted = swing_floor(z, low, stance, clearance=0.03, ramp_frames=3)
    np.testing.assert_allclose(lifted + low, [0, 0, 0.01, 0.02, 0.03, 0.03, 0.02, 0.01, 0, 0], atol=1e-12)
    high = np.full(10, 0.2)  # a foot already higher is left alone; clearance 0 keeps only the floor itself
    np.testing.assert_array_equal(swing_floor(high, low, stance, 0.03, 3), high)
    np.testing.assert_array_equal(swing_floor(z, low, stance, 0.0, 3), z)
    sunk = np.full(10, 0.05)  # lowest point 2 cm under the floor: raised to it, in stance too
    np.testing.assert_allclose(swing_floor(sunk, low, stance, 0.0, 3) + low, 0.0, atol=1e-12)
    no_stance = swing_floor(z[:2], low[:2], np.zeros(2, bool), 0.03, 3)  # a foot that never stands swings clear
    np.testing.assert_allclose(no_stance + low[:2], 0.03)


def test_a_swing_foot_rises_no_higher_than_the_ceiling_from_the_human_foot():
    ankle = np.array([0.08, 0.08, 0.15, 0.20, 0.12, 0.08])  # a heel that rises by 12 cm ...
    toe = np.array([0.02, 0.02, 0.02, 0.05, 0.03, 0.02])  # ... while the toe rolls and lifts 3 cm at most
    human_low = lowest_foot_height(ankle, toe)
    np.testing.assert_allclose(human_low, [0, 0, 0, 0.03, 0.01, 0], atol=1e-12)  # the lower of heel and toe
    z = np.array([0.07, 0.07, 0.14, 0.19, 0.11, 0.07])  # a flat H1 foot that follows the ankle
    low = np.full(6, -0.07)
    capped = swing_ceiling(z, low, human_low, factor=2.0, lowest=0.035)
    np.testing.assert_allclose(capped + low, [0, 0, 0.035, 0.06, 0.035, 0], atol=1e-12)  # 2x the human's, 3.5 cm at least
    np.testing.assert_array_equal(swing_ceiling(z, low, human_low, factor=0.0, lowest=0.035), z)  # 0: off
    assert np.all(capped <= z)  # it only lowers


def test_blended_locks_equal_the_dense_weights():
    rng = np.random.default_rng(3)
    for t in (1, 2, 7, 40):
        for blend in (0, 1, 3):
            stance = rng.random(t) < 0.5
            stance[[0, -1]] = True  # stances at both ends of the take
            rs = runs(stance)
            locked, free = rng.normal(size=(len(rs), 3)), rng.normal(size=(t, 3))
            w = run_weights(rs, t, blend)
            np.testing.assert_allclose(blend_locked(rs, locked, free, blend), w.T @ locked + (1 - w.sum(0))[:, None] * free)


def test_foot_locks_cost_memory_in_proportion_to_the_take_not_to_take_x_steps():
    t = 20_000
    stance = (np.arange(t) % 32) < 20  # 625 steps
    pos = np.zeros((t, 3))
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (t, 1))
    tracemalloc.start()
    lock_feet(pos, quat, stance, 0.07, blend_frames=2, hold_frames=2)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 20 * 2**20  # a (steps, frames) weight matrix alone would be 95 MiB


def test_the_post_ik_checks_in_passes_equal_one_pass(monkeypatch, tmp_path):
    """Sole heights and tracking errors computed in 7-frame passes (chunk edges everywhere) equal one pass."""
    h1, cfg = load_h1(), preset_for("lafan1")
    m = load_bvh(write_gait_bvh(tmp_path / "w.bvh", GaitConfig(speed=1.0, duration=1.0)))
    qpos = pipeline.solve(build_targets(m, cfg, h1), m.fps, cfg, h1)
    targets = build_targets(m, cfg, h1)
    motion = RobotMotion.from_qpos(qpos, m.fps)
    whole = pipeline.sole_heights(h1, motion), pipeline.tracking_errors(h1, qpos, targets.positions_w, cfg)
    monkeypatch.setattr(pipeline, "FK_CHUNK", 7)
    parts = pipeline.sole_heights(h1, motion), pipeline.tracking_errors(h1, qpos, targets.positions_w, cfg)
    assert qpos.shape[0] > 3 * 7 and whole[1].max() > 0
    for a, b in zip(whole, parts, strict=True):
        np.testing.assert_allclose(a, b, atol=1e-12)


def test_fast_frames_are_those_whose_targets_travel_far_against_the_pelvis():
    cfg = dataclasses.replace(preset_for("lafan1"), fast_travel=0.1)
    names = [t.robot_frame for t in cfg.targets]
    pos = np.zeros((5, len(names), 3))
    pos[:, :, 0] = np.arange(5)[:, None] * 1.0  # the whole body translates 1 m per frame: no target moves against the pelvis
    pos[:, names.index("left_ankle_link"), 2] = [0.0, 0.05, 0.25, 0.3, 0.3]  # a foot: 5, 20, 5, 0 cm against it
    assert pipeline.fast_frames(pos, cfg).tolist() == [False, False, True, False, False]
    assert not pipeline.fast_frames(pos, dataclasses.replace(cfg, warm_start_velocity=0.0)).any()


@pytest.fixture(scope="module")
def fast_walk(tmp_path_factory):
    """A 2.5 m/s synthetic walk's targets, with its fast frames, and the IK solved with and without the prediction."""
    h1, cfg = load_h1(), preset_for("lafan1")
    m = load_bvh(write_gait_bvh(tmp_path_factory.mktemp("fast") / "w.bvh", GaitConfig(speed=2.5, duration=2.0)))
    targets = build_targets(m, cfg, h1)
    plain = dataclasses.replace(cfg, warm_start_velocity=0.0)
    solved = {c: pipeline.solve(targets, m.fps, c, h1) for c in (cfg, plain)}
    return h1, cfg, plain, m, targets, pipeline.fast_frames(targets.positions_w, cfg), solved


def test_fast_frames_start_from_a_prediction_that_reaches_their_targets(fast_walk):
    """Kills the predicted start: one linearised step from the previous pose lags a fast-swinging foot."""
    h1, cfg, plain, m, targets, fast, solved = fast_walk
    tree = h1_tree()
    feet = [k for k, t in enumerate(cfg.targets) if t.robot_frame.endswith("ankle_link")]

    def foot_error(qpos):
        pos_w = forward_kinematics(tree, qpos).pos_w
        return np.max(
            [
                np.linalg.norm(pos_w[:, tree.body_id(cfg.targets[k].robot_frame)] - targets.positions_w[:, k], axis=1)
                for k in feet
            ],
            0,
        )

    assert len(feet) == 2 and fast.sum() >= 10
    assert foot_error(solved[cfg])[fast].mean() < 0.85 * foot_error(solved[plain])[fast].mean()


def test_a_predicted_start_keeps_the_joint_speed_and_position_limits(fast_walk):
    h1, cfg, plain, m, _, fast, solved = fast_walk
    qpos = solved[cfg]
    assert np.abs(qpos[fast, 7:] - solved[plain][fast, 7:]).max() > 1e-3  # the prediction ran
    step = np.abs(np.diff(qpos[:, 7:], axis=0))
    assert (step <= h1.velocity_limits * cfg.velocity_limit_scale / m.fps + 1e-9).all()
    lo, hi = h1.joint_limits[:, 0], h1.joint_limits[:, 1]
    assert (qpos[:, 7:] >= lo - 1e-5).all() and (qpos[:, 7:] <= hi + 1e-5).all()  # the IK itself, before any clip


def test_presets_keep_their_widths_in_time_at_any_frame_rate():
    from motionkit.retarget.config import at_fps

    base = preset_for("lafan1")
    at120 = preset_for(None, 120.0)
    assert at120.smoothing_sigma == pytest.approx(4 * base.smoothing_sigma)
    c, c120 = base.contact, at120.contact
    assert (c120.min_stance_frames, c120.max_gap_frames, c120.blend_frames) == (
        4 * c.min_stance_frames,
        4 * c.max_gap_frames,
        4 * c.blend_frames,
    )
    assert (c120.hold_frames, c120.swing_ramp_frames) == (4 * c.hold_frames, 4 * c.swing_ramp_frames)
    assert (
        preset_for("cmu") == preset_for("cmu", 120.0) and preset_for("cmu").contact.min_stance_frames == 4 * c.min_stance_frames
    )
    assert at_fps(base, 30.0) == base and at_fps(base, 10.0).contact.max_gap_frames >= 1


def test_a_sprint_stance_is_found_from_one_sided_speed_and_the_body_speed():
    """A foot that stands 3 frames at 30 fps inside a 4 m/s stride, creeping at 0.5 m/s as mocap feet do: central
    differences over its edges include the stride, and 0.5 m/s is over the fixed threshold; the slower one-sided
    difference and a threshold from the body's speed find all three frames, and only those."""
    fps, step, creep = 30.0, 4.0 / 30.0, 0.5 / 30.0
    stand = 1.6 + creep * np.arange(3)
    x = np.concatenate([1.6 - step * np.arange(12, 0, -1), stand, stand[-1] + step * np.arange(1, 16)])
    t = len(x)
    z = np.full(t, 0.15)
    z[12:15], z[11], z[15] = 0.0, 0.02, 0.02  # down onto the floor, three frames on it, off again
    foot = np.stack([x, np.zeros(t), z], 1)
    body = np.full(t, 4.0)
    cc = ContactConfig(min_stance_frames=2)
    central = detect_stance(foot, foot, fps, cc, body)
    one_sided = detect_stance(foot, foot, fps, dataclasses.replace(cc, one_sided_speed=True))
    both = detect_stance(foot, foot, fps, dataclasses.replace(cc, one_sided_speed=True, speed_threshold_body=0.25), body)
    assert not central[12:15].all() and not one_sided[12:15].any()
    np.testing.assert_array_equal(np.flatnonzero(both), [12, 13, 14])


def test_the_horizontal_hold_never_reaches_the_next_step():
    rs = [(2, 10), (16, 24), (27, 40)]  # swings of 6 and 3 frames
    assert held_runs(rs, 42, hold_frames=4) == [(0, 12), (14, 25), (26, 42)]  # a third of each swing, the ends whole
    t = 42
    stance = np.zeros(t, bool)
    for s, e in rs:
        stance[s:e] = True
    x = np.linspace(0.0, 4.0, t)  # a foot moving forward at a constant speed
    pos = np.stack([x, np.zeros(t), np.full(t, 0.05)], 1)
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (t, 1))
    p, _ = lock_feet(pos, quat, stance, 0.0, blend_frames=0, hold_frames=4)
    for s, e in rs:  # each stance keeps its own lock: the steps stay apart
        assert np.ptp(p[s:e, 0]) == 0.0
    assert len({round(float(p[s, 0]), 6) for s, _ in rs}) == 3
    assert p[13, 0] > p[11, 0] and p[13, 0] < p[15, 0]  # in the swing between, the foot moves on


def test_formats_round_trip(tmp_path):
    motion, _ = robot_shaped_motion(20)
    cfg = dataclasses.replace(preset_for(None), scale=1.0, leg_scale=1.0, skip_tpose=False)
    r = retarget(motion, cfg)
    for fmt, suffix in (("npz", ".npz"), ("unitree-csv", ".csv"), ("gmr-pkl", ".pkl"), ("mjlab-npz", ".mjlab.npz")):
        path = write_motion(r, tmp_path / f"m{suffix}", fmt)
        back = read_motion(path, allow_pickle=fmt == "gmr-pkl")
        if fmt == "mjlab-npz":
            assert back.fps == 50.0
            continue
        np.testing.assert_allclose(back.joint_pos, r.joint_pos, atol=1e-5)
        np.testing.assert_allclose(back.root_pos_w, r.root_pos_w, atol=1e-5)
        assert np.abs(np.abs(np.sum(back.root_quat_w * r.root_quat_w, -1)) - 1).max() < 1e-5
    full = read_motion(tmp_path / "m.npz")
    assert full.meta["config_sha256"] == r.meta["config_sha256"] and full.contacts is not None
    for suffix in (".csv", ".pkl", ".mjlab.npz"):  # alignment with the source travels with every format
        assert read_motion(tmp_path / f"m{suffix}", allow_pickle=True).meta["config_sha256"] == r.meta["config_sha256"]


def test_unitree_csv_read_write_identical(tmp_path):
    rows = np.random.default_rng(0).uniform(-1, 1, (5, 26))
    rows[:, 3:7] /= np.linalg.norm(rows[:, 3:7], axis=1, keepdims=True)
    text = "\n".join(",".join(f"{v:.6f}" for v in r) for r in rows) + "\n"
    src = tmp_path / "u.csv"
    src.write_text(text)
    write_motion(read_unitree_csv(src), tmp_path / "back.csv", "unitree-csv")
    assert (tmp_path / "back.csv").read_text() == text


def test_bad_inputs(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("1,2,3\n")
    with pytest.raises(MotionFormatError, match="columns"):
        read_unitree_csv(bad)
    motion, _ = robot_shaped_motion(2)
    with pytest.raises(RetargetError, match="at least 2"):
        retarget(motion.slice(0, 1), dataclasses.replace(preset_for(None), skip_tpose=False))
    nomap = dataclasses.replace(motion, mapping=None)
    with pytest.raises(RetargetError, match="mapping"):
        retarget(nomap, preset_for(None))


def test_cli_batch_reports_failures_and_skips_up_to_date(tmp_path, capsys):
    from motionkit.cli import main

    good = write_gait_bvh(tmp_path / "in" / "good.bvh", GaitConfig(duration=2.0))
    (tmp_path / "in" / "broken.bvh").write_text("HIERARCHY\n")
    out = tmp_path / "out"
    assert main(["retarget", str(tmp_path / "in"), "--out", str(out)]) == 1
    assert (out / "good.npz").is_file() and not (out / "broken.npz").exists()
    assert "broken.bvh" in capsys.readouterr().err
    assert main(["retarget", str(good), "--out", str(out)]) == 0
    assert "1 up to date" in capsys.readouterr().out
    assert not list(out.glob(".*tmp"))


def test_cli_unwritable_output(tmp_path):
    from motionkit.cli import main

    good = write_gait_bvh(tmp_path / "g.bvh", GaitConfig(duration=1.0))
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["retarget", str(good), "--out", str(blocker / "sub")]) == 2


def test_mink_and_placo_agree(tmp_path):
    p = write_gait_bvh(tmp_path / "walk.bvh", GaitConfig(speed=1.2, duration=3.0, yaw_rate=0.6))
    motion = load_bvh(p)
    cfg = preset_for("lafan1")
    a = retarget(motion, cfg)
    b = retarget(motion, dataclasses.replace(cfg, backend="placo"))
    d = np.abs(a.joint_pos - b.joint_pos)
    assert d.mean() < 0.05 and np.percentile(d, 95) < 0.2
    assert np.abs(a.root_pos_w - b.root_pos_w).max() < 0.05
    assert (b.joint_pos >= load_h1().joint_limits[:, 0] - 1e-9).all()
