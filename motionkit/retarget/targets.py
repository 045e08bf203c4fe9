"""Scaled keypoint and orientation targets for the robot, from a source motion.

Pure functions over arrays: a :class:`~motionkit.source.motion.Motion` in, a
:class:`Targets` record out (T frames, K targets of the config).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from motionkit.errors import RetargetError
from motionkit.retarget.config import RetargetConfig
from motionkit.retarget.contacts import detect_stance, floor_level, lock_feet, lowest_foot_height, swing_ceiling, swing_floor
from motionkit.robot.h1 import FOOT_SOLE_DEPTH, FootGeometry, H1Model, arm_geometry
from motionkit.rotations import (
    frame_from_y_z,
    matrix_from_quat,
    quat_conj,
    quat_from_axis_angle,
    quat_mul,
    quat_rotate,
    yaw_of,
    yaw_quat,
)
from motionkit.source.measure import human_height
from motionkit.source.motion import Motion

Array = NDArray[np.float64]

# H1 geometry used for the leg scale: hip-pitch joint to ankle joint (thigh + shank).
H1_LEG_LENGTH = 0.8


@dataclass(frozen=True)
class Targets:
    """Per-frame targets of every :class:`BodyTarget` in the config (same order)."""

    positions_w: Array  # (T, K, 3)
    quats_w: Array  # (T, K, 4) wxyz (identity where a target has no orientation)
    stance: NDArray[np.bool_]  # (T, 2) left, right
    scale: float  # body scale used
    leg_scale: float  # leg scale used
    human_height: float  # measured, m
    keypoints_w: dict[str, Array]  # scaled source keypoints (T, 3) by name (before locking)


def human_leg_length(motion: Motion) -> float:
    """Median hip-knee plus knee-ankle distance of both legs (m)."""
    c = motion.canonical

    def d(a: str, b: str) -> float:
        return float(np.median(np.linalg.norm(c(a) - c(b), axis=-1)))

    return 0.5 * (
        d("left_hip", "left_knee") + d("left_knee", "left_ankle") + d("right_hip", "right_knee") + d("right_knee", "right_ankle")
    )


def source_frames(motion: Motion, trunk_up: str = "neck", toe_down_gain: float = 0.0) -> dict[str, Array]:
    """Orientation frames (T, 4) built from keypoint geometry (robot axes: x fwd, y left, z up)."""
    c = motion.canonical
    hip_c = 0.5 * (c("left_hip") + c("right_hip"))
    up = np.array([0.0, 0.0, 1.0])
    if trunk_up not in ("neck", "spine"):
        raise RetargetError(f"trunk_up must be 'neck' or 'spine', not {trunk_up!r}")
    trunk = (c("neck") if trunk_up == "neck" else c("spine")) - hip_c
    frames = {
        "pelvis": frame_from_y_z(c("left_hip") - c("right_hip"), trunk),
        "torso": frame_from_y_z(
            c("left_shoulder") - c("right_shoulder"), c("neck") - (hip_c if trunk_up == "neck" else c("spine"))
        ),
    }
    for side in ("left", "right"):
        d = c(f"{side}_toe") - c(f"{side}_ankle")
        frames[f"{side}_foot"] = _foot_frame(d, up, toe_down_gain)
    return frames


def neutral_correction(frames: dict[str, Array], frame: int) -> dict[str, Array]:
    """Per frame kind, the (4,) rotation that takes frame ``frame`` (a neutral stance) to upright
    in its own heading: right-multiplying a target by it makes that stance give an upright H1."""

    out = {}
    for k, q in frames.items():
        q0 = q[frame]
        heading = yaw_quat(np.asarray(yaw_of(q0)))
        out[k] = quat_mul(quat_conj(q0), heading)
    return out


def _foot_frame(d: Array, up: Array, toe_down_gain: float = 0.0) -> Array:
    """Foot frame: yaw from the ankle->toe direction; pitch relative to its median (neutral) pitch,
    toe-down pitch (positive) scaled by ``toe_down_gain``."""
    horiz = np.linalg.norm(d[:, :2], axis=-1)
    yaw = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    ok = horiz > 0.5 * np.linalg.norm(d, axis=-1)  # toe pointing steeply down: heading ill-defined
    if ok.any() and not ok.all():
        idx = np.arange(d.shape[0])
        yaw = np.interp(idx, idx[ok], yaw[ok])
    pitch = np.arctan2(-d[:, 2], np.linalg.norm(d[:, :2], axis=-1))
    pitch = pitch - np.median(pitch)
    pitch = np.where(pitch > 0, toe_down_gain * pitch, pitch)
    qy = quat_from_axis_angle(up, yaw)
    qp = quat_from_axis_angle(np.array([0.0, 1.0, 0.0]), pitch)
    return quat_mul(qy, qp)


def human_arm_length(motion: Motion) -> float:
    """Median shoulder-elbow plus elbow-wrist distance of both arms (m)."""
    c = motion.canonical
    d = lambda a, b: float(np.median(np.linalg.norm(c(a) - c(b), axis=-1)))
    return 0.5 * sum(d(f"{s}_shoulder", f"{s}_elbow") + d(f"{s}_elbow", f"{s}_wrist") for s in ("left", "right"))


def rerooted_arms(motion: Motion, hip_t: Array, torso_q: Array) -> dict[str, Array]:
    """Shoulder, elbow and wrist targets (T, 3) of both arms: the H1's shoulders on the human trunk frame,
    the human's shoulder-to-elbow and shoulder-to-wrist vectors scaled by the arm-length ratio."""

    geo = arm_geometry()
    k = geo.arm_length / human_arm_length(motion)
    c = motion.canonical
    out: dict[str, Array] = {}
    for side in ("left", "right"):
        sh = hip_t + quat_rotate(torso_q, np.broadcast_to(geo.shoulder_from_hip_center_b[side], hip_t.shape))
        out[f"{side}_shoulder"] = sh
        for j in ("elbow", "wrist"):
            out[f"{side}_{j}"] = sh + k * (c(f"{side}_{j}") - c(f"{side}_shoulder"))
    return out


