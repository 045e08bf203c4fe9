"""What every frame's targets need from the whole take: body measures, stances and the feet's targets.

:func:`take_stats` reads the take once, through its mapped joints only (smoothed as the targets are), and
returns a :class:`TakeStats`: scalars, the (T, 2) stance masks and the ankle targets (T, 3) and (T, 4),
whose stance locks blend each stance run over its own frames. The other targets are frame-local and are
built a window at a time (:func:`motionkit.retarget.targets.window_targets`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from motionkit.errors import RetargetError
from motionkit.retarget.config import BodyTarget, RetargetConfig
from motionkit.retarget.contacts import detect_stance, lock_feet, swing_ceiling, swing_floor
from motionkit.retarget.keypoints import (
    ankle_floor,
    corrected,
    foot_frame,
    human_foot_heights,
    leg_keypoint,
    mapped_joints,
    smoothed,
    trunk_frames,
)
from motionkit.robot.feet import FootGeometry
from motionkit.robot.h1 import FOOT_SOLE_DEPTH, H1_LEG_LENGTH, H1Model, arm_geometry
from motionkit.rotations import matrix_from_quat, quat_rotate
from motionkit.source.measure import human_arm_length, human_height, human_leg_length
from motionkit.source.motion import Motion

Array = NDArray[np.float64]


@dataclass(frozen=True)
class TakeStats:
    """A take's measures and foot targets (T frames), shared by the windows its targets are built in."""

    scale: float  # body scale (H1 height over the human's)
    leg_scale: float  # leg scale (H1 leg length over the human's)
    human_height: float  # measured, m
    arm_ratio: float  # H1 arm length over the human's (the rerooted arms)
    floor_z: float  # the source ankles' floor level, m
    stance: NDArray[np.bool_]  # (T, 2) left, right
    feet: dict[int, tuple[Array, Array]]  # target index -> its (T, 3) positions and (T, 4) wxyz orientations
    foot_frames: dict[str, Array]  # foot frames (T, 4) that other targets follow (none in the presets)
    neutral: dict[str, Array] | None  # per orientation frame, the T-pose's correction (4,)


def is_foot_target(tgt: BodyTarget) -> bool:
    """Targets on an ankle keypoint: floored, stance-locked and swing-limited over the whole take."""
    return tgt.source.endswith("_ankle")


@dataclass(frozen=True)
class TakeMeasures:
    """How a take's human compares with the H1."""

    human_height: float
    """Measured standing height, m."""
    scale: float
    """Body scale: the H1's height over the human's."""
    leg_scale: float
    """Leg scale: the H1's leg length over the human's."""
    arm_ratio: float
    """The H1's arm length over the human's."""


def measures(motion: Motion, cfg: RetargetConfig, h1: H1Model) -> TakeMeasures:
    """The :class:`TakeMeasures` of a smoothed take; :class:`RetargetError` when implausible."""
    height = human_height(motion)
    scale = cfg.scale if cfg.scale is not None else h1.height / height
    leg_scale = cfg.leg_scale if cfg.leg_scale is not None else H1_LEG_LENGTH / human_leg_length(motion)
    if not (0.2 < scale < 5.0 and 0.2 < leg_scale < 5.0):
        raise RetargetError(f"{motion.source}: implausible scales body={scale:.3f} leg={leg_scale:.3f} (check unit_scale)")
    return TakeMeasures(height, scale, leg_scale, arm_geometry().arm_length / human_arm_length(motion))


def stance_masks(motion: Motion, cfg: RetargetConfig) -> NDArray[np.bool_]:
    """(T, 2) stance of the left and right foot of a smoothed take (:func:`~motionkit.retarget.contacts.detect_stance`)."""
    c = motion.canonical
    body_speed = None
    if cfg.contact.speed_threshold_body > 0:
        hip_c = 0.5 * (c("left_hip") + c("right_hip"))
        body_speed = np.linalg.norm(np.gradient(hip_c[:, :2], 1.0 / motion.fps, axis=0), axis=-1)
    return np.stack(
        [detect_stance(c(f"{s}_ankle"), c(f"{s}_toe"), motion.fps, cfg.contact, body_speed) for s in ("left", "right")], -1
    )


