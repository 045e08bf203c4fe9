"""Rotation helpers: the matrix-free shortcuts agree with the definitions they stand for."""

from __future__ import annotations

import numpy as np

from motionkit.rotations import heading_cos_sin, matrix_from_quat, quat_rotate_inv, world_z_in_body, yaw_of


def _unit_quats(n: int, seed: int = 0) -> np.ndarray:
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_world_z_in_body_is_the_matrix_row_and_the_inverse_rotation_of_z():
    q = _unit_quats(64)
    up = world_z_in_body(q)
    np.testing.assert_allclose(up, matrix_from_quat(q)[:, 2, :], atol=1e-12)
    np.testing.assert_allclose(up, quat_rotate_inv(q, np.tile([0.0, 0.0, 1.0], (64, 1))), atol=1e-12)


def test_heading_cos_sin_is_the_cosine_and_sine_of_the_yaw():
    q = _unit_quats(64, seed=1)
    c, s = heading_cos_sin(q)
    np.testing.assert_allclose(c, np.cos(yaw_of(q)), atol=1e-12)
    np.testing.assert_allclose(s, np.sin(yaw_of(q)), atol=1e-12)
    # body x axis vertical (pitch -90 deg): no heading, read as yaw 0 like yaw_of
    c, s = heading_cos_sin(np.array([np.cos(np.pi / 4), 0.0, -np.sin(np.pi / 4), 0.0]))
    assert (float(c), float(s)) == (1.0, 0.0)
