"""A policy's style against a dataset's clips, measured without any trained discriminator.

Per frame, a descriptor of 41 values (:data:`DESCRIPTOR_NAMES`): the 19 joint positions, the 19 joint
velocities by finite differences at the motion's own rate ((q' - q) * fps of each transition), root
height, roll and pitch. Every dimension is standardised by the mocap's pooled mean and std over all the
styles compared (:func:`standardiser`), so radians, rad/s and metres weigh alike.

Between Gaussian fits of policy frames (mu_p, S_p) and clip frames (mu_m, S_m), the Frechet distance

    FD = |mu_p - mu_m|^2 + Tr(S_p + S_m - 2 (S_p S_m)^(1/2))

is reported as the total, the mean term (posture) and the covariance term (movement: amplitudes and
how joints move together). A student's gap closed is G = 1 - FD(student) / FD(teacher) (1: the clips'
distribution, 0: no nearer than the teacher, < 0: further). A policy's nearest style at a style's command
is the style whose clips are nearest by FD. Beside it: arm posture (shoulder roll and elbow means per side),
gait amplitudes (p95 - p5 of hip pitch, knee and shoulder pitch, mean of both sides) and the step rate
(:func:`step_rate`: steps per second from the legs' fore-aft sweep; with the command's speed, the stride).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from motionkit.data.features import AMP_DIM, layout_slices
from motionkit.robot.h1 import H1_JOINTS, NUM_JOINTS

Array = NDArray[np.float64]

_F = layout_slices()
DESCRIPTOR_NAMES: tuple[str, ...] = (
    tuple(f"q[{j}]" for j in H1_JOINTS) + tuple(f"qd[{j}]" for j in H1_JOINTS) + ("root_height", "roll", "pitch")
)
DESCRIPTOR_DIM = len(DESCRIPTOR_NAMES)
POSTURE_JOINTS = ("left_shoulder_roll", "right_shoulder_roll", "left_elbow", "right_elbow")
"""Joints whose mean is reported as the arm posture."""
AMPLITUDE_KINDS = ("hip_pitch", "knee", "shoulder_pitch")
"""Joint kinds whose p95 - p5 range (mean of both sides) is reported as a gait amplitude."""
STEP_THRESHOLD = 0.3
"""A step is a crossing of the legs' sweep to this share of its half-range on the other side of its median."""


@dataclass(frozen=True)
class Frechet:
    """Frechet distance between two Gaussian fits, split into its two terms."""

    total: float
    mean: float
    """|mu_p - mu_m|^2: posture."""
    cov: float
    """Tr(S_p + S_m - 2 (S_p S_m)^(1/2)): movement."""


def descriptor(s: Array, s_next: Array, fps: float) -> Array:
    """(N, 41) frame descriptors of (N, 47) AMP transitions (s, s') sampled at ``fps``."""
    s, s_next = np.asarray(s, dtype=np.float64), np.asarray(s_next, dtype=np.float64)
    if s.ndim != 2 or s.shape[1] != AMP_DIM or s.shape != s_next.shape:
        raise ValueError(f"expected two (N, {AMP_DIM}) arrays of AMP states, got {s.shape} and {s_next.shape}")
    q, q2 = s[:, _F["joint_pos"]], s_next[:, _F["joint_pos"]]
    return np.concatenate([q, (q2 - q) * fps, s[:, _F["root_height"]], s[:, _F["roll_pitch"]]], axis=1)


def standardiser(frames: list[Array], eps: float = 1e-6) -> tuple[Array, Array]:
    """Pooled mean and std (41,) of the mocap frames of every style compared."""
    x = np.concatenate([np.asarray(f, dtype=np.float64) for f in frames])
    return np.asarray(x.mean(0), dtype=np.float64), np.asarray(np.maximum(x.std(0), eps), dtype=np.float64)


def gaussian(x: Array) -> tuple[Array, Array]:
    """Mean (D,) and covariance (D, D) of (N >= 2, D) frames."""
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 2 or x.shape[0] < 2:
        raise ValueError(f"a Gaussian fit needs (N >= 2, D) frames, got {x.shape}")
    return np.asarray(x.mean(0), dtype=np.float64), np.asarray(np.cov(x, rowvar=False), dtype=np.float64)


