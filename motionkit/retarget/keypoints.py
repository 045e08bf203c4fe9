"""Source geometry for the robot's targets: scaled keypoints, orientation frames and body measures.

Pure functions over a :class:`~motionkit.source.motion.Motion`'s arrays (T frames). Every function that
reads the whole take (a median, a floor level) is a *measure*; the others are frame-local, so they give the
same values on any window of frames (:func:`motionkit.retarget.targets.window_targets`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter1d

from motionkit.errors import RetargetError
from motionkit.retarget.contacts import floor_level, lowest_foot_height
from motionkit.robot.h1 import FOOT_SOLE_DEPTH, arm_geometry
from motionkit.rotations import frame_from_y_z, quat_conj, quat_from_axis_angle, quat_mul, quat_rotate, yaw_of, yaw_quat
from motionkit.source.measure import Tracks
from motionkit.source.motion import Motion

Array = NDArray[np.float64]

CANONICAL_SMOOTHING_TRUNCATE = 4.0
"""Gaussian kernels reach this many sigmas (scipy's default): a window's frames that far from its ends are exact."""


def smoothing_radius(sigma: float) -> int:
    """Frames on each side that a Gaussian of ``sigma`` frames reads (0 for no smoothing)."""
    return int(CANONICAL_SMOOTHING_TRUNCATE * sigma + 0.5) if sigma > 0 else 0


def smoothed(motion: Motion, sigma: float, joints: list[int] | None = None) -> Motion:
    """``motion`` with its joint positions Gaussian-smoothed over time (sigma in frames); with ``joints``, only
    those joints are kept (the same values as smoothing them all: each joint's track is filtered alone)."""
    pos = motion.positions_w if joints is None else motion.positions_w[:, joints]  # indexing copies: filtered in place
    if sigma > 0:
        pos = _smooth(pos, sigma, None if joints is None else pos)
    if joints is None:
        return Motion(**{**motion.__dict__, "positions_w": pos})
    names = tuple(motion.joint_names[j] for j in joints)
    quats = np.broadcast_to(np.array([1.0, 0.0, 0.0, 0.0]), (pos.shape[0], len(joints), 4))
    kw = {**motion.__dict__, "joint_names": names, "parents": np.full(len(joints), -1), "positions_w": pos, "quats_w": quats}
    return Motion(**{**kw, "offsets": np.zeros((len(joints), 3))})


def _smooth(pos: Array, sigma: float, out: Array | None = None) -> Array:
    """(T, ...) positions Gaussian-smoothed along time (axis 0), ends extended with their nearest frame."""
    return gaussian_filter1d(pos, sigma, axis=0, mode="nearest", truncate=CANONICAL_SMOOTHING_TRUNCATE, output=out)


@dataclass(frozen=True)
class SmoothedTracks:
    """A take's canonical joint tracks, each smoothed as :func:`smoothed` smooths it when it is asked for: the
    same values, with one (T, 3) track in memory at a time instead of the skeleton's (the whole-take measures)."""

    motion: Motion
    sigma: float  # Gaussian sigma, frames (0: unsmoothed)

    def canonical(self, name: str) -> Array:
        """(T, 3) the smoothed world positions of a canonical joint."""
        p = self.motion.canonical(name)
        return _smooth(p, self.sigma) if self.sigma > 0 else p.copy()


def mapped_joints(motion: Motion) -> list[int]:
    """Indices of the joints the skeleton mapping names (each once, in file order)."""
    assert motion.mapping is not None
    names = set(motion.mapping.joints.values())
    return [j for j, n in enumerate(motion.joint_names) if n in names]


def ankle_floor(motion: Tracks) -> float:
    """The source ankles' mean floor level (m): the height the scaled legs are measured from. A measure."""
    c = motion.canonical
    return 0.5 * (floor_level(c("left_ankle")[:, 2]) + floor_level(c("right_ankle")[:, 2]))


def trunk_frames(motion: Tracks, trunk_up: str = "neck") -> dict[str, Array]:
    """Pelvis and torso orientation frames (T, 4) from keypoint geometry (robot axes: x fwd, y left, z up)."""
    c = motion.canonical
    hip_c = 0.5 * (c("left_hip") + c("right_hip"))
    if trunk_up not in ("neck", "spine"):
        raise RetargetError(f"trunk_up must be 'neck' or 'spine', not {trunk_up!r}")
    trunk = (c("neck") if trunk_up == "neck" else c("spine")) - hip_c
    return {
        "pelvis": frame_from_y_z(c("left_hip") - c("right_hip"), trunk),
        "torso": frame_from_y_z(
            c("left_shoulder") - c("right_shoulder"), c("neck") - (hip_c if trunk_up == "neck" else c("spine"))
        ),
    }


def foot_yaw(ankle_w: Array, toe_w: Array) -> Array:
    """(T,) heading of a foot's ankle->toe direction (T, 3 tracks), unwrapped over the take; where the toe points
    steeply down (heading ill-defined) it is interpolated from the frames around. A measure."""
    d = toe_w - ankle_w
    horiz = np.linalg.norm(d[:, :2], axis=-1)
    yaw = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    ok = horiz > 0.5 * np.linalg.norm(d, axis=-1)
    if ok.any() and not ok.all():
        idx = np.arange(d.shape[0])
        yaw = np.interp(idx, idx[ok], yaw[ok])
    return yaw


def foot_pitch(ankle_w: Array, toe_w: Array) -> Array:
    """(T,) pitch of a foot's ankle->toe direction, rad (positive toe down). Frame-local."""
    d = toe_w - ankle_w
    return np.arctan2(-d[:, 2], np.linalg.norm(d[:, :2], axis=-1))


def foot_frame_at(yaw: Array, pitch: Array, pitch_zero: float, toe_down_gain: float) -> Array:
    """(T, 4) a foot frame from its yaw and pitch (T,): pitch relative to ``pitch_zero`` (the take's median),
    toe-down pitch scaled by ``toe_down_gain``. Frame-local."""
    pitch = pitch - pitch_zero
    pitch = np.where(pitch > 0, toe_down_gain * pitch, pitch)
    qy = quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), yaw)
    qp = quat_from_axis_angle(np.array([0.0, 1.0, 0.0]), pitch)
    return quat_mul(qy, qp)


