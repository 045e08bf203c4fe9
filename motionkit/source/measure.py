"""Body measurements of a mapped source motion: bone lengths, standing height, T-pose test."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from motionkit.errors import SkeletonMappingError
from motionkit.source.mapping import CANONICAL_JOINTS
from motionkit.source.motion import Motion

Array = NDArray[np.float64]


def bone_lengths(motion: Motion) -> Array:
    """(T, J) distance of each joint to its parent (0 for the root)."""
    p = motion.parents.copy()
    p[p < 0] = 0
    d = np.linalg.norm(motion.positions_w - motion.positions_w[:, p], axis=-1)
    d[:, motion.parents < 0] = 0.0
    return d


def human_height(motion: Motion) -> float:
    """Standing height (m) of the mapped skeleton: T-pose frame or bone lengths.

    With a T-pose frame: head-joint height above the lower toe, plus a head-top
    allowance of 10 cm. Without: the chain toe-ankle-knee-hip-pelvis-spine-chest-neck-head
    of median bone lengths (vertical extent), plus the same allowance.
    """
    if motion.mapping is None:
        raise SkeletonMappingError(f"{motion.source}: height needs a skeleton mapping")
    head_top = 0.10
    tpose = motion.mapping.tpose_frame
    if tpose is not None and motion.meta.get("has_tpose", True) and tpose < motion.num_frames:
        f = tpose
        z = motion.positions_w[f]
        foot = min(z[motion.index(motion.mapping.joints[n]), 2] for n in ("left_toe", "right_toe", "left_ankle", "right_ankle"))
        head = z[motion.index(motion.mapping.joints["head"]), 2]
        if is_tpose(motion, f):
            return float(head - foot + head_top)
    return float(chain_height(motion) + head_top)


def chain_height(motion: Motion) -> float:
    """Ankle-to-head length from median distances along the canonical chain (m)."""
    c = {n: motion.canonical(n) for n in CANONICAL_JOINTS}

    def seg(a: str, b: str) -> float:
        return float(np.median(np.linalg.norm(c[a] - c[b], axis=-1)))

    leg = 0.5 * (
        seg("left_hip", "left_knee")
        + seg("left_knee", "left_ankle")
        + seg("right_hip", "right_knee")
        + seg("right_knee", "right_ankle")
    )
    # ankle height above the floor: median over frames of the lower ankle
    ankle = float(np.median(np.minimum(c["left_ankle"][:, 2], c["right_ankle"][:, 2])))
    hip_to_pelvis = 0.5 * float(
        np.median(np.abs(c["left_hip"][:, 2] - c["pelvis"][:, 2]) + np.abs(c["right_hip"][:, 2] - c["pelvis"][:, 2]))
    )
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
