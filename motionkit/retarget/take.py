"""What every frame's targets need from the whole take: body measures, stances and the feet's locks.

:func:`take_stats` reads the take through its mapped joints, one smoothed track at a time
(:class:`~motionkit.retarget.keypoints.SmoothedTracks`, smoothed as the targets are), and returns a
:class:`TakeStats`: scalars, the (T, 2) stance masks, each foot's (T,) heading and each ankle target's stance
locks (a few numbers per stance run). Every target, the feet's included, is then built a window at a time
(:func:`foot_targets`, :func:`motionkit.retarget.targets.window_targets`): a retarget holds (T, 2) masks and
two (T,) headings beside its output, nothing that follows the skeleton's size.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from motionkit.errors import RetargetError
from motionkit.retarget.config import BodyTarget, RetargetConfig
from motionkit.retarget.contacts import (
    StanceLocks,
    apply_locks,
    detect_stance,
    floor_level,
    lowest_foot_height,
    stance_locks,
    swing_ceiling,
    swing_floor,
)
from motionkit.retarget.keypoints import (
    SmoothedTracks,
    ankle_floor,
    corrected,
    foot_frame_at,
    foot_pitch,
    foot_yaw,
    leg_keypoint,
    mapped_joints,
    smoothed,
    smoothing_radius,
    trunk_frames,
)
from motionkit.robot.feet import FootGeometry
from motionkit.robot.h1 import FOOT_SOLE_DEPTH, H1_LEG_LENGTH, H1Model, arm_geometry
from motionkit.rotations import matrix_from_quat, quat_rotate
from motionkit.source.measure import (
    HEAD_TOP,
    Tracks,
    chain_height,
    human_arm_length,
    human_leg_length,
    tpose_frame,
    tpose_height,
)
from motionkit.source.motion import Motion

Array = NDArray[np.float64]

SIDES = ("left", "right")


@dataclass(frozen=True)
class FootMeasures:
    """What one human foot's frames need from the whole take (source scale)."""

    yaw: Array  # (T,) heading of its ankle->toe direction (:func:`~motionkit.retarget.keypoints.foot_yaw`), rad
    pitch_zero: float  # the take's median ankle->toe pitch, rad
    floors: tuple[float, float]  # floor levels of its ankle's and its toe's heights, m


@dataclass(frozen=True)
class TakeStats:
    """A take's measures, stances and foot locks (T frames), shared by the windows its targets are built in."""

    scale: float  # body scale (H1 height over the human's)
    leg_scale: float  # leg scale (H1 leg length over the human's)
    human_height: float  # measured, m
    arm_ratio: float  # H1 arm length over the human's (the rerooted arms)
    floor_z: float  # the source ankles' floor level, m
    stance: NDArray[np.bool_]  # (T, 2) left, right
    feet: dict[str, FootMeasures]  # by side: "left", "right"
    locks: dict[int, StanceLocks]  # ankle target index -> its stance locks (none without ``contact.lock``)
    neutral: dict[str, Array] | None  # per orientation frame, the T-pose's correction (4,)


def is_foot_target(tgt: BodyTarget) -> bool:
    """Targets on an ankle keypoint: floored, stance-locked and swing-limited (:func:`foot_targets`)."""
    return tgt.source.endswith("_ankle")


def foot_side(tgt: BodyTarget) -> int:
    """0 for a target on the left ankle, 1 on the right (the columns of the stance masks)."""
    return 0 if tgt.source.startswith("left") else 1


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


