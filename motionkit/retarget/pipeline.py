"""Retarget a source motion to the H1: targets -> IK -> smoothing -> limits -> ground.

``retarget(motion, cfg)`` is pure: arrays and configs in, a RobotMotion out. The take is measured once
(:func:`~motionkit.retarget.take.take_stats`), then its targets are built and solved a window of
:data:`WINDOW_FRAMES` at a time and each frame smoothed once the frames around it are solved: memory beyond
the output stays flat in the take's length, and the result is the same for any window.
"""

from __future__ import annotations

import dataclasses
import hashlib
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter1d

from motionkit.errors import RetargetError
from motionkit.io_utils import sha256_file
from motionkit.retarget.config import FrameHook, RetargetConfig, preset_for
from motionkit.retarget.keypoints import neutral_correction, smoothing_radius, trunk_frames
from motionkit.retarget.mink_ik import MinkSolver
from motionkit.retarget.placo_ik import PlacoSolver
from motionkit.retarget.take import TakeStats, take_stats
from motionkit.retarget.targets import Targets, window_targets
from motionkit.robot.feet import FootGeometry
from motionkit.robot.h1 import H1Model, h1_tree, load_h1
from motionkit.robot.kinematics import forward_kinematics, site_positions
from motionkit.robot.motion import RobotMotion
from motionkit.source.measure import is_tpose
from motionkit.source.motion import Motion

Array = NDArray[np.float64]

FK_CHUNK = 512
"""Frames per forward-kinematics pass of the checks after the IK: their memory stays flat in the take's length."""

WINDOW_FRAMES = 1024
"""Frames per window of targets and IK (:func:`solve_take`): a retarget's memory beyond its output stays flat in
the take's length. The result does not depend on it."""


def trim_tpose(motion: Motion, cfg: RetargetConfig) -> tuple[Motion, int]:
    """Drop a leading T-pose frame and ``tpose_transition_s`` after it. Returns (motion, first frame kept)."""
    if not cfg.skip_tpose or motion.num_frames < 3 or not is_tpose(motion, 0):
        return motion, 0
    start = 1 + int(round(cfg.tpose_transition_s * motion.fps))
    if start >= motion.num_frames - 1:
        start = 1
    return motion.slice(start), start


def sole_heights(h1: H1Model, motion: RobotMotion) -> Array:
    """(T, 2) lowest point of each foot's collision capsules (m)."""

    feet = FootGeometry.from_model(h1.model)
    tree = h1_tree()
    out = np.empty((motion.num_frames, 2))
    for a in range(0, motion.num_frames, FK_CHUNK):
        poses = forward_kinematics(tree, motion.slice(a, a + FK_CHUNK).qpos(), list(feet.bodies))
        out[a : a + FK_CHUNK] = feet.sole_heights(poses.pos_w, poses.rot_w)
    return out