def _sqrt_psd(a: Array) -> Array:
    w, v = np.linalg.eigh(0.5 * (a + a.T))
    return (v * np.sqrt(np.clip(w, 0.0, None))) @ v.T


def frechet(mu_p: Array, cov_p: Array, mu_m: Array, cov_m: Array) -> Frechet:
    """FD of two Gaussians; Tr (S_p S_m)^(1/2) = Tr (A S_m A)^(1/2) with A = S_p^(1/2) (both PSD)."""
    a = _sqrt_psd(cov_p)
    cross = float(np.sqrt(np.clip(np.linalg.eigvalsh(a @ cov_m @ a), 0.0, None)).sum())
    mean = float(np.sum((np.asarray(mu_p) - np.asarray(mu_m)) ** 2))
    cov = max(float(np.trace(cov_p) + np.trace(cov_m) - 2.0 * cross), 0.0)
    return Frechet(mean + cov, mean, cov)


def frechet_frames(policy: Array, clips: Array, mean: Array, std: Array) -> Frechet:
    """FD between (N, 41) policy and (M, 41) clip frames, both standardised by (mean, std)."""
    p, m = gaussian((policy - mean) / std), gaussian((clips - mean) / std)
    return frechet(*p, *m)


@dataclass(frozen=True)
class DimensionTerm:
    """One descriptor dimension's part of a Frechet distance with its covariances' cross terms left out."""

    name: str
    mean: float
    """(mu_p - mu_m)^2, standardised: the FD's mean term is the sum of these."""
    spread: float
    """(sd_p - sd_m)^2, standardised: summed, the covariance term the FD would have with diagonal covariances."""
    policy_mean: float
    """The policy frames' mean, in the dimension's own unit (rad, rad/s, m)."""
    clips_mean: float


def dimension_terms(policy_mean: Array, policy_std: Array, clips: Array, mean: Array, std: Array) -> list[DimensionTerm]:
    """Each of the 41 dimensions' :class:`DimensionTerm` of policy frames with moments (``policy_mean``,
    ``policy_std``), (41,) each, against (M, 41) ``clips``, standardised by (mean, std); largest first."""
    clips = np.asarray(clips, dtype=np.float64)
    mu_p, sd_p = (np.asarray(policy_mean) - mean) / std, np.asarray(policy_std) / std
    mu_m, sd_m = (clips.mean(0) - mean) / std, clips.std(0, ddof=1) / std
    terms = [
        DimensionTerm(
            n, float((mu_p[i] - mu_m[i]) ** 2), float((sd_p[i] - sd_m[i]) ** 2), float(policy_mean[i]), float(clips[:, i].mean())
        )
        for i, n in enumerate(DESCRIPTOR_NAMES)
    ]
    return sorted(terms, key=lambda t: -(t.mean + t.spread))


def gap_closed(student: float, teacher: float) -> float:
    """G = 1 - FD(student) / FD(teacher)."""
    return 1.0 - student / teacher if teacher > 0 else float("nan")


def gait_summary(frames: Array) -> dict[str, float]:
    """Arm posture means and gait amplitudes (rad) of (N, 41) descriptor frames."""
    q = np.asarray(frames)[:, :NUM_JOINTS]
    out = {f"mean {j}": float(q[:, H1_JOINTS.index(j)].mean()) for j in POSTURE_JOINTS}
    for kind in AMPLITUDE_KINDS:
        idx = [H1_JOINTS.index(f"{side}_{kind}") for side in ("left", "right")]
        p95, p5 = np.percentile(q[:, idx], 95, axis=0), np.percentile(q[:, idx], 5, axis=0)
        out[f"range {kind}"] = float(np.mean(p95 - p5))
    return out


