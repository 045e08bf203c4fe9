"""Physical perturbations and aids of training, as pure functions of the batched state.

- :func:`push_kicks`: random horizontal velocity kicks of the base (domain randomisation);
- :func:`assist_controls`: the fading balance aid (:class:`gad.env.config.AssistConfig`), roll/pitch
  torques and an optional upward force on the pelvis that the policy never observes.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gad.env.config import AssistConfig, DomainRandomization
from motionkit.rotations import roll_pitch_of

Array = NDArray[np.float64]


def push_kicks(rng: np.random.Generator, push: Array, dt: float, dr: DomainRandomization) -> tuple[Array, Array]:
    """(push state (N, 2) for the privileged observation, base velocity kick (N, 2) to add) of one step:
    each env is hit with probability dt / push_interval_s; unhit envs' push state decays by 0.9."""
    kick = np.zeros_like(push)
    if dr.push_interval_s <= 0:
        return push, kick
    hit = rng.random(len(push)) < dt / dr.push_interval_s
    push = np.where(hit[:, None], 0.0, push * 0.9)
    if hit.any():
        kick[hit] = rng.uniform(-dr.push_max_vel, dr.push_max_vel, (int(hit.sum()), 2))
        push[hit] = kick[hit]
    return push, kick


def assist_controls(c: AssistConfig, qpos: Array, qvel: Array, nominal_height: float) -> Array:
    """(N, 3) roll torque, pitch torque and upward force of the balance aid at full strength."""
    rp = roll_pitch_of(qpos[:, 3:7])
    w = qvel[:, 3:5]  # body-frame roll and pitch rates
    drop = nominal_height - qpos[:, 2]
    lift = np.maximum(c.lift_kp * drop - c.lift_kd * qvel[:, 2], 0.0) if c.lift_kp > 0 else np.zeros(len(qpos))
    torque = np.clip(-(c.kp * rp + c.kd * w), -c.max_torque, c.max_torque)
    return np.concatenate([torque, lift[:, None]], 1)