def tracking_errors(h1: H1Model, qpos: Array, positions_w: Array, cfg: RetargetConfig) -> Array:
    """(T,) largest distance of a position-weighted robot frame of ``cfg.valid_groups`` from its target position
    (``positions_w`` (T, K, 3), :attr:`Targets.positions_w`), m."""

    tree = h1_tree()
    checked = [(k, t) for k, t in enumerate(cfg.targets) if t.position_weight > 0 and t.group in cfg.valid_groups]
    bodies = [
        int(tree.site_body[tree.site_id(t.robot_frame)]) if t.frame_type == "site" else tree.body_id(t.robot_frame)
        for _, t in checked
    ]
    err = np.zeros(qpos.shape[0])
    for a in range(0, qpos.shape[0], FK_CHUNK):
        poses = forward_kinematics(tree, qpos[a : a + FK_CHUNK], bodies)  # those bodies and their ancestors only
        e = err[a : a + FK_CHUNK]
        for k, t in checked:
            if t.frame_type == "site":
                p = site_positions(tree, poses, [tree.site_id(t.robot_frame)])[:, 0]
            else:
                p = poses.pos_w[:, tree.body_id(t.robot_frame)]
            np.maximum(e, np.linalg.norm(p - positions_w[a : a + FK_CHUNK, k], axis=1), out=e)
    return err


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
    motion: Motion,
    cfg: RetargetConfig | None = None,
    h1: H1Model | None = None,
    on_frame: FrameHook | None = None,
    window_frames: int = WINDOW_FRAMES,
) -> RobotMotion:
    """Retarget ``motion`` (ingested BVH) to the H1. See the package doc for the steps. ``on_frame(i, T)`` is
    called after each IK frame (a progress display); ``window_frames``: :data:`WINDOW_FRAMES`."""
    h1 = h1 or load_h1()
    cfg = cfg or preset_for(motion.mapping.name if motion.mapping else None, motion.fps)
    neutral = None
    if motion.num_frames and is_tpose(motion, 0):  # the take's T-pose is the human's neutral stance
        neutral = neutral_correction(trunk_frames(motion.slice(0, 1), cfg.trunk_up), 0)  # pelvis and torso
    motion, start = trim_tpose(motion, cfg)
    stats = take_stats(motion, cfg, h1, neutral)
    out, valid = solve_take(motion, stats, cfg, h1, on_frame, window_frames)
    out.root_pos_w[:, 2] += ground_offsets(sole_heights(h1, out), stats.stance, cfg.smoothing_sigma)
    meta = {
        "source": motion.source,
        "source_sha256": _source_hash(motion.source),
        "source_start_frame": start,
        "source_fps": motion.fps,
        "config": cfg.to_json(),
        "config_sha256": hashlib.sha256(cfg.to_json().encode()).hexdigest(),
        "scale": stats.scale,
        "leg_scale": stats.leg_scale,
        "human_height": stats.human_height,
        "backend": cfg.backend,
    }
    meta["invalid_frames"] = int((~valid).sum())
    return dataclasses.replace(out, contacts=stats.stance, valid=valid, meta=meta)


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


def make_solver(h1: H1Model, cfg: RetargetConfig) -> MinkSolver | PlacoSolver:
    """The configured IK backend; :class:`RetargetError` names the known ones."""
    if cfg.backend == "mink":
        return MinkSolver(h1, cfg)
    if cfg.backend == "placo":
        return PlacoSolver(h1, cfg)
    raise RetargetError(f"unknown IK backend {cfg.backend!r} (mink or placo)")


def solve(targets: Targets, fps: float, cfg: RetargetConfig, h1: H1Model, on_frame: FrameHook | None = None) -> Array:
    """Run the configured IK backend over the targets of a whole take. -> (T, nq) qpos (before smoothing)."""
    return _solve(make_solver(h1, cfg), targets.positions_w, targets.quats_w, fps, cfg, on_frame)


def _solve(
    solver: MinkSolver | PlacoSolver,
    pos: Array,
    quat: Array,
    fps: float,
    cfg: RetargetConfig,
    on_frame: FrameHook | None,
    prev: Array | None = None,
    skip: int = 0,
) -> Array:
    """IK of frames ``pos[skip:]`` (the ``skip`` before them: only for the fast-frame test) after the frames
    ``prev`` the solver solved last: mink with predicted starts on :func:`fast_frames`, placo from the previous pose."""
    if isinstance(solver, MinkSolver):
        fast = fast_frames(pos, cfg)[skip:]
        return solver.solve(pos[skip:], quat[skip:], fps, on_frame, fast, prev)
    return solver.solve(pos[skip:], quat[skip:], fps, on_frame, prev)