def _smoothed(motion: Motion, sigma: float) -> Motion:
    """``motion`` with its joint positions Gaussian-smoothed over time (sigma in frames)."""
    from scipy.ndimage import gaussian_filter1d

    motion = motion.slice(0)
    return Motion(**{**motion.__dict__, "positions_w": gaussian_filter1d(motion.positions_w, sigma, axis=0, mode="nearest")})


def _keypoints(motion: Motion, scale: float, leg_scale: float) -> dict[str, Array]:
    """Scaled robot keypoints (T, 3): legs scaled from the floor by ``leg_scale``, the body from the hip centre by
    ``scale``; the sole depth lifts the ankles so the robot's soles meet the floor."""
    c = motion.canonical
    ankle_floor = 0.5 * (floor_level(c("left_ankle")[:, 2]) + floor_level(c("right_ankle")[:, 2]))
    floor = np.array([0.0, 0.0, ankle_floor])
    sole = np.array([0.0, 0.0, FOOT_SOLE_DEPTH])
    hip_c = 0.5 * (c("left_hip") + c("right_hip"))
    hip_t = leg_scale * (hip_c - floor) + sole
    kp: dict[str, Array] = {"hip_center": hip_t, "pelvis": hip_t + scale * (c("pelvis") - hip_c)}
    for n in ("left_knee", "right_knee", "left_ankle", "right_ankle"):
        kp[n] = leg_scale * (c(n) - floor) + sole
    for n in ("left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist", "head"):
        kp[n] = hip_t + scale * (c(n) - hip_c)
    return kp


def human_foot_heights(motion: Motion, leg_scale: float) -> Array:
    """(T, 2) lowest human foot point above its stance level (:func:`~motionkit.retarget.contacts.lowest_foot_height`),
    scaled by ``leg_scale``; left, right."""
    c = motion.canonical
    return np.stack([lowest_foot_height(c(f"{s}_ankle")[:, 2], c(f"{s}_toe")[:, 2]) * leg_scale for s in ("left", "right")], -1)


