"""Quality metrics of an H1 motion, ours or made elsewhere (e.g. Unitree's CSV), as a physics policy meets it.

Every metric is a pure function of arrays; :func:`evaluate` collects them into one flat dict
(``motionkit evaluate --json``). Definitions (all lengths in m, the floor at z = 0):

- **geometry contact**: a foot is in contact when its lowest collision point is under 2 cm.
  ``slide_geom_mps`` is the mean horizontal speed of the foot body in geometry contact.
- **label contact**: stance from the source's foot labels (or the motion's own, or its feet).
  ``foot_slide_mps`` is the mean horizontal foot speed in label stance; ``floating_frac_gt_2cm``
  the share of label-stance frames with the foot more than 2 cm up.
- **swing clearance**: the 90th percentile over frames of each foot's lowest point, averaged over
  both feet (``clearance_p90_m``). With a source: the same statistic of the scaled human foot
  (the lower of heel and toe heights above their stance levels, scaled by the leg scale),
  ``human_clearance_p90_m``, and their ratio.
- **skimming**: the share of foot-frames with the lowest point 0.5-2 cm up and the foot moving
  faster than 0.5 m/s horizontally (``skim_frac``).
- **trunk / pelvis pitch and roll error** (deg, mean absolute): the robot's torso and pelvis
  against the human's trunk (hip centre -> neck) and pelvis (hip line, hip centre -> spine)
  frames, each in its own heading frame and relative to its neutral stance (the robot's nominal
  pose; the human's T-pose frame when the take has one, else upright for the trunk and the
  clip's median pelvis-to-trunk offset for the pelvis).
- **keypoint error**: hips, knees, ankles, shoulders, elbows (and wrists in ``_all_with_hands``)
  relative to the pelvis (hip centre), in the heading frame from the hip line, after one best
  uniform scale of the human set onto the robot's per clip; mean distance per group
  (``legs`` hips/knees/ankles, ``arms`` shoulders/elbows, ``all``).
- limits, penetration (lowest point below 0), joint acceleration and jerk percentiles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from motionkit.retarget.config import RetargetConfig, preset_for
from motionkit.retarget.contacts import clean_mask
from motionkit.retarget.keypoints import human_foot_heights
from motionkit.retarget.targets import build_targets
from motionkit.robot.feet import FootGeometry
from motionkit.robot.h1 import FOOT_BODIES, H1Model, h1_tree, load_h1
from motionkit.robot.kinematics import forward_kinematics
from motionkit.robot.motion import RobotMotion
from motionkit.rotations import heading_from_hips, quat_rotate_inv
from motionkit.source.measure import is_tpose
from motionkit.source.motion import Motion

Array = NDArray[np.float64]

PENETRATION_TOL = 0.01
CONTACT_HEIGHT = 0.02
SKIM_BAND = (0.005, 0.02)
SKIM_SPEED = 0.5

ROBOT_KEYPOINTS: dict[str, str] = {
    "left_hip": "left_hip_pitch_link",
    "right_hip": "right_hip_pitch_link",
    "left_knee": "left_knee_link",
    "right_knee": "right_knee_link",
    "left_ankle": "left_ankle_link",
    "right_ankle": "right_ankle_link",
    "left_shoulder": "left_shoulder_roll_link",
    "right_shoulder": "right_shoulder_roll_link",
    "left_elbow": "left_elbow_link",
    "right_elbow": "right_elbow_link",
}
"""Canonical human joint -> the H1 body whose origin is that joint."""
KEYPOINT_GROUPS = {
    "legs": ("left_hip", "right_hip", "left_knee", "right_knee", "left_ankle", "right_ankle"),
    "arms": ("left_shoulder", "right_shoulder", "left_elbow", "right_elbow"),
}


@dataclass(frozen=True)
class RobotKinematics:
    """FK of a robot motion: what the metrics read (T frames)."""

    points_w: dict[str, Array]  # canonical keypoint name -> (T, 3)
    pelvis_rot: Array  # (T, 3, 3)
    torso_rot: Array  # (T, 3, 3)
    feet_low: Array  # (T, 2) lowest collision point z of each foot
    feet_vel_xy: Array  # (T, 2) horizontal speed of each foot body


def robot_kinematics(motion: RobotMotion, h1: H1Model | None = None) -> RobotKinematics:
    """One batched FK over the clip (:mod:`motionkit.robot.kinematics`)."""
    h1 = h1 or load_h1()
    tree = h1_tree()
    qpos = motion.qpos()
    poses = forward_kinematics(tree, qpos)
    feet = FootGeometry.from_model(h1.model)
    dt = 1.0 / motion.fps
    fb = [tree.body_id(b) for b in FOOT_BODIES]
    vel = np.gradient(poses.pos_w[:, fb, :2], dt, axis=0) if motion.num_frames > 1 else np.zeros((1, 2, 2))
    return RobotKinematics(
        {k: poses.pos_w[:, tree.body_id(b)] for k, b in ROBOT_KEYPOINTS.items()},
        poses.rot_w[:, tree.body_id("pelvis")],
        poses.rot_w[:, tree.body_id("torso_link")],
        feet.sole_heights(poses.pos_w, poses.rot_w),
        np.linalg.norm(vel, axis=-1),
    )


# ----------------------------------------------------------------------------- heading frames and tilts


def pitch_roll_deg(up: Array, heading: Array) -> Array:
    """(T, 2) pitch (forward lean +) and roll (lean to the left +) in degrees of ``up`` vectors (T, 3)."""
    u = quat_rotate_inv(heading, up)
    return np.degrees(np.stack([np.arctan2(u[:, 0], u[:, 2]), np.arctan2(-u[:, 1], u[:, 2])], -1))


def human_tilts(source: Motion) -> dict[str, Array]:
    """(T, 2) pitch/roll of the human trunk (hip centre -> neck) and pelvis (hip centre -> spine)."""
    c = source.canonical
    hip_c = 0.5 * (c("left_hip") + c("right_hip"))
    hq = heading_from_hips(c("left_hip"), c("right_hip"))
    return {"trunk": pitch_roll_deg(c("neck") - hip_c, hq), "pelvis": pitch_roll_deg(c("spine") - hip_c, hq)}


def human_neutral(source: Motion, tilts: dict[str, Array]) -> dict[str, Array]:
    """The human's neutral (2,) pitch/roll of trunk and pelvis: from the take's T-pose frame (frame 0)
    when it has one; else upright for the trunk and the median pelvis-to-trunk offset for the pelvis."""

    if source.num_frames and is_tpose(source, 0):
        return {k: v[0] for k, v in human_tilts(source.slice(0, 1)).items()}
    return {"trunk": np.zeros(2), "pelvis": np.median(tilts["pelvis"] - tilts["trunk"], axis=0)}


def robot_tilts(kin: RobotKinematics) -> dict[str, Array]:
    hq = heading_from_hips(kin.points_w["left_hip"], kin.points_w["right_hip"])
    return {"trunk": pitch_roll_deg(kin.torso_rot[:, :, 2], hq), "pelvis": pitch_roll_deg(kin.pelvis_rot[:, :, 2], hq)}


def tilt_errors(robot: dict[str, Array], human: dict[str, Array], neutral_h: dict[str, Array]) -> dict[str, float]:
    out = {}
    for k in ("trunk", "pelvis"):
        e = np.abs(robot[k] - (human[k] - neutral_h[k]))
        out[f"{k}_pitch_err_deg"], out[f"{k}_roll_err_deg"] = float(e[:, 0].mean()), float(e[:, 1].mean())
        out[f"{k}_pitch_robot_deg"], out[f"{k}_pitch_human_deg"] = (
            float(robot[k][:, 0].mean()),
            float((human[k] - neutral_h[k])[:, 0].mean()),
        )
    return out


# ----------------------------------------------------------------------------- keypoints


def keypoint_residuals(robot: dict[str, Array], human: dict[str, Array]) -> tuple[dict[str, Array], float]:
    """(robot - s * human) per keypoint, (T, 3) each, relative to each side's hip centre in its hip heading frame (x forward,
    y left, z up), with s the least-squares uniform scale of human -> robot over all keypoints; and s."""

    def local(p: dict[str, Array]) -> dict[str, Array]:
        hip_c = 0.5 * (p["left_hip"] + p["right_hip"])
        hq = heading_from_hips(p["left_hip"], p["right_hip"])
        return {k: quat_rotate_inv(hq, v - hip_c) for k, v in p.items()}

    names = [k for k in ROBOT_KEYPOINTS if k in human]
    r, h = local({k: robot[k] for k in names}), local({k: human[k] for k in names})
    rr, hh = np.stack([r[k] for k in names], 1), np.stack([h[k] for k in names], 1)  # (T, K, 3)
    s = float(np.sum(rr * hh) / max(np.sum(hh * hh), 1e-12))  # least-squares uniform scale
    return {k: rr[:, i] - s * hh[:, i] for i, k in enumerate(names)}, s


def keypoint_errors(robot: dict[str, Array], human: dict[str, Array]) -> dict[str, float]:
    """Mean distance per keypoint group (:data:`KEYPOINT_GROUPS`) and over all (:func:`keypoint_residuals`)."""
    res, s = keypoint_residuals(robot, human)
    by = {k: float(np.linalg.norm(d, axis=-1).mean()) for k, d in res.items()}
    out = {f"keypoint_err_{g}_m": float(np.mean([by[k] for k in ks if k in by])) for g, ks in KEYPOINT_GROUPS.items()}
    out["keypoint_err_all_m"] = float(np.mean(list(by.values())))
    out["keypoint_scale"] = s
    return out


# ----------------------------------------------------------------------------- feet


def foot_metrics(kin: RobotKinematics, stance: NDArray[np.bool_] | None) -> dict[str, float]:
    low, speed = kin.feet_low, kin.feet_vel_xy
    geo = low < CONTACT_HEIGHT
    depth = np.maximum(-low, 0.0)
    skim = (low > SKIM_BAND[0]) & (low < SKIM_BAND[1]) & (speed > SKIM_SPEED)
    out = {
        "penetration_max_m": float(depth.max(initial=0.0)),
        "penetration_frac_gt_1cm": float((depth.max(axis=1) > PENETRATION_TOL).mean()),
        "contact_geom_frac": float(geo.mean()),
        "slide_geom_mps": float(speed[geo].mean()) if geo.any() else 0.0,
        "clearance_p90_m": float(np.mean([np.percentile(low[:, k], 90) for k in range(2)])),
        "skim_frac": float(skim.mean()),
    }
    if stance is not None:
        st = stance[: low.shape[0]].astype(bool)
        out["foot_slide_mps"] = float(speed[st].mean()) if st.any() else 0.0
        out["floating_frac_gt_2cm"] = float((low[st] > CONTACT_HEIGHT).mean()) if st.any() else 0.0
        out["stance_frac"] = float(st.mean())
    return out


def detect_robot_stance(kin: RobotKinematics) -> NDArray[np.bool_]:
    """Stance from the robot's own feet (used only when neither labels nor a source are given)."""
    st = (kin.feet_low < 0.04) & (kin.feet_vel_xy < 0.3)
    return np.stack([clean_mask(st[:, k], 3, 2) for k in range(2)], -1)


