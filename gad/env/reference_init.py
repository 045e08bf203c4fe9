"""Reference state initialisation (RSI): episodes that start from mocap frames.

A share of the episodes a student env resets starts in a random frame of the commanded style's clips
(joint positions and velocities, root height, roll, pitch, root velocity; the heading random), so the
policy visits the states where a dataset discriminator pays (DeepMimic, AMP). Frames are AMP states
(:data:`motionkit.data.features.AMP_LAYOUT`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from motionkit.data.features import AMP_DIM, layout_slices
from motionkit.robot.h1 import NUM_JOINTS
from motionkit.rotations import euler_to_matrix, quat_from_matrix, quat_rotate

if TYPE_CHECKING:  # gad.distill.styles builds on the env's command ranges: a type only here
    from gad.distill.styles import StyleTable

Array = NDArray[np.float64]

_F = layout_slices()


def state_from_amp(frames: Array, yaw: Array, nq: int, nv: int) -> tuple[Array, Array]:
    """MuJoCo (qpos (k, nq), qvel (k, nv)) of the H1 in (k, 47) AMP states, turned to heading ``yaw`` (k,).

    The free joint takes the frame's root height, roll and pitch (ZYX) and its root-frame velocities
    (linear rotated into the world, angular kept in the body frame as MuJoCo stores it)."""
    frames = np.asarray(frames, dtype=np.float64)
    if frames.ndim != 2 or frames.shape[1] != AMP_DIM:
        raise ValueError(f"expected (k, {AMP_DIM}) AMP states, got {frames.shape}")
    k = len(frames)
    rp = frames[:, _F["roll_pitch"]]
    quat = quat_from_matrix(euler_to_matrix("ZYX", np.stack([np.asarray(yaw, dtype=np.float64), rp[:, 1], rp[:, 0]], -1)))
    qpos, qvel = np.zeros((k, nq)), np.zeros((k, nv))
    qpos[:, 2] = frames[:, _F["root_height"]][:, 0]
    qpos[:, 3:7] = quat
    qpos[:, 7 : 7 + NUM_JOINTS] = frames[:, _F["joint_pos"]]
    qvel[:, 0:3] = quat_rotate(quat, frames[:, _F["root_lin_vel_b"]])
    qvel[:, 3:6] = frames[:, _F["root_ang_vel_b"]]
    qvel[:, 6 : 6 + NUM_JOINTS] = frames[:, _F["joint_vel"]]
    return qpos, qvel


@dataclass(frozen=True)
class ReferenceStates:
    """Mocap frames per style and the share of resets that start from them."""

    table: StyleTable
    frames: tuple[Array, ...]  # per style of table.names, (M_s, 47)
    fraction: float = 0.3
    """Share of resets that start from a frame of the command's style."""

    def draw(self, rng: np.random.Generator, commands: Array) -> tuple[NDArray[np.bool_], Array]:
        """(use (k,), frames (use.sum(), 47)): which of k resets start from mocap, and their frames."""
        use = rng.random(len(commands)) < self.fraction
        style = self.table.index_of(np.asarray(commands, dtype=np.float64)[use])
        out = np.zeros((int(use.sum()), AMP_DIM))
        for r, s in enumerate(style):
            f = self.frames[s]
            out[r] = f[rng.integers(0, len(f))]
        return use, out
