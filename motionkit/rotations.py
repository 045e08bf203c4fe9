"""Quaternion and rotation helpers over arrays.

Every quaternion in motionkit is **wxyz** (scalar first), unit norm, as float64.
All functions broadcast over leading dimensions: a ``(..., 4)`` array in, a
``(..., 4)`` or ``(..., 3, 3)`` array out.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

_AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}


def axis_rotation_matrices(axis: str, angles: Array) -> Array:
    """Rotation matrices about one principal axis. angles (...,) -> (..., 3, 3)."""
    c, s = np.cos(angles), np.sin(angles)
    out = np.zeros(angles.shape + (3, 3))
    i = _AXIS_INDEX[axis]
    j, k = (i + 1) % 3, (i + 2) % 3
    out[..., i, i] = 1.0
    out[..., j, j] = c
    out[..., k, k] = c
    out[..., j, k] = -s
    out[..., k, j] = s
    return out


def euler_to_matrix(order: str, angles: Array) -> Array:
    """Intrinsic Euler angles (radians) to matrices, BVH convention.

    ``order`` is the channel order, e.g. ``"ZYX"``: R = Rz(a0) @ Ry(a1) @ Rx(a2),
    the same as scipy's upper-case (intrinsic) ``from_euler(order, angles)``.
    angles (..., 3) -> (..., 3, 3).
    """
    m = axis_rotation_matrices(order[0], angles[..., 0])
    for n in (1, 2):
        m = m @ axis_rotation_matrices(order[n], angles[..., n])
    return m


def quat_from_matrix(m: Array) -> Array:
    """Rotation matrices (..., 3, 3) to unit quaternions (..., 4) wxyz, w >= 0."""
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    tr = m00 + m11 + m22
    # Four candidate magnitudes (Shepperd); pick the largest per element for stability.
    cand = np.stack([1.0 + tr, 1.0 + m00 - m11 - m22, 1.0 - m00 + m11 - m22, 1.0 - m00 - m11 + m22], -1)
    best = np.argmax(cand, axis=-1)
    q = np.empty(m.shape[:-2] + (4,))
    r = np.sqrt(np.maximum(np.take_along_axis(cand, best[..., None], -1)[..., 0], 1e-300))
    h = 0.5 / r
    m01, m02, m10, m12, m20, m21 = m[..., 0, 1], m[..., 0, 2], m[..., 1, 0], m[..., 1, 2], m[..., 2, 0], m[..., 2, 1]
    c0 = np.stack([0.5 * r, (m21 - m12) * h, (m02 - m20) * h, (m10 - m01) * h], -1)
    c1 = np.stack([(m21 - m12) * h, 0.5 * r, (m01 + m10) * h, (m02 + m20) * h], -1)
    c2 = np.stack([(m02 - m20) * h, (m01 + m10) * h, 0.5 * r, (m12 + m21) * h], -1)
    c3 = np.stack([(m10 - m01) * h, (m02 + m20) * h, (m12 + m21) * h, 0.5 * r], -1)
    q = np.where((best == 0)[..., None], c0, np.where((best == 1)[..., None], c1, np.where((best == 2)[..., None], c2, c3)))
    q = q * np.where(q[..., :1] < 0, -1.0, 1.0)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def matrix_from_quat(q: Array) -> Array:
    """Unit quaternions (..., 4) wxyz to rotation matrices (..., 3, 3)."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty(q.shape[:-1] + (3, 3))
    out[..., 0, 0] = 1 - 2 * (y * y + z * z)
    out[..., 0, 1] = 2 * (x * y - w * z)
    out[..., 0, 2] = 2 * (x * z + w * y)
    out[..., 1, 0] = 2 * (x * y + w * z)
    out[..., 1, 1] = 1 - 2 * (x * x + z * z)
    out[..., 1, 2] = 2 * (y * z - w * x)
    out[..., 2, :] = world_z_in_body(q)
    return out


def wxyz_to_xyzw(q: Array) -> Array:
    """Scalar-first to scalar-last (for writers of xyzw formats: Unitree CSV, GMR, Rerun, scipy)."""
    return q[..., [1, 2, 3, 0]]


def xyzw_to_wxyz(q: Array) -> Array:
    """Scalar-last to scalar-first (for readers of xyzw formats)."""
    return q[..., [3, 0, 1, 2]]


def quat_mul(a: Array, b: Array) -> Array:
    """Hamilton product a * b (wxyz)."""
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        -1,
    )


def quat_conj(q: Array) -> Array:
    """Conjugate (inverse for unit quaternions)."""
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_rotate(q: Array, v: Array) -> Array:
    """Rotate vectors v (..., 3) by unit quaternions q (..., 4)."""
    w = q[..., :1]
    u = q[..., 1:]
    t = 2.0 * cross(u, v)
    return v + w * t + cross(u, t)


def cross(a: Array, b: Array) -> Array:
    """Cross product over the last axis (faster than np.cross for small batches)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(np.shape(a), np.shape(b)), dtype=np.result_type(a, b))
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def world_z_in_body(q: Array) -> Array:
    """The world z axis in the body frame of unit quaternions q (..., 4): the third row of the rotation
    matrix, (..., 3); without building the matrix."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty(q.shape[:-1] + (3,))
    out[..., 0] = 2 * (x * z - w * y)
    out[..., 1] = 2 * (y * z + w * x)
    out[..., 2] = 1 - 2 * (x * x + y * y)
    return out


