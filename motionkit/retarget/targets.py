"""Scaled keypoint and orientation targets for the robot, from a source motion.

Pure functions over arrays: a :class:`~motionkit.source.motion.Motion` in, a :class:`Targets` record out
(T frames, K targets of the config). :func:`window_targets` builds the targets of any range of frames from
the take's :class:`~motionkit.retarget.take.TakeStats`, reading only the frames around it, and gives the
same values as :func:`build_targets` over the whole take: a long take is retargeted a window at a time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from motionkit.errors import RetargetError
from motionkit.retarget.config import RetargetConfig
from motionkit.retarget.keypoints import (
    corrected,
    keypoints,
    mapped_joints,
    rerooted_arms,
    smoothed,
    smoothing_radius,
    trunk_frames,
)
from motionkit.retarget.take import TakeStats, foot_frames, foot_targets, take_stats
from motionkit.robot.h1 import H1Model
from motionkit.rotations import quat_rotate
from motionkit.source.motion import Motion

Array = NDArray[np.float64]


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


def window_halo(cfg: RetargetConfig) -> int:
    """Frames read on each side of a window: the source smoothing's reach."""
    return smoothing_radius(cfg.target_smoothing_sigma)


def window_targets(motion: Motion, cfg: RetargetConfig, h1: H1Model, stats: TakeStats, start: int, end: int) -> Targets:
    """The targets of frames [start, end) of ``motion`` (the take ``stats`` was measured on); reads the frames
    within :func:`window_halo` of the range only."""
    t_all = motion.num_frames
    if not 0 <= start < end <= t_all:
        raise RetargetError(f"frames [{start}, {end}) are not in a take of {t_all}")
    h = window_halo(cfg)
    lo, hi = max(0, start - h), min(t_all, end + h)
    m = smoothed(motion.slice(lo, hi), cfg.target_smoothing_sigma, mapped_joints(motion))
    kp = keypoints(m, stats.scale, stats.leg_scale, stats.floor_z)
    frames = corrected({**trunk_frames(m, cfg.trunk_up), **foot_frames(m, stats.feet, cfg, lo)}, stats.neutral)
    if cfg.arms == "shoulder":
        kp.update(rerooted_arms(m, kp["hip_center"], frames["torso"], stats.arm_ratio, kp, cfg.arm_root_blend))
    elif cfg.arms != "hips":
        raise RetargetError(f"arms must be 'shoulder' or 'hips', not {cfg.arms!r}")
    a, b = start - lo, end - lo
    t = end - start
    feet = foot_targets(stats, cfg, h1, m, kp, frames, (start, a, b))
    ident = np.tile([1.0, 0.0, 0.0, 0.0], (t, 1))
    pos = np.zeros((t, len(cfg.targets), 3))
    quat = np.zeros((t, len(cfg.targets), 4))
    for k, tgt in enumerate(cfg.targets):
        if tgt.source not in kp:
            raise RetargetError(f"target {tgt.robot_frame!r}: unknown source keypoint {tgt.source!r}")
        if k in feet:
            pos[:, k], quat[:, k] = feet[k]
            continue
        q = frames[tgt.orientation][a:b] if tgt.orientation != "none" else ident
        pos[:, k] = kp[tgt.source][a:b] + quat_rotate(q, np.broadcast_to(np.array(tgt.offset_b), (t, 3)))
        quat[:, k] = q
    kp_w = {n: v[a:b] for n, v in kp.items()}
    return Targets(pos, quat, stats.stance[start:end], stats.scale, stats.leg_scale, stats.human_height, kp_w)


def build_targets(motion: Motion, cfg: RetargetConfig, h1: H1Model, neutral: dict[str, Array] | None = None) -> Targets:
    """Scaled robot targets for every frame of ``motion`` (see the module doc; ``neutral`` as in
    :func:`~motionkit.retarget.take.take_stats`)."""
    stats = take_stats(motion, cfg, h1, neutral)
    return window_targets(motion, cfg, h1, stats, 0, motion.num_frames)
