"""Stance detection on source feet and locking of stance feet on the robot.

Pure array functions: boolean stance masks (T,) per foot, and target edits.
"""

from __future__ import annotations

from dataclasses import dataclass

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


def point_speed(p: Array, fps: float, one_sided: bool) -> Array:
    """(T,) horizontal speed of a point track (T, 3): central differences, or with ``one_sided`` the slower of
    the backward and forward ones (a foot that lands or lifts between two frames is still on the frame it
    stands on, on whichever side of it the motion is)."""
    if not one_sided:
        return np.linalg.norm(np.gradient(p[:, :2], 1.0 / fps, axis=0), axis=-1)
    step = np.linalg.norm(np.diff(p[:, :2], axis=0), axis=-1) * fps  # (T-1,)
    back = np.concatenate([step[:1], step])
    fwd = np.concatenate([step, step[-1:]])
    return np.minimum(back, fwd)


def detect_stance(ankle_w: Array, toe_w: Array, fps: float, cfg: ContactConfig, body_speed: Array | None = None) -> Mask:
    """Stance of one foot from ankle and toe tracks (T, 3), source scale.

    A frame is stance when either the heel (ankle) or the toe is low (within ``height_margin`` of its floor
    level) and that same point is slower than ``speed_threshold``, or than ``speed_threshold_body`` times the
    body's horizontal speed ``body_speed`` (T,) where that is higher (a running stance foot moves more per
    frame than a walking one).
    """
    t = ankle_w.shape[0]
    if t < 2:
        return np.ones(t, bool)
    limit = np.full(t, cfg.speed_threshold)
    if body_speed is not None and cfg.speed_threshold_body > 0:
        limit = np.maximum(limit, cfg.speed_threshold_body * body_speed)
    stance = np.zeros(t, bool)
    for p in (ankle_w, toe_w):
        low = p[:, 2] < floor_level(p[:, 2]) + cfg.height_margin
        stance |= low & (point_speed(p, fps, cfg.one_sided_speed) < limit)
    return clean_mask(stance, cfg.min_stance_frames, cfg.max_gap_frames)


def lock_weights(stance: Mask, blend_frames: int) -> Array:
    """Blend weights (K, T) of each stance run's locked target.

    Run k weighs 1 on its own frames and ramps linearly to 0 over ``blend_frames``
    before and after; where two ramps overlap (a short swing) the weights are
    scaled to sum to 1, so the blended target stays continuous.
    """
    return run_weights(runs(stance), stance.shape[0], blend_frames)


def _ramp(s: int, e: int, t: int, blend_frames: int) -> tuple[int, int, Array]:
    """The frames [lo, hi) where run [s, e) has weight, and its weights there (1 inside, a linear ramp outside)."""
    lo, hi = max(0, s - blend_frames), min(t, e + blend_frames)
    idx = np.arange(lo, hi)
    d = np.where(idx < s, s - idx, np.where(idx >= e, idx - e + 1, 0)).astype(float)
    return lo, hi, np.clip(1.0 - d / (blend_frames + 1), 0.0, 1.0)


def run_weights(rs: list[tuple[int, int]], t: int, blend_frames: int) -> Array:
    """:func:`lock_weights` of given half-open runs ``rs`` over ``t`` frames, dense (K, T)."""
    w = np.zeros((len(rs), t))
    for k, (s, e) in enumerate(rs):
        lo, hi, wk = _ramp(s, e, t, blend_frames)
        w[k, lo:hi] = wk
    total = w.sum(axis=0)
    over = total > 1.0
    w[:, over] /= total[over]
    return w


Runs = list[tuple[int, int]] | NDArray[np.int64]
"""Half-open [start, end) frame ranges, sorted: a list of pairs, or a (K, 2) array."""