def foot_target(
    p: Array, q: Array, side: int, stance: NDArray[np.bool_], human_low: Array, feet: FootGeometry, cfg: RetargetConfig
) -> tuple[Array, Array]:
    """One ankle target (T, 3), (T, 4) made final: never below the floor; with ``cfg.contact.lock``, locked in
    each stance run, its swing held under the scaled human's (``human_low`` (T,)) and clear of the floor."""
    p = p.copy()
    p[:, 2] = np.maximum(p[:, 2], FOOT_SOLE_DEPTH)  # never below the floor
    cc = cfg.contact
    if cc.lock:
        p, q = lock_feet(p, q, stance, FOOT_SOLE_DEPTH, cc.blend_frames, cc.hold_frames)
        low = feet.lowest_offsets(side, matrix_from_quat(q))
        p[:, 2] = swing_ceiling(p[:, 2], low, human_low, cc.swing_ceiling, cc.swing_ceiling_min)
        p[:, 2] = swing_floor(p[:, 2], low, stance, cc.swing_clearance, cc.swing_ramp_frames)
    return p, q


def _trunk_frames_for_feet(motion: Motion, cfg: RetargetConfig) -> dict[str, Array]:
    """The trunk frames (T, 4) where an ankle target is oriented by one (none in the presets), else none."""
    need = {t.orientation for t in cfg.targets if is_foot_target(t)}
    return trunk_frames(motion, cfg.trunk_up) if need & {"pelvis", "torso"} else {}


def take_stats(motion: Motion, cfg: RetargetConfig, h1: H1Model, neutral: dict[str, Array] | None = None) -> TakeStats:
    """The :class:`TakeStats` of ``motion`` (after its T-pose is trimmed). ``neutral`` (from
    :func:`~motionkit.retarget.keypoints.neutral_correction` on the take's T-pose) makes the human's neutral
    stance give upright robot frames. Memory: the mapped joints' positions (T, M, 3) while it runs."""
    if motion.mapping is None:
        raise RetargetError(f"{motion.source}: the skeleton has no mapping to canonical joints")
    if motion.num_frames < 2:
        raise RetargetError(f"{motion.source}: clip has {motion.num_frames} frame(s); at least 2 are needed")
    m = smoothed(motion, cfg.target_smoothing_sigma, mapped_joints(motion))
    ms = measures(m, cfg, h1)
    stance = stance_masks(m, cfg)
    floor_z = ankle_floor(m)
    frames = _trunk_frames_for_feet(m, cfg)
    human_low = human_foot_heights(m, ms.leg_scale)  # (T, 2), for the swing ceiling
    t = m.num_frames
    tracks = {f"{s}_{j}": m.canonical(f"{s}_{j}").copy() for s in ("left", "right") for j in ("ankle", "toe")}
    del m  # the rest reads the feet's own tracks only
    for s in ("left", "right"):
        frames[f"{s}_foot"] = foot_frame(tracks[f"{s}_ankle"], tracks[f"{s}_toe"], cfg.toe_down_gain)
    frames = corrected(frames, neutral)
    geo = FootGeometry.from_model(h1.model)
    feet = {}
    for k, tgt in enumerate(cfg.targets):
        if not is_foot_target(tgt):
            continue
        q = frames[tgt.orientation] if tgt.orientation != "none" else np.tile([1.0, 0.0, 0.0, 0.0], (t, 1))
        p = leg_keypoint(tracks[tgt.source], ms.leg_scale, floor_z) + quat_rotate(
            q, np.broadcast_to(np.array(tgt.offset_b), (t, 3))
        )
        side = 0 if tgt.source.startswith("left") else 1
        feet[k] = foot_target(p, q, side, stance[:, side], human_low[:, side], geo, cfg)
    used = {tgt.orientation for tgt in cfg.targets if not is_foot_target(tgt)}
    foot_frames: dict[str, Array] = {n: frames[n] for n in ("left_foot", "right_foot") if n in used}
    return TakeStats(ms.scale, ms.leg_scale, ms.human_height, ms.arm_ratio, floor_z, stance, feet, foot_frames, neutral)
