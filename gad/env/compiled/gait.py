"""The stance mask and reference pose of :func:`gad.env.gait.stance_and_reference`, compiled."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from gad.env.compiled import njit
from gad.env.gait import _LEFT, _RIGHT, DOUBLE_SUPPORT

Array = NDArray[np.float64]


@njit(cache=True, nogil=True)
def _batch(phase, standing, q_default, amplitude, vx, stride_gain, stride_max, stride_scale, left0, right0, stance, ref):
    for i in range(phase.shape[0]):
        ang = 2 * np.pi * phase[i]
        s = math.sin(ang)
        still = abs(s) < DOUBLE_SUPPORT or standing[i]
        stance[i, 0] = 1.0 if (s >= 0 or still) else 0.0
        stance[i, 1] = 1.0 if (s < 0 or still) else 0.0
        swing = 0.0 if still else s
        sweep = 0.0
        if stride_gain > 0:
            theta = min(max(stride_gain * stride_scale[i] * vx[i], -stride_max), stride_max)
            sweep = 0.0 if standing[i] else theta * math.cos(ang)
        ref[i, :] = q_default
        for k, (shape, stride) in enumerate(((1.0, -1.0), (-2.0, 0.0), (1.0, 1.0))):  # hip pitch, knee, ankle
            ref[i, left0 + k] += min(swing, 0.0) * (amplitude * shape) + sweep * stride
            ref[i, right0 + k] += max(swing, 0.0) * -(amplitude * shape) - sweep * stride


def stance_and_reference(
    phase: Array, standing: NDArray[np.bool_], q_default: Array, amplitude: float, vx: Array | None = None,
    stride_gain: float = 0.0, stride_max: float = 0.5, stride_scale: Array | float = 1.0,
) -> tuple[Array, Array]:  # fmt: skip
    """:func:`gad.env.gait.stance_and_reference`, in one compiled pass."""
    n = len(phase)
    gain = stride_gain if vx is not None else 0.0
    vx_ = np.zeros(n) if vx is None else np.asarray(vx, dtype=np.float64)
    scale = stride_scale if isinstance(stride_scale, np.ndarray) else np.full(n, float(stride_scale))
    stance, ref = np.empty((n, 2)), np.empty((n, len(q_default)))
    _batch(phase, standing, q_default, amplitude, vx_, gain, stride_max, scale, _LEFT.start, _RIGHT.start, stance, ref)
    return stance, ref
