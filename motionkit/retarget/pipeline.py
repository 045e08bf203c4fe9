"""Retarget a source motion to the H1: targets -> IK -> smoothing -> limits -> ground.

``retarget(motion, cfg)`` is pure: arrays and configs in, a RobotMotion out.
"""

from __future__ import annotations

import hashlib

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter1d

from motionkit.errors import RetargetError
from motionkit.retarget.config import RetargetConfig, preset_for
from motionkit.retarget.targets import Targets, build_targets
from motionkit.robot import H1Model, load_h1
from motionkit.robot_motion import RobotMotion
from motionkit.rotations import make_continuous
from motionkit.skeleton import Motion, is_tpose

Array = NDArray[np.float64]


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
    import mujoco

    m = h1.model
    d = mujoco.MjData(m)
    geoms = [
        [g for g in range(m.ngeom) if m.geom_bodyid[g] == m.body(b).id and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE]
        for b in ("left_ankle_link", "right_ankle_link")
    ]
    out = np.zeros((qpos.shape[0], 2))
    for i, q in enumerate(qpos):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        for s, gs in enumerate(geoms):
            low = np.inf
            for g in gs:
                axis = d.geom_xmat[g].reshape(3, 3)[:, 2]
                low = min(low, d.geom_xpos[g][2] - abs(axis[2]) * m.geom_size[g][1] - m.geom_size[g][0])
            out[i, s] = low
    return out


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


def retarget(motion: Motion, cfg: RetargetConfig | None = None, h1: H1Model | None = None) -> RobotMotion:
    """Retarget ``motion`` (ingested BVH) to the H1. See the package doc for the steps."""
    h1 = h1 or load_h1()
    cfg = cfg or preset_for(motion.mapping.name if motion.mapping else None)
    motion, start = trim_tpose(motion, cfg)
    targets = build_targets(motion, cfg, h1)
    qpos = solve(targets, motion.fps, cfg, h1)
    qpos = smooth_qpos(qpos, cfg.smoothing_sigma)
    lo, hi = h1.joint_limits[:, 0], h1.joint_limits[:, 1]
    qpos[:, 7:] = np.clip(qpos[:, 7:], lo, hi)  # hard limits, after smoothing
    qpos[:, 2] += ground_offsets(sole_heights(h1, qpos), targets.stance, cfg.smoothing_sigma)
    meta = {
        "source": motion.source,
        "source_sha256": _source_hash(motion.source),
        "source_start_frame": start,
        "config": cfg.to_json(),
        "config_sha256": hashlib.sha256(cfg.to_json().encode()).hexdigest(),
        "scale": targets.scale,
        "leg_scale": targets.leg_scale,
        "human_height": targets.human_height,
        "backend": cfg.backend,
    }
    return RobotMotion.from_qpos(qpos, motion.fps, contacts=targets.stance, valid=np.ones(qpos.shape[0], bool), meta=meta)


def solve(targets: Targets, fps: float, cfg: RetargetConfig, h1: H1Model) -> Array:
    """Run the configured IK backend over the targets. -> (T, nq) qpos."""
    if cfg.backend == "mink":
        from motionkit.retarget.mink_ik import MinkSolver

        return MinkSolver(h1, cfg).solve(targets.positions_w, targets.quats_w, fps)
    if cfg.backend == "placo":
        from motionkit.retarget.placo_ik import PlacoSolver

        return PlacoSolver(h1, cfg).solve(targets.positions_w, targets.quats_w, fps)
    raise RetargetError(f"unknown IK backend {cfg.backend!r} (mink or placo)")


def _source_hash(path: str) -> str:
    from pathlib import Path

    from motionkit.io_utils import sha256_file

    p = Path(path)
    return sha256_file(p) if p.is_file() else ""
