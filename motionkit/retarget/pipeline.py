"""Retarget a source motion to the H1: targets -> IK -> smoothing -> limits -> ground.

``retarget(motion, cfg)`` is pure: arrays and configs in, a RobotMotion out.
"""

from __future__ import annotations

import hashlib

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter1d

from motionkit.errors import RetargetError
from motionkit.io_utils import sha256_file
from motionkit.retarget.config import FrameHook, RetargetConfig, preset_for
from motionkit.retarget.mink_ik import MinkSolver
from motionkit.retarget.placo_ik import PlacoSolver
from motionkit.retarget.targets import Targets, build_targets, neutral_correction, source_frames
from motionkit.robot.h1 import FootGeometry, H1Model, h1_tree, load_h1
from motionkit.robot.kinematics import KinematicTree, forward_kinematics, site_positions
from motionkit.robot.motion import RobotMotion
from motionkit.rotations import make_continuous
from motionkit.source.measure import is_tpose
from motionkit.source.motion import Motion

Array = NDArray[np.float64]

FK_CHUNK = 512
"""Frames per forward-kinematics pass of the checks after the IK: their memory stays flat in the take's length."""


def trim_tpose(motion: Motion, cfg: RetargetConfig) -> tuple[Motion, int]:
    """Drop a leading T-pose frame and ``tpose_transition_s`` after it. Returns (motion, first frame kept)."""
    if not cfg.skip_tpose or motion.num_frames < 3 or not is_tpose(motion, 0):
        return motion, 0
    start = 1 + int(round(cfg.tpose_transition_s * motion.fps))
    if start >= motion.num_frames - 1:
        start = 1
    return motion.slice(start), start


def sole_heights(h1: H1Model, qpos: Array) -> Array:
    """(T, 2) lowest point of each foot's collision capsules (m)."""

    feet = FootGeometry.from_model(h1.model)
    tree = h1_tree()
    out = np.empty((qpos.shape[0], 2))
    for a in range(0, qpos.shape[0], FK_CHUNK):
        poses = forward_kinematics(tree, qpos[a : a + FK_CHUNK], list(feet.bodies))
        out[a : a + FK_CHUNK] = feet.sole_heights(poses.pos_w, poses.rot_w)
    return out


def tracking_errors(h1: H1Model, qpos: Array, targets: Targets, cfg: RetargetConfig) -> Array:
    """(T,) largest distance of a position-weighted robot frame of ``cfg.valid_groups`` from its target (m)."""

    tree = KinematicTree.from_model(h1.model)
    checked = [(k, t) for k, t in enumerate(cfg.targets) if t.position_weight > 0 and t.group in cfg.valid_groups]
    err = np.zeros(qpos.shape[0])
    for a in range(0, qpos.shape[0], FK_CHUNK):
        poses = forward_kinematics(tree, qpos[a : a + FK_CHUNK])
        e = err[a : a + FK_CHUNK]
        for k, t in checked:
            if t.frame_type == "site":
                p = site_positions(tree, poses, [tree.site_id(t.robot_frame)])[:, 0]
            else:
                p = poses.pos_w[:, tree.body_id(t.robot_frame)]
            np.maximum(e, np.linalg.norm(p - targets.positions_w[a : a + FK_CHUNK, k], axis=1), out=e)
    return err


def smooth_qpos(qpos: Array, sigma: float) -> Array:
    """Gaussian smoothing in time (frames); quaternions smoothed and renormalised."""
    if sigma <= 0 or qpos.shape[0] < 3:
        return qpos
    out = qpos.copy()
    out[:, 3:7] = make_continuous(out[:, 3:7])
    out = gaussian_filter1d(out, sigma, axis=0, mode="nearest")
    out[:, 3:7] /= np.linalg.norm(out[:, 3:7], axis=1, keepdims=True)
    return out


def ground_offsets(soles: Array, stance: NDArray[np.bool_], sigma: float) -> Array:
    """Per-frame root height correction (T,): stance feet on the floor, no frame below it.

    A constant puts the median stance sole on the floor; where a foot would still
    be below the floor, a smooth local lift (max-filter then Gaussian, never less
    than needed) raises the root.
    """
    from scipy.ndimage import maximum_filter1d

    base = -float(np.median(soles[stance])) if stance.any() else -float(soles.min())
    need = np.maximum(0.0, -(soles.min(axis=1) + base))
    if need.any() and sigma > 0:
        width = 2 * int(np.ceil(3 * sigma)) + 1
        smooth = gaussian_filter1d(maximum_filter1d(need, width), sigma, mode="nearest")
        need = np.maximum(need, smooth)
    return base + need