def step_flips(sweep: Array, threshold: float = STEP_THRESHOLD) -> NDArray[np.int64]:
    """Frame indices where a (T,) legs' sweep (:func:`gad.env.gait.leg_sweep`) reaches ``threshold`` of its
    half-range ((p95 - p5) / 2) on the other side of its median from the last such frame: one per step. A
    trigger with two levels, so jitter about the median counts no step."""
    x = np.asarray(sweep, dtype=np.float64)
    if len(x) < 2:
        return np.zeros(0, dtype=np.int64)
    x = x - np.median(x)
    th = threshold * 0.5 * (np.percentile(x, 95) - np.percentile(x, 5))
    side = np.where(x > th, 1, np.where(x < -th, -1, 0))
    held = np.flatnonzero(side)
    if len(held) < 2:
        return np.zeros(0, dtype=np.int64)
    changes = np.flatnonzero(np.diff(side[held]) != 0) + 1
    return held[changes].astype(np.int64)


def step_rate(sweeps: list[Array], fps: float) -> float:
    """Steps per second over motions' (T_i,) legs' sweeps at ``fps``: the steps (:func:`step_flips`) between each
    motion's first and last step, over the time between them, pooled over the motions; nan without two steps in one."""
    steps, seconds = 0, 0.0
    for x in sweeps:
        f = step_flips(x)
        if len(f) >= 2:
            steps, seconds = steps + len(f) - 1, seconds + (f[-1] - f[0]) / fps
    return steps / seconds if seconds > 0 else float("nan")


@dataclass(frozen=True)
class StyleScore:
    """One policy at one style's command."""

    style: str
    command_vx: float
    frames: int
    fd: Frechet
    """Against its own style's clips."""
    fd_by_style: dict[str, float]
    """Total FD against every style's clips."""
    nearest: str
    gait: dict[str, float]
    """:func:`gait_summary` of the policy's frames, and ``steps per s`` (:func:`step_rate`) of its rollouts."""
    frame_mean: Array
    """(41,) the policy frames' mean (for :func:`dimension_terms`)."""
    frame_std: Array
    """(41,) their std (ddof 1, as the Gaussian fit's covariance)."""


def score_style(
    style: str,
    command_vx: float,
    policy: Array,
    clips: dict[str, Array],
    std: tuple[Array, Array],
    steps_per_s: float = float("nan"),
) -> StyleScore:
    """Score (N, 41) policy frames rolled at ``style``'s command against every style's (M_s, 41) clip frames;
    ``steps_per_s``: the rollouts' :func:`step_rate`."""
    by = {s: frechet_frames(policy, c, *std) for s, c in clips.items()}
    totals = {s: f.total for s, f in by.items()}
    gait = {**gait_summary(policy), "steps per s": steps_per_s}
    nearest = min(totals, key=totals.__getitem__)
    p = np.asarray(policy, dtype=np.float64)
    return StyleScore(style, command_vx, len(p), by[style], totals, nearest, gait, p.mean(0), p.std(0, ddof=1))


@dataclass(frozen=True)
class Asymmetry:
    """Left/right asymmetry of a gait (1.0 = symmetric)."""

    stance_ratio: float
    """Share of frames the left foot is in contact over the right foot's share."""
    knee_range_ratio: float
    """Left knee flexion range (p95 - p5) over the right knee's."""


def gait_asymmetry(joint_pos: Array, contacts: NDArray) -> Asymmetry:
    """:class:`Asymmetry` of (T, 19) joint positions and (T, 2) foot contacts (left, right)."""
    q, c = np.asarray(joint_pos, dtype=np.float64), np.asarray(contacts, dtype=bool)
    if q.ndim != 2 or q.shape[1] != NUM_JOINTS or c.shape != (len(q), 2):
        raise ValueError(f"expected (T, {NUM_JOINTS}) joints and (T, 2) contacts, got {q.shape} and {c.shape}")
    share = c.mean(0)
    knees = q[:, [H1_JOINTS.index("left_knee"), H1_JOINTS.index("right_knee")]]
    rng = np.percentile(knees, 95, axis=0) - np.percentile(knees, 5, axis=0)
    return Asymmetry(float(share[0]) / max(float(share[1]), 1e-9), float(rng[0]) / max(float(rng[1]), 1e-9))
