"""Body measurements of a mapped source motion: bone lengths, standing height, T-pose test."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from motionkit.errors import SkeletonMappingError
from motionkit.rotations import heading_from_hips, quat_rotate_inv
from motionkit.source.motion import Motion

HEAD_TOP = 0.10
"""Head joint to the top of the head (m), added to the joint extent for a standing height."""

Array = NDArray[np.float64]


class Tracks(Protocol):
    """Canonical joint tracks of a take: a :class:`Motion`, or a view that makes each track when asked for one
    (:class:`motionkit.retarget.keypoints.SmoothedTracks`)."""

    def canonical(self, name: str) -> Array:
        """(T, 3) world positions of a canonical joint."""
        ...


def bone_lengths(motion: Motion) -> Array:
    """(T, J) distance of each joint to its parent (0 for the root)."""
    p = motion.parents.copy()
    p[p < 0] = 0
    d = np.linalg.norm(motion.positions_w - motion.positions_w[:, p], axis=-1)
    d[:, motion.parents < 0] = 0.0
    return d


def _median_distance(motion: Tracks, a: str, b: str) -> float:
    return float(np.median(np.linalg.norm(motion.canonical(a) - motion.canonical(b), axis=-1)))


def human_leg_length(motion: Tracks) -> float:
    """Median hip-knee plus knee-ankle distance of both legs (m). A measure."""
    d = lambda a, b: _median_distance(motion, a, b)
    return 0.5 * (
        d("left_hip", "left_knee") + d("left_knee", "left_ankle") + d("right_hip", "right_knee") + d("right_knee", "right_ankle")
    )


def human_arm_length(motion: Tracks) -> float:
    """Median shoulder-elbow plus elbow-wrist distance of both arms (m). A measure."""
    d = lambda a, b: _median_distance(motion, a, b)
    return 0.5 * sum(d(f"{s}_shoulder", f"{s}_elbow") + d(f"{s}_elbow", f"{s}_wrist") for s in ("left", "right"))


def human_height(motion: Motion) -> float:
    """Standing height (m) of the mapped skeleton: T-pose frame or bone lengths.

    With a T-pose frame: head-joint height above the lower toe, plus a head-top
    allowance of 10 cm. Without: the chain toe-ankle-knee-hip-pelvis-spine-chest-neck-head
    of median bone lengths (vertical extent), plus the same allowance.
    """
    f = tpose_frame(motion)
    h = tpose_height(motion, f) if f is not None else None
    return h if h is not None else float(chain_height(motion) + HEAD_TOP)


def tpose_frame(motion: Motion) -> int | None:
    """The frame the skeleton mapping names as its T-pose, where the take has it; None otherwise."""
    if motion.mapping is None:
        raise SkeletonMappingError(f"{motion.source}: height needs a skeleton mapping")
    f = motion.mapping.tpose_frame
    return f if f is not None and motion.meta.get("has_tpose", True) and f < motion.num_frames else None


def tpose_height(motion: Motion, frame: int) -> float | None:
    """The T-pose height of :func:`human_height` at ``frame`` (reads that frame only), or None where the pose
    there is not a T-pose."""
    assert motion.mapping is not None
    z = motion.positions_w[frame]
    foot = min(z[motion.index(motion.mapping.joints[n]), 2] for n in ("left_toe", "right_toe", "left_ankle", "right_ankle"))
    head = z[motion.index(motion.mapping.joints["head"]), 2]
    return float(head - foot + HEAD_TOP) if is_tpose(motion, frame) else None


def chain_height(motion: Tracks) -> float:
    """Ankle-to-head length from median distances along the canonical chain (m)."""
    c = motion.canonical

    def seg(a: str, b: str) -> float:
        return _median_distance(motion, a, b)

    leg = human_leg_length(motion)
    # ankle height above the floor: median over frames of the lower ankle
    ankle = float(np.median(np.minimum(c("left_ankle")[:, 2], c("right_ankle")[:, 2])))
    pelvis_z = c("pelvis")[:, 2]
    hip_to_pelvis = 0.5 * float(np.median(np.abs(c("left_hip")[:, 2] - pelvis_z) + np.abs(c("right_hip")[:, 2] - pelvis_z)))
    trunk = seg("pelvis", "spine") + seg("spine", "chest") + seg("chest", "neck") + seg("neck", "head")
    return leg + ankle + hip_to_pelvis + trunk


def is_tpose(motion: Motion, frame: int) -> bool:
    """True when arms are near horizontal and legs straight at ``frame``."""
    m = motion.mapping
    if m is None:
        return False
    p = motion.positions_w[frame]

    def g(n: str) -> Array:
        return p[motion.index(m.joints[n])]

    arm = g("left_wrist") - g("left_shoulder")
    leg = g("left_ankle") - g("left_hip")
    arm_flat = abs(arm[2]) < 0.25 * np.linalg.norm(arm)
    leg_down = -leg[2] > 0.9 * np.linalg.norm(leg)
    return bool(arm_flat and leg_down)


@dataclass(frozen=True)
class RootSpeeds:
    """How fast a take's pelvis moves (m/s): horizontal speed statistics and the median forward speed."""

    mean: float
    median: float
    p95: float
    max: float
    forward_median: float
    """Median speed along the heading from the hips (negative: walking backwards)."""


def root_speeds(motion: Motion) -> RootSpeeds:
    """The :class:`RootSpeeds` of a mapped take of at least 2 frames (central differences at the take's rate)."""
    if motion.mapping is None or motion.num_frames < 2:
        raise SkeletonMappingError(f"{motion.source}: speeds need a skeleton mapping and at least 2 frames")
    v = np.gradient(motion.canonical("pelvis"), 1.0 / motion.fps, axis=0)
    v_h = quat_rotate_inv(heading_from_hips(motion.canonical("left_hip"), motion.canonical("right_hip")), v)
    speed = np.linalg.norm(v[:, :2], axis=1)
    stats = (speed.mean(), np.median(speed), np.percentile(speed, 95), speed.max(), np.median(v_h[:, 0]))
    return RootSpeeds(*(float(x) for x in stats))
