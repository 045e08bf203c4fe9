"""Env kinematics: the frame changes of :func:`gad.env.kinematics.state_kinematics` are the quaternion
rotations they stand for, on states of a rollout; the numpy path and the compiled one alike."""

from __future__ import annotations

import numpy as np
import pytest

from gad.env import EnvConfig, H1Env
from gad.env.compiled import HAVE_NUMBA
from gad.env.kinematics import state_kinematics
from motionkit.rotations import matrix_from_quat, quat_rotate, quat_rotate_inv, roll_pitch_of, yaw_of, yaw_quat


@pytest.mark.parametrize("compiled", [False, pytest.param(True, marks=pytest.mark.skipif(not HAVE_NUMBA, reason="no numba"))])
def test_base_and_foot_quantities_match_the_quaternion_definitions(compiled):
    env = H1Env(EnvConfig(num_envs=6, seed=3))
    rng = np.random.default_rng(0)
    for _ in range(15):
        env._simulate(rng.uniform(-1, 1, (6, 19)))
    env.state[:, 4:8] = rng.normal(size=(6, 4))  # any orientation, not only the near-upright ones of a rollout
    env.state[:, 4:8] /= np.linalg.norm(env.state[:, 4:8], axis=1, keepdims=True)
    env.state[0, 4:8] = [0.5, 0.5, -0.5, 0.5]  # the body x axis straight up: no heading, read as yaw 0
    qpos, qvel, sens, lay = env.qpos, env.qvel, env.sens, env.layout
    k = state_kinematics(qpos, qvel, sens, lay, env.feet, compiled=compiled)
    quat, hq = qpos[:, 3:7], yaw_quat(yaw_of(qpos[:, 3:7]))
    np.testing.assert_allclose(k.lin_vel_b, quat_rotate_inv(quat, qvel[:, :3]), atol=1e-12)
    np.testing.assert_allclose(k.lin_vel_h, quat_rotate_inv(hq, qvel[:, :3]), atol=1e-12)
    np.testing.assert_allclose(k.ang_vel_w, quat_rotate(quat, qvel[:, 3:6]), atol=1e-12)
    np.testing.assert_allclose(k.gravity_b, quat_rotate_inv(quat, np.tile([0.0, 0.0, -1.0], (6, 1))), atol=1e-12)
    np.testing.assert_allclose(k.roll_pitch, roll_pitch_of(quat), atol=1e-12)
    sole = sens[:, lay.sole_pos_w].reshape(6, 2, 3) - qpos[:, None, :3]
    np.testing.assert_allclose(k.feet_y_h, quat_rotate_inv(np.repeat(hq[:, None], 2, 1), sole)[:, :, 1], atol=1e-12)
    foot_rot = matrix_from_quat(sens[:, lay.foot_quat_w].reshape(6, 2, 4))
    np.testing.assert_allclose(k.feet_z, env.feet.heights_of_feet(sens[:, lay.foot_pos_w].reshape(6, 2, 3), foot_rot), atol=1e-12)
    # heights_of_feet itself: the lowest capsule point of each foot, by brute force over its end points
    pts_w = sens[:, lay.foot_pos_w].reshape(6, 2, 1, 3) + np.einsum("nfij,fpj->nfpi", foot_rot, env.feet.points_b)
    np.testing.assert_allclose(k.feet_z, (pts_w[..., 2] - env.feet.radius).min(-1), atol=1e-12)