def build_targets(motion: Motion, cfg: RetargetConfig, h1: H1Model, neutral: dict[str, Array] | None = None) -> Targets:
    """Scaled robot targets for every frame of ``motion`` (see module doc).

    ``neutral`` (from :func:`neutral_correction` on the take's T-pose) makes the human's neutral
    stance give upright robot frames."""
    if motion.mapping is None:
        raise RetargetError(f"{motion.source}: the skeleton has no mapping to canonical joints")
    if motion.num_frames < 2:
        raise RetargetError(f"{motion.source}: clip has {motion.num_frames} frame(s); at least 2 are needed")
    if cfg.target_smoothing_sigma > 0:
        motion = _smoothed(motion, cfg.target_smoothing_sigma)
    c = motion.canonical
    height = human_height(motion)
    scale = cfg.scale if cfg.scale is not None else h1.height / height
    leg_scale = cfg.leg_scale if cfg.leg_scale is not None else H1_LEG_LENGTH / human_leg_length(motion)
    if not (0.2 < scale < 5.0 and 0.2 < leg_scale < 5.0):
        raise RetargetError(f"{motion.source}: implausible scales body={scale:.3f} leg={leg_scale:.3f} (check unit_scale)")
    body_speed = None
    if cfg.contact.speed_threshold_body > 0:
        hip_c = 0.5 * (c("left_hip") + c("right_hip"))
        body_speed = np.linalg.norm(np.gradient(hip_c[:, :2], 1.0 / motion.fps, axis=0), axis=-1)
    stance = np.stack(
        [detect_stance(c(f"{s}_ankle"), c(f"{s}_toe"), motion.fps, cfg.contact, body_speed) for s in ("left", "right")], -1
    )
    kp = _keypoints(motion, scale, leg_scale)
    hip_t = kp["hip_center"]
    frames = source_frames(motion, cfg.trunk_up, cfg.toe_down_gain)
    if neutral is not None:
        frames = {k: quat_mul(q, np.broadcast_to(neutral[k], q.shape)) if k in neutral else q for k, q in frames.items()}
    if cfg.arms == "shoulder":
        kp.update(rerooted_arms(motion, hip_t, frames["torso"]))
    elif cfg.arms != "hips":
        raise RetargetError(f"arms must be 'shoulder' or 'hips', not {cfg.arms!r}")
    t = motion.num_frames
    feet = FootGeometry.from_model(h1.model)
    human_low = human_foot_heights(motion, leg_scale)  # (T, 2), for the swing ceiling
    ident = np.tile([1.0, 0.0, 0.0, 0.0], (t, 1))
    pos = np.zeros((t, len(cfg.targets), 3))
    quat = np.zeros((t, len(cfg.targets), 4))
    for k, tgt in enumerate(cfg.targets):
        if tgt.source not in kp:
            raise RetargetError(f"target {tgt.robot_frame!r}: unknown source keypoint {tgt.source!r}")
        q = frames[tgt.orientation] if tgt.orientation != "none" else ident
        p = kp[tgt.source] + quat_rotate(q, np.broadcast_to(np.array(tgt.offset_b), (t, 3)))
        if tgt.source.endswith("_ankle"):
            p[:, 2] = np.maximum(p[:, 2], FOOT_SOLE_DEPTH)  # never below the floor
            cc = cfg.contact
            if cc.lock:
                side = 0 if tgt.source.startswith("left") else 1
                p, q = lock_feet(p, q, stance[:, side], FOOT_SOLE_DEPTH, cc.blend_frames, cc.hold_frames)
                low = feet.lowest_offsets(side, matrix_from_quat(q))
                p[:, 2] = swing_ceiling(p[:, 2], low, human_low[:, side], cc.swing_ceiling, cc.swing_ceiling_min)
                p[:, 2] = swing_floor(p[:, 2], low, stance[:, side], cc.swing_clearance, cc.swing_ramp_frames)
        pos[:, k] = p
        quat[:, k] = q
    return Targets(pos, quat, stance, float(scale), float(leg_scale), float(height), kp)
