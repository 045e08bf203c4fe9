"""Forward kinematics of BVH-style skeletons, vectorised over frames (structure-of-arrays kernels).

Quaternions are wxyz. The kernels work on (4, J, T) / (3, J, T) arrays so every joint is one
vectorised operation over all frames.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from motionkit.rotations import quat_from_matrix
from motionkit.source.bvh import POSITION_CHANNELS, ROTATION_CHANNELS, UP_AXES, BvhData

Array = NDArray[np.float64]


def _qmul(a: Array, b: Array) -> Array:
    """Hamilton product over the first axis: (4, ...) x (4, ...) -> (4, ...)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def _qrot(q: Array, v: Array) -> Array:
    """Rotate (3, ...) vectors by (4, ...) quaternions."""
    w, x, y, z = q
    vx, vy, vz = v
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return np.stack([vx + w * tx + (y * tz - z * ty), vy + w * ty + (z * tx - x * tz), vz + w * tz + (x * ty - y * tx)])


def skeleton_transforms(parents: NDArray[np.int64], local_quat: Array, local_pos: Array) -> tuple[Array, Array]:
    """World transforms of a kinematic tree, vectorised over frames.

    parents (J,) in topological order (parents first), -1 for roots;
    local_quat (T, J, 4) wxyz rotations of each joint in its parent frame;
    local_pos (T, J, 3) or (J, 3) translation of each joint in its parent frame.
    Returns positions (T, J, 3) and world quaternions (T, J, 4) wxyz.
    """
    t, j = local_quat.shape[:2]
    lp = np.broadcast_to(local_pos, (t, j, 3))
    pos, quat = _fk_soa(parents, np.ascontiguousarray(local_quat.transpose(2, 1, 0)), np.ascontiguousarray(lp.transpose(2, 1, 0)))
    return pos.transpose(2, 1, 0), quat.transpose(2, 1, 0)


def _fk_soa(parents: NDArray[np.int64], lq: Array, lp: Array) -> tuple[Array, Array]:
    """FK on structure-of-arrays layout: lq (4, J, T), lp (3, J, T) -> (3, J, T), (4, J, T)."""
    pos = np.empty_like(lp)
    quat = np.empty_like(lq)
    for k, p in enumerate(parents):
        if p < 0:
            pos[:, k] = lp[:, k]
            quat[:, k] = lq[:, k]
        else:
            quat[:, k] = _qmul(quat[:, p], lq[:, k])
            pos[:, k] = pos[:, p] + _qrot(quat[:, p], lp[:, k])
    return pos, quat


_AXIS_ROW = {"X": 1, "Y": 2, "Z": 3}


def euler_quats_soa(order: str, ang: Array) -> Array:
    """Intrinsic Euler (BVH order) to quaternions: ang (3, n, T) radians -> (4, n, T).

    q = q_a q_b q_c for the three axis rotations; the first product has only four
    non-zero terms, so it is written out (a third of the work of two general products).
    """
    half = 0.5 * ang
    c, s = np.cos(half), np.sin(half)
    i, j, k = (_AXIS_ROW[a] for a in order)
    if len({i, j, k}) != 3:  # repeated axes (e.g. ZXZ): general products
        out = None
        for n, row in enumerate((i, j, k)):
            q = np.zeros((4,) + ang.shape[1:])
            q[0], q[row] = c[n], s[n]
            out = q if out is None else _qmul(out, q)
        assert out is not None
        return out
    # (c0 + s0 e_i)(c1 + s1 e_j) = c0c1 + s0c1 e_i + c0s1 e_j + s0s1 e_i e_j, with e_i e_j = sign * e_m
    m = 6 - i - j
    sign = 1.0 if (i, j) in ((1, 2), (2, 3), (3, 1)) else -1.0
    ab = np.empty((4,) + ang.shape[1:])
    ab[0] = c[0] * c[1]
    ab[i] = s[0] * c[1]
    ab[j] = c[0] * s[1]
    ab[m] = sign * s[0] * s[1]
    third = np.zeros((4,) + ang.shape[1:])
    third[0], third[k] = c[2], s[2]
    return _qmul(ab, third)


FK_FRAMES = 2048
"""Frames posed at a time by :func:`pose_bvh`: its memory beyond its output stays flat in the take's length."""


def pose_bvh(data: BvhData, unit_scale: float, up_axis: str = "y") -> tuple[Array, Array]:
    """World positions (T, J, 3) and wxyz orientations (T, J, 4) of every joint of raw BVH content, in
    metres (``unit_scale`` per file unit) and Z-up (from ``up_axis``); :data:`FK_FRAMES` frames at a time."""
    t, nj = data.num_frames, len(data.joints)
    pos_w, quat_w = np.empty((t, nj, 3)), np.empty((t, nj, 4))
    for a in range(0, t, FK_FRAMES):
        pos_w[a : a + FK_FRAMES], quat_w[a : a + FK_FRAMES] = _pose_frames(data, a, min(t, a + FK_FRAMES), unit_scale, up_axis)
    return pos_w, quat_w


def _pose_frames(data: BvhData, start: int, end: int, unit_scale: float, up_axis: str) -> tuple[Array, Array]:
    """:func:`pose_bvh` of frames [start, end): (n, J, 3) and (n, J, 4)."""
    joints = data.joints
    t, nj = end - start, len(joints)
    parents = np.array([j.parent for j in joints], dtype=np.int64)
    offsets = np.array([j.offset for j in joints], dtype=np.float64) * unit_scale
    vals = np.ascontiguousarray(data.values[start:end].T)  # (C, n)
    lq = np.zeros((4, nj, t))
    lq[0] = 1.0
    lp = np.repeat(offsets.T[:, :, None], t, axis=2)  # (3, J, n)
    col = 0
    by_order: dict[str, tuple[list[int], list[int]]] = {}
    for k, jt in enumerate(joints):
        rot_cols = [col + n for n, c in enumerate(jt.channels) if c in ROTATION_CHANNELS]
        if rot_cols:
            order = "".join(ROTATION_CHANNELS[jt.channels[c - col]] for c in rot_cols)
            ks, cs = by_order.setdefault(order, ([], []))
            ks.append(k)
            cs.extend(rot_cols)
        for n, c in enumerate(jt.channels):
            if c in POSITION_CHANNELS:
                lp[POSITION_CHANNELS[c], k] = vals[col + n] * unit_scale
        col += len(jt.channels)
    for order, (ks, cs) in by_order.items():
        ang = np.deg2rad(vals[cs]).reshape(len(ks), 3, t).transpose(1, 0, 2)
        lq[:, ks] = euler_quats_soa(order, ang)
    pos, quat = _fk_soa(parents, lq, lp)
    conv = UP_AXES[up_axis]
    pos_w = np.einsum("ab,bjt->tja", conv, pos)
    quat_w = _qmul(quat_from_matrix(conv).reshape(4, 1, 1), quat)
    quat_w = quat_w * np.where(quat_w[0] < 0, -1.0, 1.0)
    return pos_w, np.ascontiguousarray(quat_w.transpose(2, 1, 0))