def blend_locked(
    rs: Runs, locked: Array, free: Array, blend_frames: int, align: bool = False, start: int = 0, t: int = 0
) -> Array:
    """``free`` (T, D) with each run's ``locked`` value (K, D) blended in by :func:`lock_weights`' weights; with
    ``align`` (quaternions) each locked value takes the sign nearer the free one. With ``t``, ``free`` holds frames
    [start, start + T) of a take of ``t`` frames (the same values as blending the whole take). Cost and memory
    grow with T and the runs' lengths, not with T x K."""
    n = free.shape[0]
    t = t or n
    total, acc = np.zeros(n), np.zeros_like(free)
    for k in _runs_reaching(rs, blend_frames, start, start + n):
        lo, hi, w = _ramp(int(rs[k][0]), int(rs[k][1]), t, blend_frames)
        a, b = max(lo, start), min(hi, start + n)
        w = w[a - lo : b - lo]
        v = np.broadcast_to(locked[k], (b - a, free.shape[1]))
        if align:
            v = v * np.where(np.einsum("tc,tc->t", free[a - start : b - start], v) < 0, -1.0, 1.0)[:, None]
        total[a - start : b - start] += w
        acc[a - start : b - start] += w[:, None] * v
    norm = 1.0 / np.maximum(total, 1.0)
    return acc * norm[:, None] + (1.0 - total * norm)[:, None] * free


def _runs_reaching(rs: Runs, blend_frames: int, start: int, end: int) -> range:
    """Indices of the sorted runs ``rs`` whose blend reaches frames [start, end)."""
    r = np.asarray(rs, dtype=np.int64).reshape(-1, 2)
    first = int(np.searchsorted(r[:, 1] + blend_frames, start, side="right"))
    last = int(np.searchsorted(r[:, 0] - blend_frames, end, side="left"))
    return range(first, max(first, last))


