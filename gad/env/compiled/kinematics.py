"""The base and foot kinematics of :func:`gad.env.kinematics.state_kinematics` (foot sensors), compiled.

Per env: the base rotation from its quaternion (:func:`motionkit.rotations.matrix_from_quat`), the
velocities in the base, heading and world frames, gravity in the base frame, roll and pitch
(:func:`motionkit.rotations.roll_pitch_of`), each foot's lowest collision point from its sensed pose
(:meth:`motionkit.robot.feet.FootGeometry.heights_from_up`) and each sole's lateral offset in the heading frame.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from gad.env.compiled import njit
from gad.env.model import SensorLayout
from gad.env.records import Kinematics
from motionkit.robot.feet import FootGeometry

Array = NDArray[np.float64]


@njit(cache=True, nogil=True)
def _feet(i, c, s, qpos, sens, layout_starts, points_b, radius, feet_z, feet_y_h):
    pos0, quat0, sole0 = layout_starts[0], layout_starts[1], layout_starts[2]
    for f in range(2):
        q = quat0 + 4 * f
        w, x, y, z = sens[i, q], sens[i, q + 1], sens[i, q + 2], sens[i, q + 3]
        up0, up1, up2 = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
        low = np.inf
        for k in range(points_b.shape[1]):
            low = min(low, up0 * points_b[f, k, 0] + up1 * points_b[f, k, 1] + up2 * points_b[f, k, 2] - radius[f, k])
        feet_z[i, f] = sens[i, pos0 + 3 * f + 2] + low
        rel_x, rel_y = sens[i, sole0 + 3 * f] - qpos[i, 0], sens[i, sole0 + 3 * f + 1] - qpos[i, 1]
        feet_y_h[i, f] = c * rel_y - s * rel_x


@njit(cache=True, nogil=True)
def _batch(qpos, qvel, sens, layout_starts, points_b, radius, lin_b, lin_h, ang_w, grav, rp, feet_z, feet_y_h):
    for i in range(qpos.shape[0]):
        w, x, y, z = qpos[i, 3], qpos[i, 4], qpos[i, 5], qpos[i, 6]
        r00, r01, r02 = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
        r10, r11, r12 = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
        r20, r21, r22 = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
        vx, vy, vz = qvel[i, 0], qvel[i, 1], qvel[i, 2]
        wx, wy, wz = qvel[i, 3], qvel[i, 4], qvel[i, 5]
        lin_b[i, 0] = r00 * vx + r10 * vy + r20 * vz
        lin_b[i, 1] = r01 * vx + r11 * vy + r21 * vz
        lin_b[i, 2] = r02 * vx + r12 * vy + r22 * vz
        ang_w[i, 0] = r00 * wx + r01 * wy + r02 * wz
        ang_w[i, 1] = r10 * wx + r11 * wy + r12 * wz
        ang_w[i, 2] = r20 * wx + r21 * wy + r22 * wz
        grav[i, 0], grav[i, 1], grav[i, 2] = -r20, -r21, -r22
        rp[i, 0] = math.atan2(2 * (w * x + y * z), r22)
        rp[i, 1] = math.asin(min(max(2 * (w * y - z * x), -1.0), 1.0))
        r = math.hypot(r00, r10)  # the body x axis on the ground: the heading
        c, s = (1.0, 0.0) if r < 1e-12 else (r00 / r, r10 / r)
        lin_h[i, 0], lin_h[i, 1], lin_h[i, 2] = c * vx + s * vy, c * vy - s * vx, vz
        _feet(i, c, s, qpos, sens, layout_starts, points_b, radius, feet_z, feet_y_h)


def sensor_kinematics(qpos: Array, qvel: Array, sens: Array, layout: SensorLayout, feet: FootGeometry) -> Kinematics:
    """:func:`gad.env.kinematics.state_kinematics` of N states with foot sensors, in one compiled pass."""
    n = qpos.shape[0]
    z = lambda *s: np.empty((n, *s))
    lin_b, lin_h, ang_w, grav, rp, feet_z, feet_y_h = z(3), z(3), z(3), z(3), z(2), z(2), z(2)
    starts = np.array([layout.foot_pos_w.start, layout.foot_quat_w.start, layout.sole_pos_w.start])
    _batch(qpos, qvel, sens, starts, feet.points_b, feet.radius, lin_b, lin_h, ang_w, grav, rp, feet_z, feet_y_h)
    return Kinematics(
        quat_w=qpos[:, 3:7],
        lin_vel_w=qvel[:, 0:3],
        lin_vel_b=lin_b,
        lin_vel_h=lin_h,
        ang_vel_b=qvel[:, 3:6],
        ang_vel_w=ang_w,
        gravity_b=grav,
        roll_pitch=rp,
        feet_z=feet_z,
        sole_vel_w=sens[:, layout.sole_vel_w].reshape(n, 2, 3),
        feet_y_h=feet_y_h,
        contact_force=sens[:, layout.touch],
        tau=sens[:, layout.torque],
    )