def measures(motion: Motion, cfg: RetargetConfig, h1: H1Model, tracks: Tracks | None = None) -> TakeMeasures:
    """The :class:`TakeMeasures` of a take smoothed by ``cfg.target_smoothing_sigma`` (``tracks``: its smoothed
    tracks, :class:`SmoothedTracks` of ``motion`` by default); :class:`RetargetError` when implausible."""
    tracks = tracks or SmoothedTracks(motion, cfg.target_smoothing_sigma)
    height = _height(motion, tracks, cfg.target_smoothing_sigma)
    scale = cfg.scale if cfg.scale is not None else h1.height / height
    leg_scale = cfg.leg_scale if cfg.leg_scale is not None else H1_LEG_LENGTH / human_leg_length(tracks)
    if not (0.2 < scale < 5.0 and 0.2 < leg_scale < 5.0):
        raise RetargetError(f"{motion.source}: implausible scales body={scale:.3f} leg={leg_scale:.3f} (check unit_scale)")
    return TakeMeasures(height, scale, leg_scale, arm_geometry().arm_length / human_arm_length(tracks))


def _height(motion: Motion, tracks: Tracks, sigma: float) -> float:
    """:func:`~motionkit.source.measure.human_height` of the smoothed take: its T-pose frame smoothed within its
    own window (the same values), else the chain of median lengths from the tracks."""
    f = tpose_frame(motion)
    if f is not None:
        lo, hi = max(0, f - smoothing_radius(sigma)), min(motion.num_frames, f + smoothing_radius(sigma) + 1)
        h = tpose_height(smoothed(motion.slice(lo, hi), sigma, mapped_joints(motion)), f - lo)
        if h is not None:
            return h
    return float(chain_height(tracks) + HEAD_TOP)


def stance_masks(tracks: Tracks, fps: float, cfg: RetargetConfig) -> NDArray[np.bool_]:
    """(T, 2) stance of the left and right foot of a smoothed take (:func:`~motionkit.retarget.contacts.detect_stance`)."""
    c = tracks.canonical
    body_speed = None
    if cfg.contact.speed_threshold_body > 0:
        hip_c = 0.5 * (c("left_hip") + c("right_hip"))
        body_speed = np.linalg.norm(np.gradient(hip_c[:, :2], 1.0 / fps, axis=0), axis=-1)
    return np.stack([detect_stance(c(f"{s}_ankle"), c(f"{s}_toe"), fps, cfg.contact, body_speed) for s in SIDES], -1)


def foot_measures(tracks: Tracks, side: str) -> FootMeasures:
    """The :class:`FootMeasures` of foot ``side`` of a smoothed take."""
    ankle, toe = tracks.canonical(f"{side}_ankle"), tracks.canonical(f"{side}_toe")
    floors = (floor_level(ankle[:, 2]), floor_level(toe[:, 2]))
    return FootMeasures(foot_yaw(ankle, toe), float(np.median(foot_pitch(ankle, toe))), floors)


def foot_frames(tracks: Tracks, feet: dict[str, FootMeasures], cfg: RetargetConfig, start: int = 0) -> dict[str, Array]:
    """Both feet's orientation frames (T, 4), "left_foot" and "right_foot", of smoothed tracks that are frames
    [start, start + T) of the take ``feet`` was measured on. Frame-local given the measures."""
    out = {}
    for s in SIDES:
        ankle, toe = tracks.canonical(f"{s}_ankle"), tracks.canonical(f"{s}_toe")
        yaw = feet[s].yaw[start : start + ankle.shape[0]]
        out[f"{s}_foot"] = foot_frame_at(yaw, foot_pitch(ankle, toe), feet[s].pitch_zero, cfg.toe_down_gain)
    return out


def free_foot_target(p: Array, q: Array, tgt: BodyTarget) -> Array:
    """An ankle target's position (T, 3) before its locks: its keypoint ``p`` and offset in its frame ``q``,
    never below the floor."""
    p = p + quat_rotate(q, np.broadcast_to(np.array(tgt.offset_b), p.shape))
    p[:, 2] = np.maximum(p[:, 2], FOOT_SOLE_DEPTH)
    return p