def held_runs(rs: list[tuple[int, int]], t: int, hold_frames: int) -> list[tuple[int, int]]:
    """Each stance run grown by up to ``hold_frames`` on each side, never into more than a third of the swing
    beside it (nor past the take's ends): the horizontal lock of one step never reaches the next step's."""
    out = []
    for k, (s, e) in enumerate(rs):
        before = s - (rs[k - 1][1] if k > 0 else -3 * hold_frames)
        after = (rs[k + 1][0] if k + 1 < len(rs) else t + 3 * hold_frames) - e
        out.append((max(0, s - min(hold_frames, before // 3)), min(t, e + min(hold_frames, after // 3))))
    return out


@dataclass(frozen=True)
class StanceLocks:
    """One foot target's stance locks over a take (:func:`stance_locks`): K stance runs and their locked poses."""

    runs: NDArray[np.int64]  # (K, 2) [start, end) of each stance run: the vertical and orientation lock
    xy_runs: NDArray[np.int64]  # (K, 2) the same runs held longer at their edges (:func:`held_runs`): the horizontal lock
    pos: Array  # (K, 3) each run's locked position: its median horizontal position, at the ground height
    quat: Array  # (K, 4) wxyz each run's flat orientation: yaw only, the run's mean heading
    frames: int  # T, the take's frame count


def stance_locks(pos: Array, quat: Array, stance: Mask, ground_z: float, hold_frames: int = 0) -> StanceLocks:
    """The :class:`StanceLocks` of foot targets (T, 3) and (T, 4) over their stance mask (T,). A measure."""
    rs = runs(stance)
    xy_runs = held_runs(rs, len(stance), hold_frames) if hold_frames > 0 else rs
    locked_p, locked_q = np.zeros((len(rs), 3)), np.zeros((len(rs), 4))
    if rs:
        yaw = yaw_of(quat)
        for k, (s, e) in enumerate(rs):
            xy = np.median(pos[s:e, :2], axis=0)
            mean_yaw = float(np.arctan2(np.sin(yaw[s:e]).mean(), np.cos(yaw[s:e]).mean()))
            locked_p[k] = [xy[0], xy[1], ground_z]
            locked_q[k] = quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), np.array(mean_yaw))
    as_pairs = np.array(rs, dtype=np.int64).reshape(-1, 2), np.array(xy_runs, dtype=np.int64).reshape(-1, 2)
    return StanceLocks(*as_pairs, locked_p, locked_q, len(stance))


def apply_locks(locks: StanceLocks, pos: Array, quat: Array, blend_frames: int, start: int = 0) -> tuple[Array, Array]:
    """Frames [start, start + T) of the stance-locked foot targets, from those frames' free targets (T, 3), (T, 4).

    In each stance run the foot is flat (yaw only, the run's mean heading), at
    the ground height and fixed at the run's median horizontal position; targets
    blend back to the free ones over ``blend_frames`` before and after the run. The
    horizontal lock lasts longer on each side than the vertical one (``locks.xy_runs``),
    so a foot lifts before it moves on and arrives before it sets down (no
    skimming along the floor). Frame-local given the locks.
    """
    if not len(locks.runs):
        return pos.copy(), quat.copy()
    t, lp = locks.frames, locks.pos
    out_p = np.concatenate(
        [
            blend_locked(locks.xy_runs, lp[:, :2], pos[:, :2], blend_frames, start=start, t=t),
            blend_locked(locks.runs, lp[:, 2:], pos[:, 2:], blend_frames, start=start, t=t),
        ],
        1,
    )
    out_q = blend_locked(locks.runs, locks.quat, quat, blend_frames, align=True, start=start, t=t)  # renormalised below
    out_q /= np.linalg.norm(out_q, axis=-1, keepdims=True)
    return out_p, out_q


def lock_feet(
    pos: Array, quat: Array, stance: Mask, ground_z: float, blend_frames: int, hold_frames: int = 0
) -> tuple[Array, Array]:
    """Stance-locked foot targets over a whole take: (T, 3) positions and (T, 4) wxyz orientations
    (:func:`stance_locks` at ``ground_z``, then :func:`apply_locks`)."""
    return apply_locks(stance_locks(pos, quat, stance, ground_z, hold_frames), pos, quat, blend_frames)


def frames_from_stance(stance: Mask) -> Array:
    """(T,) frames from each frame to the nearest stance frame (0 in stance; inf where there is none)."""
    t = stance.shape[0]
    idx = np.flatnonzero(stance)
    if len(idx) == 0:
        return np.full(t, np.inf)
    pos = np.searchsorted(idx, np.arange(t))
    before = np.abs(np.arange(t) - idx[np.clip(pos - 1, 0, len(idx) - 1)])
    after = np.abs(idx[np.clip(pos, 0, len(idx) - 1)] - np.arange(t))
    return np.minimum(before, after).astype(float)


def lowest_foot_height(ankle_z: Array, toe_z: Array, floors: tuple[float, float] | None = None) -> Array:
    """(T,) lowest point of a human foot above the floor: min(heel, toe), the heel being the ankle above its
    floor level and the toe the toe joint above its own (both 0 in flat stance), never below 0. ``floors``: the
    take's (ankle, toe) :func:`floor_level`, where the tracks are a window of it."""
    fa, ft = floors if floors is not None else (floor_level(ankle_z), floor_level(toe_z))
    return np.maximum(np.minimum(ankle_z - fa, toe_z - ft), 0.0)


def swing_ceiling(z: Array, low_offset: Array, human_low: Array, factor: float, lowest: float) -> Array:
    """Foot frame target heights (T,) whose lowest foot point is at most ``factor`` times the scaled human's
    lowest foot point ``human_low`` (T,), or ``lowest`` (m), whichever is higher. A flat H1 foot that follows
    the human ankle lifts as a whole where the human foot rolls over its toe, so without a ceiling its swing
    rises to the human heel's height rather than to the human foot's lowest point. ``factor`` 0 disables it."""
    if factor <= 0:
        return z
    return np.minimum(z, np.maximum(factor * human_low, lowest) - low_offset)


def swing_floor(z: Array, low_offset: Array, stance: Mask, clearance: float, ramp_frames: int, start: int = 0) -> Array:
    """Foot frame target heights (T,) whose lowest foot point (``z + low_offset``, the offset from the target's
    orientation) is never below the floor and, from ``ramp_frames`` frames before or after a stance on (rising
    linearly from the stance edge, :func:`stance_ramp`), ``clearance`` (m) above it: a swing foot stays clear of
    the floor even where the human's barely lifts, instead of brushing it at walking speed. ``clearance`` 0 keeps
    only the floor. ``z`` may be frames [start, start + T) of the take whose stance mask is ``stance``."""
    ramp = stance_ramp(stance, ramp_frames, start, start + z.shape[0])
    return np.maximum(z, clearance * ramp - low_offset)


def stance_ramp(stance: Mask, ramp_frames: int, start: int = 0, end: int | None = None) -> Array:
    """(end - start,) 0 in stance, rising linearly to 1 over ``ramp_frames`` from each stance edge: frames
    [start, end) of the take's stance mask (T,), read within ``ramp_frames`` of them only."""
    end = stance.shape[0] if end is None else end
    r = max(ramp_frames, 1)
    lo, hi = max(0, start - r), min(stance.shape[0], end + r)  # a stance farther away ramps to 1 all the same
    return np.clip(frames_from_stance(stance[lo:hi])[start - lo : end - lo] / r, 0.0, 1.0)
