"""Base and foot kinematics of simulator states: the quantities rewards and observations read.

Base quantities come from the state (free joint). Foot quantities (lowest collision point, sole
velocity, lateral sole offset) come from the model's foot sensors (:class:`gad.env.model.SensorLayout`,
computed in the forward pass of the last physics step) or, for a backend that does not fill them,
from FK of the state.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from gad.env.compiled import compiled_path
from gad.env.compiled.kinematics import sensor_kinematics
from gad.env.model import SensorLayout
from gad.env.records import Kinematics
from motionkit.robot.feet import FootGeometry
from motionkit.robot.kinematics import KinematicTree, body_velocities, forward_kinematics, site_positions, site_velocities
from motionkit.rotations import heading_cos_sin, matrix_from_quat, roll_pitch_of, world_z_in_body

Array = NDArray[np.float64]


def state_kinematics(
    qpos: Array,
    qvel: Array,
    sens: Array,
    layout: SensorLayout,
    feet: FootGeometry,
    fk: tuple[KinematicTree, list[int]] | None = None,
    compiled: bool = False,
) -> Kinematics:
    """Kinematics of N states: ``qpos`` (N, nq), ``qvel`` (N, nv), ``sens`` (N, nsensordata).

    ``fk`` = (tree, sole site ids) takes the foot quantities from FK of the state instead of the sensors.
    ``compiled``: the sensor path by :func:`gad.env.compiled.kinematics.sensor_kinematics` (the same values)."""
    if fk is None and compiled_path(compiled):
        return sensor_kinematics(qpos, qvel, sens, layout, feet)
    n = qpos.shape[0]
    quat = qpos[:, 3:7]
    lin_w, ang_b = qvel[:, 0:3], qvel[:, 3:6]
    rot = matrix_from_quat(quat)  # (N, 3, 3) base to world, built once for the three rotations below
    if fk is None:
        foot_up_b = world_z_in_body(sens[:, layout.foot_quat_w].reshape(n, 2, 4))
        feet_z = feet.heights_from_up(sens[:, layout.foot_pos_w].reshape(n, 2, 3)[..., 2], foot_up_b)
        sole, sole_vel = sens[:, layout.sole_pos_w].reshape(n, 2, 3), sens[:, layout.sole_vel_w].reshape(n, 2, 3)
    else:
        tree, soles = fk
        poses = forward_kinematics(tree, qpos, list(feet.bodies))
        feet_z = feet.sole_heights(poses.pos_w, poses.rot_w)
        sole = site_positions(tree, poses, soles)
        sole_vel = site_velocities(tree, poses, body_velocities(tree, poses, qvel), soles)
    cos_h, sin_h = heading_cos_sin(quat)
    rel_w = sole - qpos[:, None, :3]
    return Kinematics(
        quat_w=quat,
        lin_vel_w=lin_w,
        lin_vel_b=np.einsum("nji,nj->ni", rot, lin_w),  # R^T v
        lin_vel_h=np.stack(
            [cos_h * lin_w[:, 0] + sin_h * lin_w[:, 1], cos_h * lin_w[:, 1] - sin_h * lin_w[:, 0], lin_w[:, 2]], -1
        ),
        ang_vel_b=ang_b,
        ang_vel_w=np.einsum("nij,nj->ni", rot, ang_b),  # R w
        gravity_b=-rot[:, 2, :],  # R^T (0, 0, -1)
        roll_pitch=roll_pitch_of(quat),
        feet_z=feet_z,
        sole_vel_w=sole_vel,
        feet_y_h=cos_h[:, None] * rel_w[:, :, 1] - sin_h[:, None] * rel_w[:, :, 0],
        contact_force=sens[:, layout.touch],
        tau=sens[:, layout.torque],
    )


def merge_rows(k: Kinematics, ids: NDArray[np.int64], fresh: Kinematics) -> Kinematics:
    """``k`` with the rows of envs ``ids`` replaced by ``fresh`` (their kinematics after their reset)."""
    rows = {}
    for f in dataclasses.fields(Kinematics):
        a = getattr(k, f.name).copy()
        a[ids] = getattr(fresh, f.name)
        rows[f.name] = a
    return Kinematics(**rows)