# ----------------------------------------------------------------------------- joints


def limit_violations(motion: RobotMotion, h1: H1Model, tol: float = 1e-6) -> tuple[int, float]:
    """(count of joint samples outside limits, max excess in rad)."""
    lo, hi = h1.joint_limits[:, 0], h1.joint_limits[:, 1]
    excess = np.maximum(lo - motion.joint_pos, 0) + np.maximum(motion.joint_pos - hi, 0)
    return int((excess > tol).sum()), float(excess.max(initial=0.0))


def smoothness(motion: RobotMotion) -> tuple[float, float]:
    """95th percentiles of |joint acceleration| (rad/s^2) and |joint jerk| (rad/s^3)."""
    q = motion.joint_pos
    dt = 1.0 / motion.fps
    if q.shape[0] < 4:
        return 0.0, 0.0
    acc = np.diff(q, 2, axis=0) / dt**2
    jerk = np.diff(q, 3, axis=0) / dt**3
    return float(np.percentile(np.abs(acc), 95)), float(np.percentile(np.abs(jerk), 95))


# ----------------------------------------------------------------------------- all


def evaluate(
    motion: RobotMotion,
    source: Motion | None = None,
    cfg: RetargetConfig | None = None,
    h1: H1Model | None = None,
    stance: NDArray[np.bool_] | None = None,
    source_start: int | None = None,
) -> dict[str, float]:
    """All metrics of ``motion`` (see the module doc). Label stance comes from ``stance``, else the
    source, else the motion's labels, else its own feet.

    ``source_start`` is the source frame of the motion's first frame (default: the motion's
    ``meta['source_start_frame']``, 0 for motions made elsewhere).
    """

    h1 = h1 or load_h1()
    take = source
    if source is not None:
        start = source_start if source_start is not None else int(motion.meta.get("source_start_frame", 0))
        source = source.slice(start, start + motion.num_frames)
    cfg = cfg or preset_for(
        source.mapping.name if source is not None and source.mapping else None, source.fps if source is not None else None
    )
    n = motion.num_frames if source is None else min(motion.num_frames, source.num_frames)
    motion = motion.slice(0, n)
    kin = robot_kinematics(motion, h1)
    targets = build_targets(source.slice(0, n), cfg, h1) if source is not None else None
    if stance is None and targets is not None:
        stance = targets.stance
    if stance is None:
        stance = motion.contacts
    if stance is None:
        stance = detect_robot_stance(kin)
    count, excess = limit_violations(motion, h1)
    acc, jerk = smoothness(motion)
    out: dict[str, float] = {
        "frames": float(n),
        "limit_violations": float(count),
        "limit_max_excess_rad": excess,
        **foot_metrics(kin, stance),
        "acc_p95": acc,
        "jerk_p95": jerk,
    }
    if source is not None and targets is not None and take is not None:
        src = source.slice(0, n)
        h_tilt = human_tilts(src)
        out.update(tilt_errors(robot_tilts(kin), h_tilt, human_neutral(take, h_tilt)))
        out.update(keypoint_errors(kin.points_w, {k: src.canonical(k) for k in ROBOT_KEYPOINTS}))
        hz = human_foot_heights(src, targets.leg_scale)
        out["human_clearance_p90_m"] = float(np.mean([np.percentile(hz[:, k], 90) for k in range(2)]))
        out["clearance_ratio"] = out["clearance_p90_m"] / max(out["human_clearance_p90_m"], 1e-6)
    return out
