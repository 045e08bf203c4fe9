"""Base and foot kinematics of simulator states: the quantities rewards and observations read.

Base quantities come from the state (free joint). Foot quantities (lowest collision point, sole
velocity, lateral sole offset) come from the model's foot sensors (:class:`gad.env.model.SensorLayout`,
computed in the forward pass of the last physics step) or, for a backend that does not fill them,
from FK of the state.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gad.env.model import SensorLayout
from gad.env.records import Kinematics
from motionkit.robot.h1 import FootGeometry
from motionkit.robot.kinematics import KinematicTree, body_velocities, forward_kinematics, site_positions, site_velocities
from motionkit.rotations import matrix_from_quat, quat_rotate, quat_rotate_inv, roll_pitch_of, yaw_of, yaw_quat

Array = NDArray[np.float64]


def state_kinematics(
    qpos: Array,
    qvel: Array,
    sens: Array,
    layout: SensorLayout,
    feet: FootGeometry,
    fk: tuple[KinematicTree, list[int]] | None = None,
) -> Kinematics:
    """Kinematics of N states: ``qpos`` (N, nq), ``qvel`` (N, nv), ``sens`` (N, nsensordata).

    ``fk`` = (tree, sole site ids) takes the foot quantities from FK of the state instead of the sensors."""
    n = qpos.shape[0]
    quat = qpos[:, 3:7]
    lin_w, ang_b = qvel[:, 0:3], qvel[:, 3:6]
    hq = yaw_quat(yaw_of(quat))
    if fk is None:
        foot_rot = matrix_from_quat(sens[:, layout.foot_quat_w].reshape(n, 2, 4))
        feet_z = feet.heights_of_feet(sens[:, layout.foot_pos_w].reshape(n, 2, 3), foot_rot)
        sole, sole_vel = sens[:, layout.sole_pos_w].reshape(n, 2, 3), sens[:, layout.sole_vel_w].reshape(n, 2, 3)
    else:
        tree, soles = fk
        poses = forward_kinematics(tree, qpos, list(feet.bodies))
        feet_z = feet.sole_heights(poses.pos_w, poses.rot_w)
        sole = site_positions(tree, poses, soles)
        sole_vel = site_velocities(tree, poses, body_velocities(tree, poses, qvel), soles)
    rel_h = quat_rotate_inv(np.repeat(hq[:, None], 2, 1), sole - qpos[:, None, :3])
    return Kinematics(
        quat_w=quat,
        lin_vel_w=lin_w,
        lin_vel_b=quat_rotate_inv(quat, lin_w),
        lin_vel_h=quat_rotate_inv(hq, lin_w),
        ang_vel_b=ang_b,
        ang_vel_w=quat_rotate(quat, ang_b),
        gravity_b=quat_rotate_inv(quat, np.broadcast_to([0.0, 0.0, -1.0], (n, 3))),
        roll_pitch=roll_pitch_of(quat),
        feet_z=feet_z,
        sole_vel_w=sole_vel,
        feet_y_h=rel_h[:, :, 1],
        contact_force=sens[:, layout.touch],
        tau=sens[:, layout.torque],
    )
