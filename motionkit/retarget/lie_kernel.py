"""Compiled small-matrix and Lie-group helpers of the IK kernel (:mod:`motionkit.retarget.ik_kernel`).

Each writes into arrays it is given: numba's ``@`` calls BLAS and each temporary array is an allocation, both of
which cost more than the arithmetic at 3x3. The Lie-group formulas are those of
:mod:`motionkit.retarget.ik_terms` (mink's, with its thresholds), one transform at a time.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from motionkit.compiled import njit
from motionkit.retarget.ik_terms import EPS

Array = NDArray[np.float64]


@njit(cache=True, nogil=True)
def mm(a: Array, b: Array, out: Array) -> None:  # pragma: no cover - compiled
    """out = a @ b (out must not be a or b; ``a`` may be a transposed view)."""
    for i in range(a.shape[0]):
        for j in range(b.shape[1]):
            acc = 0.0
            for k in range(a.shape[1]):
                acc += a[i, k] * b[k, j]
            out[i, j] = acc


@njit(cache=True, nogil=True)
def mv(a: Array, v: Array, out: Array) -> None:  # pragma: no cover - compiled
    """out = a @ v (``a`` may be a transposed view)."""
    for i in range(a.shape[0]):
        acc = 0.0
        for k in range(a.shape[1]):
            acc += a[i, k] * v[k]
        out[i] = acc


@njit(cache=True, nogil=True)
def skew(x: float, y: float, z: float, out: Array) -> None:  # pragma: no cover - compiled
    out[0, 0], out[0, 1], out[0, 2] = 0.0, -z, y
    out[1, 0], out[1, 1], out[1, 2] = z, 0.0, -x
    out[2, 0], out[2, 1], out[2, 2] = -y, x, 0.0


@njit(cache=True, nogil=True)
def quat_matrix(q: Array, out: Array) -> None:  # pragma: no cover - compiled
    """Rotation matrix of a wxyz quaternion (normalised first)."""
    n = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    w, x, y, z = q[0] / n, q[1] / n, q[2] / n, q[3] / n
    out[0, 0], out[0, 1], out[0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    out[1, 0], out[1, 1], out[1, 2] = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    out[2, 0], out[2, 1], out[2, 2] = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)


@njit(cache=True, nogil=True)
def hinge_matrix(a: Array, angle: float, out: Array) -> None:  # pragma: no cover - compiled
    """Rotation about the unit axis ``a`` (Rodrigues: I + sin K + (1 - cos) K^2)."""
    s, c = np.sin(angle), np.cos(angle)
    t = 1.0 - c
    x, y, z = a[0], a[1], a[2]
    out[0, 0], out[0, 1], out[0, 2] = 1.0 - t * (y * y + z * z), -s * z + t * x * y, s * y + t * x * z
    out[1, 0], out[1, 1], out[1, 2] = s * z + t * x * y, 1.0 - t * (x * x + z * z), -s * x + t * y * z
    out[2, 0], out[2, 1], out[2, 2] = -s * y + t * x * z, s * x + t * y * z, 1.0 - t * (x * x + y * y)


@njit(cache=True, nogil=True)
def rotvec(r: Array, out: Array) -> None:  # pragma: no cover - compiled
    """The rotation vector (angle in [0, pi]) of a rotation matrix, through its unit quaternion (Shepperd's method)."""
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    if tr > 0.0:
        s = 2.0 * np.sqrt(1.0 + tr)
        w, x, y, z = 0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * np.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        w, x, y, z = (r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * np.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        w, x, y, z = (r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s
    else:
        s = 2.0 * np.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        w, x, y, z = (r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    n = np.sqrt(x * x + y * y + z * z)
    f = 2.0 * np.arctan2(n, w) / n if n > 1e-12 else 2.0
    out[0], out[1], out[2] = x * f, y * f, z * f


@njit(cache=True, nogil=True)
def se3_log(r: Array, p: Array, out: Array, m: Array) -> None:  # pragma: no cover - compiled
    """out (6,): the tangent (translation, rotation) of the transform (r, p), :func:`~motionkit.retarget.ik_terms.se3_log`;
    ``m`` (2, 3, 3) scratch."""
    rotvec(r, out[3:])
    t2 = out[3] * out[3] + out[4] * out[4] + out[5] * out[5]
    if t2 < EPS:
        coef = 1.0 / 12.0
    else:
        half = 0.5 * np.sqrt(t2)
        coef = (1.0 - half * np.cos(half) / np.sin(half)) / t2
    skew(out[3], out[4], out[5], m[0])
    mm(m[0], m[0], m[1])
    for i in range(3):  # V^-1 = I - S / 2 + coef S^2
        for j in range(3):
            m[1, i, j] = (1.0 if i == j else 0.0) - 0.5 * m[0, i, j] + coef * m[1, i, j]
    mv(m[1], p, out[:3])


@njit(cache=True, nogil=True)
def se3_ljacinv(c: Array, out: Array, m: Array) -> None:  # pragma: no cover - compiled
    """out (6, 6): the inverse left Jacobian of SE(3) at a tangent, :func:`~motionkit.retarget.ik_terms.se3_ljacinv`;
    ``m`` (10, 3, 3) scratch."""
    out[:] = 0.0
    t2 = c[3] * c[3] + c[4] * c[4] + c[5] * c[5]
    if t2 < EPS:
        for i in range(6):
            out[i, i] = 1.0
        return
    th = np.sqrt(t2)
    sin, cos = np.sin(th), np.cos(th)
    w, ww, ji, v, vw, wvw, vww, q, t = m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8]
    skew(c[3], c[4], c[5], w)
    mm(w, w, ww)
    beta = (1.0 - th * sin / (2.0 * (1.0 - cos))) / t2
    t4 = t2 * t2
    b = (th - sin) / (t2 * th)
    cc = (1.0 - 0.5 * t2 - cos) / t4
    d = (2.0 * th - 3.0 * sin + th * cos) / (2.0 * t4 * th)
    skew(c[0], c[1], c[2], v)
    mm(v, w, vw)
    mm(vw.T, w, wvw)  # (vw)^T = wv, so wv @ w
    mm(vw, w, vww)
    mm(wvw, w, q)  # wvw @ w, then w @ wvw into t
    mm(w, wvw, t)
    for i in range(3):
        for j in range(3):
            ji[i, j] = (1.0 if i == j else 0.0) - 0.5 * w[i, j] + beta * ww[i, j]
            wv = vw[j, i]
            q[i, j] = (
                0.5 * v[i, j]
                + b * (wv + vw[i, j] + wvw[i, j])
                - cc * (vww[i, j] - vww[j, i] - 3.0 * wvw[i, j])
                + d * (q[i, j] + t[i, j])
            )
    mm(ji, q, t)
    mm(t, ji, m[9])
    for i in range(3):
        for j in range(3):
            out[i, j] = ji[i, j]
            out[3 + i, 3 + j] = ji[i, j]
            out[i, 3 + j] = -m[9, i, j]
