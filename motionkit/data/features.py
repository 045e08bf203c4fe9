"""AMP discriminator features of the StyleLoco paper, one definition for motionkit and gad.

Layout ``AMP_LAYOUT`` (version :data:`AMP_FEATURE_VERSION`), 47 values per state:

=================  ====  ==========================================
joint_pos          19    rad, H1 MJCF order
joint_vel          19    rad/s
root_lin_vel_b     3     m/s, root (pelvis) frame
root_ang_vel_b     3     rad/s, root frame
roll_pitch         2     rad (ZYX Euler of the root)
root_height        1     m above the floor
=================  ====  ==========================================

Transitions are pairs (s, s') of consecutive states at the control rate
(default 50 Hz), never across a clip boundary.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from motionkit.robot.h1 import NUM_JOINTS
from motionkit.robot.motion import RobotMotion
from motionkit.rotations import angular_velocity_w, make_continuous, quat_rotate_inv, roll_pitch_of, slerp

Array = NDArray[np.float64]

AMP_FEATURE_VERSION = "amp-h1-v1"
AMP_LAYOUT: tuple[tuple[str, int], ...] = (
    ("joint_pos", NUM_JOINTS),
    ("joint_vel", NUM_JOINTS),
    ("root_lin_vel_b", 3),
    ("root_ang_vel_b", 3),
    ("roll_pitch", 2),
    ("root_height", 1),
)
AMP_DIM = sum(n for _, n in AMP_LAYOUT)


def layout_slices() -> dict[str, slice]:
    """Name -> slice into a feature vector."""
    out, i = {}, 0
    for name, n in AMP_LAYOUT:
        out[name] = slice(i, i + n)
        i += n
    return out


def amp_features_from_state(
    joint_pos: Array, joint_vel: Array, lin_vel_w: Array, ang_vel_w: Array, root_quat_w: Array, root_height: Array
) -> Array:
    """Assemble the 47-value feature. Inputs (..., 19), (..., 19), (..., 3), (..., 3), (..., 4), (...,).

    World-frame velocities are rotated into the root frame here, so simulator and
    dataset share exactly this code.
    """
    lin_vel_b, ang_vel_b = quat_rotate_inv(root_quat_w, lin_vel_w), quat_rotate_inv(root_quat_w, ang_vel_w)
    return amp_features_from_body(joint_pos, joint_vel, lin_vel_b, ang_vel_b, roll_pitch_of(root_quat_w), root_height)


def amp_features_from_body(
    joint_pos: Array, joint_vel: Array, lin_vel_b: Array, ang_vel_b: Array, roll_pitch: Array, root_height: Array
) -> Array:
    """The 47-value feature from root-frame velocities (..., 3) and roll and pitch (..., 2) already at hand
    (a simulator's kinematics); the other inputs as in :func:`amp_features_from_state`."""
    return np.concatenate([joint_pos, joint_vel, lin_vel_b, ang_vel_b, roll_pitch, np.asarray(root_height)[..., None]], axis=-1)


def resample(motion: RobotMotion, fps: float) -> RobotMotion:
    """Resample to ``fps``: linear for positions and joints, slerp for the root rotation.

    Contacts and validity take the nearest source frame; a resampled frame is
    invalid if either neighbour is.
    """
    if abs(fps - motion.fps) < 1e-9:
        return motion
    t_src = np.arange(motion.num_frames) / motion.fps
    n = int(np.floor(t_src[-1] * fps + 1e-9)) + 1
    t_new = np.arange(n) / fps
    u = t_new * motion.fps
    i0 = np.clip(np.floor(u).astype(int), 0, motion.num_frames - 1)
    i1 = np.minimum(i0 + 1, motion.num_frames - 1)
    a = (u - i0)[:, None]

    def lerp(x: Array) -> Array:
        return (1 - a) * x[i0] + a * x[i1]

    q = make_continuous(motion.root_quat_w)
    rq = slerp(q[i0], q[i1], a[:, 0])
    nearest = np.clip(np.rint(u).astype(int), 0, motion.num_frames - 1)
    contacts = None if motion.contacts is None else motion.contacts[nearest]
    valid = None if motion.valid is None else (motion.valid[i0] & motion.valid[i1])
    return RobotMotion(
        fps, lerp(motion.root_pos_w), rq, lerp(motion.joint_pos), motion.joint_names, contacts, valid, dict(motion.meta)
    )


def motion_features(motion: RobotMotion) -> Array:
    """(T, 47) AMP features at the motion's own rate (velocities by central differences)."""
    dt = 1.0 / motion.fps
    jv = np.gradient(motion.joint_pos, dt, axis=0)
    lv = np.gradient(motion.root_pos_w, dt, axis=0)
    av = angular_velocity_w(motion.root_quat_w, dt)
    return amp_features_from_state(motion.joint_pos, jv, lv, av, motion.root_quat_w, motion.root_pos_w[:, 2])


@dataclass(frozen=True)
class TransitionBuffer:
    """(s, s') pairs of AMP features and the clip each came from."""

    s: Array  # (N, 47)
    s_next: Array  # (N, 47)
    clip: NDArray[np.int64]  # (N,) index of the source clip

    @property
    def size(self) -> int:
        return int(self.s.shape[0])


def transitions(clips: list[RobotMotion], fps: float = 50.0) -> TransitionBuffer:
    """Transition pairs of each clip resampled to ``fps``; no pair crosses a clip boundary."""
    s, s2, idx = [], [], []
    for k, clip in enumerate(clips):
        f = motion_features(resample(clip, fps))
        if f.shape[0] < 2:
            continue
        s.append(f[:-1])
        s2.append(f[1:])
        idx.append(np.full(f.shape[0] - 1, k, dtype=np.int64))
    if not s:
        return TransitionBuffer(np.zeros((0, AMP_DIM)), np.zeros((0, AMP_DIM)), np.zeros(0, dtype=np.int64))
    return TransitionBuffer(np.concatenate(s), np.concatenate(s2), np.concatenate(idx))


def normalisation(buf: TransitionBuffer, eps: float = 1e-6) -> tuple[Array, Array]:
    """Mean and std (47,) over all states of the buffer (s and s')."""
    x = np.concatenate([buf.s, buf.s_next]) if buf.size else np.zeros((1, AMP_DIM))
    return x.mean(0), np.maximum(x.std(0), eps)
