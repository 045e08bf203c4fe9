"""Stance detection on source feet and locking of stance feet on the robot.

Pure array functions: boolean stance masks (T,) per foot, and target edits.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from motionkit.retarget.config import ContactConfig
from motionkit.rotations import quat_from_axis_angle, yaw_of

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]


def runs(mask: Mask) -> list[tuple[int, int]]:
    """Half-open [start, end) index ranges where ``mask`` is True."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    d = np.diff(m.astype(np.int8))
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def clean_mask(mask: Mask, min_run: int, max_gap: int) -> Mask:
    """Fill False gaps up to ``max_gap`` frames between True runs, then drop runs shorter than ``min_run``."""
    out = np.asarray(mask, bool).copy()
    r = runs(out)
    for (_, e0), (s1, _) in zip(r[:-1], r[1:], strict=True):
        if s1 - e0 <= max_gap:
            out[e0:s1] = True
    for s, e in runs(out):
        if e - s < min_run:
            out[s:e] = False
    return out


def floor_level(z: Array) -> float:
    """Typical height of a foot point when on the floor: a low percentile of its track."""
    return float(np.percentile(z, 10.0))


def detect_stance(ankle_w: Array, toe_w: Array, fps: float, cfg: ContactConfig) -> Mask:
    """Stance of one foot from ankle and toe tracks (T, 3), source scale.

    A frame is stance when either the heel (ankle) or the toe is low (within
    ``height_margin`` of its floor level) and that same point is slower than
    ``speed_threshold`` horizontally.
    """
    t = ankle_w.shape[0]
    if t < 2:
        return np.ones(t, bool)
    stance = np.zeros(t, bool)
    for p in (ankle_w, toe_w):
        v = np.gradient(p[:, :2], 1.0 / fps, axis=0)
        speed = np.linalg.norm(v, axis=-1)
        low = p[:, 2] < floor_level(p[:, 2]) + cfg.height_margin
        stance |= low & (speed < cfg.speed_threshold)
    return clean_mask(stance, cfg.min_stance_frames, cfg.max_gap_frames)


def lock_weights(stance: Mask, blend_frames: int) -> tuple[Array, NDArray[np.int64]]:
    """Blend weight (T,) of the locked target and the stance run (index) each frame follows.

    Weight 1 in stance, ramping linearly to 0 over ``blend_frames`` outside;
    run index -1 where no stance run is within reach.
    """
    t = stance.shape[0]
    w = np.zeros(t)
    owner = np.full(t, -1, dtype=np.int64)
    dist = np.full(t, np.inf)
    for k, (s, e) in enumerate(runs(stance)):
        idx = np.arange(t)
        d = np.where(idx < s, s - idx, np.where(idx >= e, idx - e + 1, 0)).astype(float)
        better = d < dist
        dist[better] = d[better]
        owner[better] = k
    if blend_frames > 0:
        w = np.clip(1.0 - dist / (blend_frames + 1), 0.0, 1.0)
    else:
        w = (dist == 0).astype(float)
    owner[w == 0] = -1
    return w, owner


def lock_feet(pos: Array, quat: Array, stance: Mask, ground_z: float, blend_frames: int) -> tuple[Array, Array]:
    """Stance-locked foot targets: (T, 3) positions and (T, 4) wxyz orientations.

    In each stance run the foot is flat (yaw only, the run's mean heading), at
    ``ground_z`` and fixed at the run's median horizontal position; targets blend
    back to the free ones over ``blend_frames`` before and after the run.
    """
    out_p = pos.copy()
    out_q = quat.copy()
    w, owner = lock_weights(stance, blend_frames)
    r = runs(stance)
    yaw = yaw_of(quat)
    for k, (s, e) in enumerate(r):
        sel = owner == k
        if not sel.any():
            continue
        xy = np.median(pos[s:e, :2], axis=0)
        mean_yaw = float(np.arctan2(np.sin(yaw[s:e]).mean(), np.cos(yaw[s:e]).mean()))
        locked_p = np.array([xy[0], xy[1], ground_z])
        locked_q = quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), np.array(mean_yaw))
        ww = w[sel][:, None]
        out_p[sel] = ww * locked_p + (1 - ww) * pos[sel]
        # normalised linear blend of quaternions (short arc), adequate for small angles
        q = quat[sel] * np.where(np.sum(quat[sel] * locked_q, -1, keepdims=True) < 0, -1.0, 1.0)
        b = ww * locked_q + (1 - ww) * q
        out_q[sel] = b / np.linalg.norm(b, axis=-1, keepdims=True)
    return out_p, out_q