def retarget(
    motion: Motion, cfg: RetargetConfig | None = None, h1: H1Model | None = None, on_frame: FrameHook | None = None
) -> RobotMotion:
    """Retarget ``motion`` (ingested BVH) to the H1. See the package doc for the steps. ``on_frame(i, T)`` is
    called after each IK frame (a progress display)."""
    h1 = h1 or load_h1()
    cfg = cfg or preset_for(motion.mapping.name if motion.mapping else None, motion.fps)
    neutral = None
    if motion.num_frames and is_tpose(motion, 0):  # the take's T-pose is the human's neutral stance
        frames = source_frames(motion.slice(0, 1), cfg.trunk_up, cfg.toe_down_gain)
        neutral = {k: v for k, v in neutral_correction(frames, 0).items() if k in ("pelvis", "torso")}
    motion, start = trim_tpose(motion, cfg)
    targets = build_targets(motion, cfg, h1, neutral)
    qpos = solve(targets, motion.fps, cfg, h1, on_frame)
    qpos = smooth_qpos(qpos, cfg.smoothing_sigma)
    lo, hi = h1.joint_limits[:, 0], h1.joint_limits[:, 1]
    qpos[:, 7:] = np.clip(qpos[:, 7:], lo, hi)  # hard limits, after smoothing
    valid = tracking_errors(h1, qpos, targets, cfg) <= cfg.valid_max_error  # before the ground shift: targets' frame
    qpos[:, 2] += ground_offsets(sole_heights(h1, qpos), targets.stance, cfg.smoothing_sigma)
    meta = {
        "source": motion.source,
        "source_sha256": _source_hash(motion.source),
        "source_start_frame": start,
        "source_fps": motion.fps,
        "config": cfg.to_json(),
        "config_sha256": hashlib.sha256(cfg.to_json().encode()).hexdigest(),
        "scale": targets.scale,
        "leg_scale": targets.leg_scale,
        "human_height": targets.human_height,
        "backend": cfg.backend,
    }
    meta["invalid_frames"] = int((~valid).sum())
    return RobotMotion.from_qpos(qpos, motion.fps, contacts=targets.stance, valid=valid, meta=meta)


def fast_frames(positions_w: Array, cfg: RetargetConfig) -> NDArray[np.bool_]:
    """(T,) frames whose farthest target travels more than ``cfg.fast_travel`` since the previous frame, relative to
    the pelvis target (T, K, 3 targets). The floating base's translation is linear in the IK's variables, so
    one linearised step solves it; a foot that swings 20-30 cm in a frame against the body (a run at 30 fps)
    is what one step from the previous pose falls short of."""
    t = positions_w.shape[0]
    if cfg.fast_travel <= 0 or cfg.warm_start_velocity <= 0 or t < 2:
        return np.zeros(t, dtype=bool)
    names = [tgt.robot_frame for tgt in cfg.targets]
    rel = positions_w - positions_w[:, names.index("pelvis")][:, None] if "pelvis" in names else positions_w
    fast = np.zeros(t, dtype=bool)
    fast[1:] = np.linalg.norm(np.diff(rel, axis=0), axis=-1).max(axis=-1) > cfg.fast_travel
    return fast


def solve(targets: Targets, fps: float, cfg: RetargetConfig, h1: H1Model, on_frame: FrameHook | None = None) -> Array:
    """Run the configured IK backend over the targets (predicted warm starts on :func:`fast_frames`). -> (T, nq) qpos."""
    fast = fast_frames(targets.positions_w, cfg)
    if cfg.backend == "mink":
        return MinkSolver(h1, cfg).solve(targets.positions_w, targets.quats_w, fps, on_frame, fast)
    if cfg.backend == "placo":
        return PlacoSolver(h1, cfg).solve(targets.positions_w, targets.quats_w, fps, on_frame)  # previous-pose starts
    raise RetargetError(f"unknown IK backend {cfg.backend!r} (mink or placo)")


def _source_hash(path: str) -> str:
    from pathlib import Path

    p = Path(path)
    return sha256_file(p) if p.is_file() else ""