def foot_targets(
    stats: TakeStats,
    cfg: RetargetConfig,
    h1: H1Model,
    m: Motion,
    kp: dict[str, Array],
    frames: dict[str, Array],
    span: tuple[int, int, int],
) -> dict[int, tuple[Array, Array]]:
    """Frames [start, start + b - a) of every ankle target, (T, 3) and (T, 4) wxyz, made final: never below
    the floor; with ``cfg.contact.lock``, locked in each stance run, its swing held under the scaled human's and
    clear of the floor. ``m`` is the smoothed window whose rows [a, b) are those frames; ``kp`` and ``frames``
    are its keypoints and orientation frames; ``span`` is (start, a, b)."""
    start, a, b = span
    cc, geo = cfg.contact, FootGeometry.from_model(h1.model)
    out = {}
    for k, tgt in enumerate(cfg.targets):
        if not is_foot_target(tgt):
            continue
        i = foot_side(tgt)
        q = frames[tgt.orientation][a:b] if tgt.orientation != "none" else np.tile([1.0, 0.0, 0.0, 0.0], (b - a, 1))
        p = free_foot_target(kp[tgt.source][a:b], q, tgt)
        if cc.lock:
            p, q = apply_locks(stats.locks[k], p, q, cc.blend_frames, start)
            low = geo.lowest_offsets(i, matrix_from_quat(q))
            s, feet = SIDES[i], stats.feet[SIDES[i]]
            ankle_z, toe_z = m.canonical(f"{s}_ankle")[a:b, 2], m.canonical(f"{s}_toe")[a:b, 2]
            human_low = lowest_foot_height(ankle_z, toe_z, feet.floors) * stats.leg_scale
            p[:, 2] = swing_ceiling(p[:, 2], low, human_low, cc.swing_ceiling, cc.swing_ceiling_min)
            p[:, 2] = swing_floor(p[:, 2], low, stats.stance[:, i], cc.swing_clearance, cc.swing_ramp_frames, start)
        out[k] = p, q
    return out


def take_stats(motion: Motion, cfg: RetargetConfig, h1: H1Model, neutral: dict[str, Array] | None = None) -> TakeStats:
    """The :class:`TakeStats` of ``motion`` (after its T-pose is trimmed). ``neutral`` (from
    :func:`~motionkit.retarget.keypoints.neutral_correction` on the take's T-pose) makes the human's neutral
    stance give upright robot frames. Memory: a few (T, 3) and (T, 4) tracks at a time while it runs."""
    if motion.mapping is None:
        raise RetargetError(f"{motion.source}: the skeleton has no mapping to canonical joints")
    if motion.num_frames < 2:
        raise RetargetError(f"{motion.source}: clip has {motion.num_frames} frame(s); at least 2 are needed")
    tracks = SmoothedTracks(motion, cfg.target_smoothing_sigma)
    ms = measures(motion, cfg, h1, tracks)
    stance = stance_masks(tracks, motion.fps, cfg)
    floor_z = ankle_floor(tracks)
    feet = {s: foot_measures(tracks, s) for s in SIDES}
    locks = {}
    if cfg.contact.lock:
        trunk = trunk_frames(tracks, cfg.trunk_up) if _feet_follow_trunk(cfg) else {}
        frames = corrected({**trunk, **foot_frames(tracks, feet, cfg)}, neutral)
        t = motion.num_frames
        for k, tgt in enumerate(cfg.targets):
            if is_foot_target(tgt):
                q = frames[tgt.orientation] if tgt.orientation != "none" else np.tile([1.0, 0.0, 0.0, 0.0], (t, 1))
                p = free_foot_target(leg_keypoint(tracks.canonical(tgt.source), ms.leg_scale, floor_z), q, tgt)
                locks[k] = stance_locks(p, q, stance[:, foot_side(tgt)], FOOT_SOLE_DEPTH, cfg.contact.hold_frames)
    return TakeStats(ms.scale, ms.leg_scale, ms.human_height, ms.arm_ratio, floor_z, stance, feet, locks, neutral)


def _feet_follow_trunk(cfg: RetargetConfig) -> bool:
    """Whether an ankle target is oriented by a trunk frame (none in the presets)."""
    return bool({t.orientation for t in cfg.targets if is_foot_target(t)} & {"pelvis", "torso"})