def solve_take(
    motion: Motion,
    stats: TakeStats,
    cfg: RetargetConfig,
    h1: H1Model,
    on_frame: FrameHook | None = None,
    window_frames: int = WINDOW_FRAMES,
) -> tuple[RobotMotion, NDArray[np.bool_]]:
    """IK, smoothing, limits and the tracking check over ``motion`` a window at a time -> the motion (T frames,
    written in place window by window: nothing the size of the take beside it) and (T,) valid frames. Each window's targets are built, solved (with the frame before it, for the fast-frame test),
    and dropped; a frame is smoothed once the frames its kernel reads are solved."""
    t, r = motion.num_frames, smoothing_radius(cfg.smoothing_sigma)
    step, keep = max(window_frames, r + 2), 2 * r + 2
    solver = make_solver(h1, cfg)
    out = RobotMotion(motion.fps, np.zeros((t, 3)), np.tile([1.0, 0.0, 0.0, 0.0], (t, 1)), np.zeros((t, h1.nq - 7)))
    flips, valid = np.ones(t, dtype=np.int8), np.empty(t, dtype=bool)
    recent, rs = np.empty((0, h1.nq)), 0  # the IK's latest frames [rs, a), before smoothing
    done, held = 0, (0, np.zeros((0, len(cfg.targets), 3)))  # final frames; the last window's (start, positions)
    for a in range(0, t, step):
        b = min(t, a + step)
        lo = max(0, a - 1)
        tg = window_targets(motion, cfg, h1, stats, lo, b)
        hook = None if on_frame is None else (lambda i, _n, a=a: on_frame(a + i, t - 1))
        new = _solve(solver, tg.positions_w, tg.quats_w, motion.fps, cfg, hook, recent[-2:] if a else None, a - lo)
        recent = np.concatenate([recent, new])  # frames [rs, b)
        _continue_flips(recent, rs, flips, a, b)
        end = b if b == t else b - r
        positions = np.concatenate([held[1][done - held[0] : lo - held[0]], tg.positions_w[max(done, lo) - lo : end - lo]])
        q = _final(recent, rs, flips, done, end, cfg.smoothing_sigma, h1, t)
        out.root_pos_w[done:end], out.root_quat_w[done:end], out.joint_pos[done:end] = q[:, :3], q[:, 3:7], q[:, 7:]
        valid[done:end] = tracking_errors(h1, q, positions, cfg) <= cfg.valid_max_error
        done, held = end, (lo, tg.positions_w)
        rs, recent = b - min(keep, len(recent)), recent[-keep:]
    return out, valid


def _continue_flips(raw: Array, raw_start: int, flips: NDArray[np.int8], a: int, b: int) -> None:
    """Extend ``flips`` (T,) over frames [a, b): the sign that makes each root quaternion's dot product with the
    one before positive (as :func:`~motionkit.rotations.make_continuous` over the whole take). ``raw``: the
    IK's frames from ``raw_start`` on, through ``b``."""
    lo = max(a, 1)
    if lo >= b:
        return
    q = raw[lo - 1 - raw_start : b - raw_start, 3:7]
    dots = np.sum(q[1:] * q[:-1], axis=-1)
    flips[lo:b] = np.cumprod(np.concatenate([flips[lo - 1 : lo], np.where(dots < 0, -1, 1).astype(np.int8)]))[1:]


def _final(raw: Array, raw_start: int, flips: NDArray[np.int8], start: int, end: int, sigma: float, h1: H1Model, t: int) -> Array:
    """Final frames [start, end) of a take of ``t`` IK frames: root quaternion signs made continuous over the take
    (``flips``), Gaussian smoothing in time (``sigma`` frames, none under 3 frames), quaternions renormalised,
    joints clipped to their limits. Reads the IK frames ``raw`` (from ``raw_start`` on) within the kernel's reach."""
    r = smoothing_radius(sigma)
    if sigma <= 0 or t < 3:
        q = raw[start - raw_start : end - raw_start].copy()
    else:
        lo, hi = max(0, start - r), min(t, end + r)
        w = raw[lo - raw_start : hi - raw_start].copy()
        w[:, 3:7] *= flips[lo:hi, None]
        q = gaussian_filter1d(w, sigma, axis=0, mode="nearest")[start - lo : end - lo]
        q[:, 3:7] /= np.linalg.norm(q[:, 3:7], axis=1, keepdims=True)
    q[:, 7:] = np.clip(q[:, 7:], h1.joint_limits[:, 0], h1.joint_limits[:, 1])  # hard limits, after smoothing
    return q


def _source_hash(path: str) -> str:

    p = Path(path)
    return sha256_file(p) if p.is_file() else ""