def quat_rotate_inv(q: Array, v: Array) -> Array:
    """Rotate vectors by the inverse of q: express world vectors in the q frame."""
    return quat_rotate(quat_conj(q), v)


def quat_from_axis_angle(axis: Array, angle: Array) -> Array:
    """Axis (..., 3), unit; angle (...,) radians -> (..., 4)."""
    half = 0.5 * np.asarray(angle)[..., None]
    return np.concatenate([np.cos(half), np.sin(half) * axis], -1)


def quat_to_rotvec(q: Array) -> Array:
    """Unit quaternion -> rotation vector (..., 3), angle in [0, pi]."""
    q = q * np.where(q[..., :1] < 0, -1.0, 1.0)
    s = np.linalg.norm(q[..., 1:], axis=-1)
    angle = 2.0 * np.arctan2(s, q[..., 0])
    scale = np.where(s > 1e-12, angle / np.maximum(s, 1e-12), 2.0)
    return q[..., 1:] * scale[..., None]


def _body_x_on_ground(q: Array) -> tuple[Array, Array]:
    """World x and y of the body x axis (the first column of the rotation matrix)."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return 1 - 2 * (y * y + z * z), 2 * (w * z + x * y)


def yaw_of(q: Array) -> Array:
    """Heading angle (rotation about world Z) of the body x axis. (...,4) -> (...,)."""
    fx, fy = _body_x_on_ground(q)
    return np.arctan2(fy, fx)


def heading_cos_sin(q: Array) -> tuple[Array, Array]:
    """cos and sin of :func:`yaw_of` (...,) without the angle: the heading frame's rotation."""
    fx, fy = _body_x_on_ground(q)
    r = np.hypot(fx, fy)
    up = r < 1e-12  # x axis vertical: yaw_of reads 0
    r = np.where(up, 1.0, r)
    return np.where(up, 1.0, fx / r), np.where(up, 0.0, fy / r)


def roll_pitch_of(q: Array) -> Array:
    """Roll and pitch (ZYX Euler) of wxyz quaternions. (..., 4) -> (..., 2)."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    return np.stack([roll, pitch], -1)


def yaw_quat(yaw: Array) -> Array:
    """Quaternions of pure rotations about Z. (...,) -> (..., 4)."""
    half = 0.5 * np.asarray(yaw)
    z = np.zeros_like(half)
    return np.stack([np.cos(half), z, z, np.sin(half)], -1)


def make_continuous(q: Array, axis: int = 0) -> Array:
    """Flip signs along ``axis`` so consecutive quaternions have positive dot product."""
    q = np.moveaxis(q.copy(), axis, 0)
    dots = np.sum(q[1:] * q[:-1], axis=-1)
    flips = np.cumprod(np.where(dots < 0, -1.0, 1.0), axis=0)
    q[1:] *= flips[..., None]
    return np.moveaxis(q, 0, axis)


def slerp(q0: Array, q1: Array, t: Array) -> Array:
    """Spherical interpolation between unit quaternions, t (...,) in [0, 1]."""
    t = np.asarray(t, dtype=float)[..., None]
    dot = np.sum(q0 * q1, -1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin_t = np.sin(theta)
    small = sin_t < 1e-8
    w0 = np.where(small, 1.0 - t, np.sin((1.0 - t) * theta) / np.where(small, 1.0, sin_t))
    w1 = np.where(small, t, np.sin(t * theta) / np.where(small, 1.0, sin_t))
    out = w0 * q0 + w1 * q1
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def angular_velocity_w(q: Array, dt: float) -> Array:
    """World-frame angular velocity from a quaternion sequence (T, ..., 4) -> (T, ..., 3).

    Central differences inside, one-sided at the ends.
    """
    q = make_continuous(q, 0)
    if q.shape[0] < 2:
        return np.zeros(q.shape[:-1] + (3,))
    rel = quat_mul(q[1:], quat_conj(q[:-1]))  # world-frame delta
    w_half = quat_to_rotvec(rel) / dt  # (T-1, ..., 3) at midpoints
    out = np.empty(q.shape[:-1] + (3,))
    out[0] = w_half[0]
    out[-1] = w_half[-1]
    out[1:-1] = 0.5 * (w_half[1:] + w_half[:-1])
    return out


def frame_from_y_z(y_hint: Array, z_axis: Array) -> Array:
    """Frame whose y axis is ``y_hint`` orthogonalised against ``z_axis``: (..., 4)."""
    z = z_axis / np.linalg.norm(z_axis, axis=-1, keepdims=True)
    y = y_hint - np.sum(y_hint * z, -1, keepdims=True) * z
    y = y / np.maximum(np.linalg.norm(y, axis=-1, keepdims=True), 1e-12)
    x = np.cross(y, z)
    return quat_from_matrix(np.stack([x, y, z], -1))


def heading_from_hips(left: Array, right: Array) -> Array:
    """(T, 4) yaw-only quaternions whose +y is the horizontal right->left hip direction (``left``, ``right``: (T, 3))."""
    d = left - right
    return yaw_quat(np.arctan2(d[:, 1], d[:, 0]) - np.pi / 2)
