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


def lock_weights(stance: Mask, blend_frames: int) -> Array:
    """Blend weights (K, T) of each stance run's locked target.

    Run k weighs 1 on its own frames and ramps linearly to 0 over ``blend_frames``
    before and after; where two ramps overlap (a short swing) the weights are
    scaled to sum to 1, so the blended target stays continuous.
    """
    t = stance.shape[0]
    idx = np.arange(t)
    rs = runs(stance)
    w = np.zeros((len(rs), t))
    for k, (s, e) in enumerate(rs):
        d = np.where(idx < s, s - idx, np.where(idx >= e, idx - e + 1, 0)).astype(float)
        w[k] = np.clip(1.0 - d / (blend_frames + 1), 0.0, 1.0) if blend_frames > 0 else (d == 0)
    total = w.sum(axis=0)
    over = total > 1.0
    w[:, over] /= total[over]
    return w


def lock_feet(
    pos: Array, quat: Array, stance: Mask, ground_z: float, blend_frames: int, hold_frames: int = 0
) -> tuple[Array, Array]:
    """Stance-locked foot targets: (T, 3) positions and (T, 4) wxyz orientations.

    In each stance run the foot is flat (yaw only, the run's mean heading), at
    ``ground_z`` and fixed at the run's median horizontal position; targets blend
    back to the free ones over ``blend_frames`` before and after the run. The
    horizontal lock lasts ``hold_frames`` longer on each side than the vertical
    one, so a foot lifts before it moves on and arrives before it sets down
    (no skimming along the floor).
    """
    w = lock_weights(stance, blend_frames)  # (K, T)
    if w.shape[0] == 0:
        return pos.copy(), quat.copy()
    w_xy = w
    if hold_frames > 0:
        grown = np.convolve(stance.astype(float), np.ones(2 * hold_frames + 1), mode="same") > 0
        w_xy = _regroup(lock_weights(grown, blend_frames), runs(grown), runs(stance))
    yaw = yaw_of(quat)
    locked_p, locked_q = [], []
    for s, e in runs(stance):
        xy = np.median(pos[s:e, :2], axis=0)
        mean_yaw = float(np.arctan2(np.sin(yaw[s:e]).mean(), np.cos(yaw[s:e]).mean()))
        locked_p.append([xy[0], xy[1], ground_z])
        locked_q.append(quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), np.array(mean_yaw)))
    lp, lq = np.array(locked_p), np.array(locked_q)  # (K, 3), (K, 4)
    free = 1.0 - w.sum(axis=0)  # (T,)
    free_xy = 1.0 - w_xy.sum(axis=0)
    out_p = np.concatenate(
        [w_xy.T @ lp[:, :2] + free_xy[:, None] * pos[:, :2], (w.T @ lp[:, 2:] + free[:, None] * pos[:, 2:])], 1
    )
    # weighted quaternion average (signs aligned to the free orientation), renormalised
    sign = np.where(np.einsum("tc,kc->kt", quat, lq) < 0, -1.0, 1.0)  # (K, T)
    out_q = np.einsum("kt,kc->tc", w * sign, lq) + free[:, None] * quat
    out_q /= np.linalg.norm(out_q, axis=-1, keepdims=True)
    return out_p, out_q


def _regroup(w_grown: Array, grown_runs: list[tuple[int, int]], stance_runs: list[tuple[int, int]]) -> Array:
    """Weights of the grown runs re-indexed to the stance runs they contain (merged runs share one lock)."""
    out = np.zeros((len(stance_runs), w_grown.shape[1]))
    for k, (s, e) in enumerate(stance_runs):
        g = next(i for i, (gs, ge) in enumerate(grown_runs) if gs <= s and e <= ge)
        first = next(j for j, (s2, _) in enumerate(stance_runs) if grown_runs[g][0] <= s2 < grown_runs[g][1])
        if first == k:  # the first stance run of a merged group carries the group's weight
            out[k] = w_grown[g]
    return out
