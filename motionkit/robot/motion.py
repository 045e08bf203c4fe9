"""The robot motion record every stage after retargeting uses."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from motionkit.errors import MotionFormatError
from motionkit.robot.h1 import H1_JOINTS

Array = NDArray[np.float64]


@dataclass(frozen=True)
class RobotMotion:
    """H1 motion: floating base plus 19 joints, SI units, Z-up, wxyz.

    ``contacts`` are per-frame stance labels (left, right); ``valid`` marks frames the
    retarget considers good (False where IK could not track); ``meta`` holds the
    config and source hash that made it.
    """

    fps: float
    root_pos_w: Array  # (T, 3) m
    root_quat_w: Array  # (T, 4) wxyz
    joint_pos: Array  # (T, 19) rad, MJCF order
    joint_names: tuple[str, ...] = H1_JOINTS
    contacts: NDArray[np.bool_] | None = None  # (T, 2)
    valid: NDArray[np.bool_] | None = None  # (T,)
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        t = self.root_pos_w.shape[0]
        if self.root_pos_w.shape != (t, 3) or self.root_quat_w.shape != (t, 4):
            raise MotionFormatError(
                f"root arrays must be (T, 3) and (T, 4), got {self.root_pos_w.shape}, {self.root_quat_w.shape}"
            )
        if self.joint_pos.shape != (t, len(self.joint_names)):
            raise MotionFormatError(f"joint_pos must be (T, {len(self.joint_names)}), got {self.joint_pos.shape}")
        for name, a in (("root_pos_w", self.root_pos_w), ("root_quat_w", self.root_quat_w), ("joint_pos", self.joint_pos)):
            if not np.isfinite(a).all():
                raise MotionFormatError(f"{name} contains NaN or inf")
        if not self.fps > 0:
            raise MotionFormatError(f"fps must be positive, got {self.fps}")

    @property
    def num_frames(self) -> int:
        return int(self.root_pos_w.shape[0])

    @property
    def duration(self) -> float:
        return self.num_frames / self.fps

    def qpos(self) -> Array:
        """(T, 26) MuJoCo qpos: position, wxyz quaternion, joints."""
        return np.concatenate([self.root_pos_w, self.root_quat_w, self.joint_pos], axis=1)

    def slice(self, start: int, end: int) -> RobotMotion:
        """Frames [start, end) as a new motion."""
        c = None if self.contacts is None else self.contacts[start:end]
        v = None if self.valid is None else self.valid[start:end]
        return RobotMotion(
            self.fps,
            self.root_pos_w[start:end],
            self.root_quat_w[start:end],
            self.joint_pos[start:end],
            self.joint_names,
            c,
            v,
            dict(self.meta),
        )

    @staticmethod
    def from_qpos(qpos: Array, fps: float, **kw) -> RobotMotion:
        return RobotMotion(fps, qpos[:, :3].copy(), qpos[:, 3:7].copy(), qpos[:, 7:].copy(), **kw)
