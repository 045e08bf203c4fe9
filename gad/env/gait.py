"""The phase clock of the teacher's gait terms (humanoid-gym's reference, as the paper uses it).

The clock runs at a fixed cycle (``rewards.cycle_time``) or, with ``rewards.step_rate`` = (a, b), at a + b |vx|
steps per second for the commanded forward speed vx, as human cadence rises with speed (:class:`GaitClock`);
``RunConfig.clock_iterations`` moves that rate over training from ``rewards.step_rate_from`` to its target.

Left foot in stance while sin(2 pi phase) >= 0, right while < 0, both in the double-support band
|sin| < 0.1 and whenever the command asks to stand still. The reference joint pose swings the
swinging leg's hip pitch, knee and ankle (amplitude a, 2a, a) so the foot stays parallel to the pelvis.

humanoid-gym's reference steps in place, and its reward for matching it then pays a robot to walk
slowly: a policy trained with it walked 0.35 m/s at a 1 m/s command. So the reference also strides
with the command: each hip pitch sweeps front -> back over its stance and back -> front over its swing
by +-theta, theta = stride_gain * vx (capped at stride_max), the ankle compensating so the foot stays
level. At vx = 0 it is humanoid-gym's reference.

The legs' actual sweep, (left - right hip pitch) / 2 over its running amplitude, is the signal that joints
swinging with the gait follow (:func:`swing_signal`; the arm swing of :mod:`gad.distill.posture`). It is read from
the robot's own legs, not from the clock: a trained teacher's legs lag the clock by 80-120 degrees and lose
step with it at speed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from motionkit.robot.h1 import joint_ids, joint_span

Array = NDArray[np.float64]

_LEFT = joint_span("left_hip_pitch", "left_knee", "left_ankle")
_RIGHT = joint_span("right_hip_pitch", "right_knee", "right_ankle")
_HIP_PITCH = joint_ids("left_hip_pitch", "right_hip_pitch")

DOUBLE_SUPPORT = 0.1
"""|sin(2 pi phase)| below this is double support."""


@dataclass
class GaitClock:
    """Each env's gait-clock phase, advanced at a fixed cycle or at one set by its commanded forward speed."""

    cycle_time: float
    """Cycle (s) of a fixed clock."""
    step_rate: tuple[float, float]
    """(a, b): a + b |vx| steps per second (a cycle of 2 / (a + b |vx|) s); (0, 0) = the fixed ``cycle_time``."""
    phase: Array
    """(N,) phase in [0, 1), 0 at each env's reset."""

    @property
    def fixed(self) -> bool:
        """True for a clock of the fixed ``cycle_time`` (``step_rate`` unset)."""
        return self.step_rate[0] <= 0.0 and self.step_rate[1] <= 0.0

    def cycles(self, vx: Array) -> Array:
        """(N,) the cycle (s) at commanded forward speeds ``vx`` (N,) m/s."""
        if self.fixed:
            return np.full(len(vx), self.cycle_time)
        a, b = self.step_rate
        return 2.0 / (a + b * np.abs(vx))

    def record(self) -> dict:
        """``{cycle_time, step_rate}``: what a checkpoint keeps of the clock its policy acts on."""
        return {"cycle_time": self.cycle_time, "step_rate": list(self.step_rate)}

    def advance(self, dt: float, vx: Array, steps: NDArray[np.int64]) -> None:
        """Advance every clock by one step of ``dt`` seconds at the cycle of its command ``vx``; ``steps`` (N,) the
        steps since each env's reset, this one included. A fixed clock reads its phase from them (t / cycle, mod 1:
        no rounding builds up over an episode); one whose rate follows the command adds dt / cycle."""
        if self.fixed:
            self.phase = np.asarray((steps * dt / self.cycle_time) % 1.0, dtype=np.float64)
        else:
            self.phase = (self.phase + dt / self.cycles(vx)) % 1.0


def rate_between(start: tuple[float, float], end: tuple[float, float], progress: float) -> tuple[float, float]:
    """The clock rate (a, b) ``progress`` (clipped to 0..1) of the way from ``start`` to ``end``, linearly."""
    f = min(max(progress, 0.0), 1.0)
    return start[0] + f * (end[0] - start[0]), start[1] + f * (end[1] - start[1])


def stance_and_reference(
    phase: Array,
    standing: NDArray[np.bool_],
    q_default: Array,
    amplitude: float,
    vx: Array | None = None,
    stride_gain: float = 0.0,
    stride_max: float = 0.5,
    stride_scale: Array | float = 1.0,
) -> tuple[Array, Array]:
    """Stance mask (N, 2) (1 = stance, left first) and reference joint positions (N, 19).

    ``vx`` (N,) the commanded forward speeds (m/s) that set the stride (``stride_gain`` rad per m/s, times
    ``stride_scale``, each clock's cycle over the one ``stride_gain`` is stated at)."""
    ang = 2 * np.pi * phase
    s = np.sin(ang)
    still = (np.abs(s) < DOUBLE_SUPPORT) | standing
    stance = np.empty((len(phase), 2))
    stance[:, 0] = (s >= 0) | still
    stance[:, 1] = (s < 0) | still
    swing = np.where(still, 0.0, s)[:, None]  # < 0 while the left leg swings, > 0 while the right one does
    shape = amplitude * np.array([1.0, -2.0, 1.0])
    left, right = np.minimum(swing, 0.0) * shape, np.maximum(swing, 0.0) * -shape
    if vx is not None and stride_gain > 0:
        theta = np.clip(stride_gain * stride_scale * np.asarray(vx, dtype=np.float64), -stride_max, stride_max)
        sweep = np.where(standing, 0.0, theta * np.cos(ang))[:, None]  # left hip: front at phase 0
        stride = sweep * np.array([-1.0, 0.0, 1.0])  # hip pitch (negative = forward), knee, ankle (keeps the foot level)
        left += stride
        right -= stride
    ref = np.empty((len(phase), len(q_default)))
    ref[:] = q_default
    ref[:, _LEFT] += left
    ref[:, _RIGHT] += right
    return stance, ref


SWEEP_RMS_INIT = 0.1
"""Initial RMS (rad) of an env's leg sweep after a reset: about the walking teacher's."""
SWEEP_RMS_FLOOR = 0.035
"""The sweep RMS (rad) is floored here, so that legs held still give a small swing signal, not noise."""
SWEEP_TAU_S = 1.0
"""Time constant (s) of the running sweep RMS (about one and a half gait cycles)."""


def leg_sweep(q: Array) -> Array:
    """(...,) the legs' fore-aft sweep (left hip pitch - right hip pitch) / 2 of joint positions (..., 19), rad.

    Negative when the left leg is in front."""
    return 0.5 * (q[..., _HIP_PITCH[0]] - q[..., _HIP_PITCH[1]])


def swing_signal(sweep: Array, sweep_rms: Array) -> Array:
    """(N,) the sweep over its running amplitude (sqrt(2) RMS), about -1..1: what a joint that swings with
    the legs follows as ``amplitude * swing_signal`` (clipped to +-1.5)."""
    return np.clip(sweep / (np.sqrt(2.0) * np.maximum(sweep_rms, SWEEP_RMS_FLOOR)), -1.5, 1.5)


def update_sweep_rms(sweep_rms: Array, sweep: Array, dt: float) -> Array:
    """The running RMS of the sweep after one step of ``dt`` seconds (exponential, ``SWEEP_TAU_S``)."""
    alpha = min(1.0, dt / SWEEP_TAU_S)
    return np.sqrt((1.0 - alpha) * sweep_rms**2 + alpha * sweep**2)