def neutral_correction(frames: dict[str, Array], frame: int) -> dict[str, Array]:
    """Per frame kind, the (4,) rotation that takes frame ``frame`` (a neutral stance) to upright
    in its own heading: right-multiplying a target by it makes that stance give an upright H1."""

    out = {}
    for k, q in frames.items():
        q0 = q[frame]
        heading = yaw_quat(np.asarray(yaw_of(q0)))
        out[k] = quat_mul(quat_conj(q0), heading)
    return out


def corrected(frames: dict[str, Array], neutral: dict[str, Array] | None) -> dict[str, Array]:
    """``frames`` right-multiplied by their :func:`neutral_correction` (where it has one)."""
    if neutral is None:
        return frames
    return {k: quat_mul(q, np.broadcast_to(neutral[k], q.shape)) if k in neutral else q for k, q in frames.items()}


def rerooted_arms(
    motion: Motion, hip_t: Array, torso_q: Array, arm_ratio: float, scaled_w: dict[str, Array], root_blend: float = 0.0
) -> dict[str, Array]:
    """Shoulder, elbow and wrist targets (T, 3) of both arms: the H1's shoulders on the human trunk frame,
    the human's shoulder-to-elbow and shoulder-to-wrist vectors scaled by ``arm_ratio`` (H1 arm length over
    :func:`motionkit.source.measure.human_arm_length`), hung from a root ``root_blend`` of the way from the H1's
    shoulder to the scaled human's (``scaled_w``: :func:`keypoints`' shoulders, scaled from the hip centre)."""

    geo = arm_geometry()
    c = motion.canonical
    out: dict[str, Array] = {}
    for side in ("left", "right"):
        sh = hip_t + quat_rotate(torso_q, np.broadcast_to(geo.shoulder_from_hip_center_b[side], hip_t.shape))
        out[f"{side}_shoulder"] = sh
        root = sh + root_blend * (scaled_w[f"{side}_shoulder"] - sh) if root_blend else sh
        for j in ("elbow", "wrist"):
            out[f"{side}_{j}"] = root + arm_ratio * (c(f"{side}_{j}") - c(f"{side}_shoulder"))
    return out


def leg_keypoint(p: Array, leg_scale: float, floor_z: float) -> Array:
    """(T, 3) a leg point scaled from the floor by ``leg_scale``, lifted by the sole depth so the robot's soles
    meet the floor."""
    return leg_scale * (p - np.array([0.0, 0.0, floor_z])) + np.array([0.0, 0.0, FOOT_SOLE_DEPTH])


def keypoints(motion: Motion, scale: float, leg_scale: float, floor_z: float) -> dict[str, Array]:
    """Scaled robot keypoints (T, 3): legs scaled from the floor ``floor_z`` (:func:`ankle_floor`) by ``leg_scale``,
    the body from the hip centre by ``scale``."""
    c = motion.canonical
    hip_c = 0.5 * (c("left_hip") + c("right_hip"))
    hip_t = leg_keypoint(hip_c, leg_scale, floor_z)
    kp: dict[str, Array] = {"hip_center": hip_t, "pelvis": hip_t + scale * (c("pelvis") - hip_c)}
    for n in ("left_knee", "right_knee", "left_ankle", "right_ankle"):
        kp[n] = leg_keypoint(c(n), leg_scale, floor_z)
    for n in ("left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist", "head"):
        kp[n] = hip_t + scale * (c(n) - hip_c)
    return kp


def human_foot_heights(motion: Motion, leg_scale: float) -> Array:
    """(T, 2) lowest human foot point above its stance level (:func:`~motionkit.retarget.contacts.lowest_foot_height`),
    scaled by ``leg_scale``; left, right. A measure."""
    c = motion.canonical
    return np.stack([lowest_foot_height(c(f"{s}_ankle")[:, 2], c(f"{s}_toe")[:, 2]) * leg_scale for s in ("left", "right")], -1)
