"""The paper's teacher reward terms (Table teacher_reward), one named function each.

Each function maps a batch :class:`StepData` to an (N,) array of the *unweighted*
term; the env multiplies by the weight and the policy dt and logs every term.
Where the paper's formula is ambiguous the docstring says how it is read here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gad.env.config import RewardConfig

Array = NDArray[np.float64]

# joint indices in H1 MJCF order
LEG = slice(0, 10)
HIP_YAW_ROLL = [0, 1, 5, 6]
ANKLES = [4, 9]
TORSO = 10
UPPER_CONSTRAINED = [12, 13, 16, 17, 10]  # shoulder roll/yaw of both arms, torso


@dataclass
class StepData:
    """Everything the reward terms read, batched over N envs."""

    command: Array  # (N, 3) vx, vy (heading frame), wz
    lin_vel_b: Array  # (N, 3) base linear velocity in the base frame
    ang_vel_b: Array  # (N, 3)
    lin_vel_h: Array  # (N, 3) base linear velocity in the heading frame
    ang_vel_w: Array  # (N, 3)
    projected_gravity: Array  # (N, 3)
    roll_pitch: Array  # (N, 2)
    base_height: Array  # (N,) pelvis z
    feet_z: Array  # (N, 2) sole heights
    feet_vel_xy: Array  # (N, 2, 2)
    feet_y_h: Array  # (N, 2) lateral position of each ankle relative to the pelvis, heading frame
    contact: NDArray[np.bool_]  # (N, 2)
    contact_force: Array  # (N, 2)
    first_contact: NDArray[np.bool_]  # (N, 2)
    air_time: Array  # (N, 2) air time ending at this step's first contact (s)
    stance_mask: Array  # (N, 2) phase clock stance (1) or swing (0)
    q: Array  # (N, 19) joint positions
    qd: Array  # (N, 19)
    qdd: Array  # (N, 19)
    q_default: Array  # (19,)
    q_ref: Array  # (N, 19) phase-based reference
    q_limits: Array  # (19, 2)
    tau: Array  # (N, 19)
    tau_last: Array  # (N, 19)
    tau_last2: Array  # (N, 19)
    action: Array  # (N, 19)
    action_last: Array
    action_last2: Array
    fell: NDArray[np.bool_]  # (N,)


def _standing(d: StepData, c: RewardConfig) -> Array:
    return (np.linalg.norm(d.command, axis=1) < c.stand_still_threshold).astype(float)


def termination(d: StepData, c: RewardConfig) -> Array:
    """1 on a reset that is not a timeout (a fall)."""
    return d.fell.astype(float)


def tracking_lin_vel(d: StepData, c: RewardConfig) -> Array:
    """exp(-||v*_xy - v_xy||^2 / sigma), heading frame (the paper's r_task; norm read as squared)."""
    e = d.command[:, :2] - d.lin_vel_h[:, :2]
    return np.exp(-np.sum(e * e, axis=1) / c.tracking_sigma)


def tracking_ang_vel(d: StepData, c: RewardConfig) -> Array:
    """exp(-(w*_z - w_z)^2 / sigma)."""
    e = d.command[:, 2] - d.ang_vel_w[:, 2]
    return np.exp(-(e * e) / c.tracking_sigma)


def lin_vel_z(d: StepData, c: RewardConfig) -> Array:
    return d.lin_vel_b[:, 2] ** 2


def ang_vel_xy(d: StepData, c: RewardConfig) -> Array:
    return np.sum(d.ang_vel_b[:, :2] ** 2, axis=1)


def orientation(d: StepData, c: RewardConfig) -> Array:
    return np.sum(d.projected_gravity[:, :2] ** 2, axis=1)


def base_height(d: StepData, c: RewardConfig) -> Array:
    """exp(-100 |h - h_target|), h = pelvis z minus the mean sole height."""
    h = d.base_height - d.feet_z.mean(axis=1)
    return np.exp(-100.0 * np.abs(h - c.base_height_target))


def action_rate(d: StepData, c: RewardConfig) -> Array:
    return np.sum((d.action - d.action_last) ** 2, axis=1)


def energy_square(d: StepData, c: RewardConfig) -> Array:
    """sum over the 10 leg joints of (tau qd)^2, divided by 1 + ||command_xy||."""
    p = d.tau[:, LEG] * d.qd[:, LEG]
    return np.sum(p * p, axis=1) / (1.0 + np.linalg.norm(d.command[:, :2], axis=1))


def stand_still(d: StepData, c: RewardConfig) -> Array:
    return np.sum(np.abs(d.q - d.q_default), axis=1) * _standing(d, c)


def feet_clearance(d: StepData, c: RewardConfig) -> Array:
    """Swing feet (phase clock) within 1 cm of the clearance target."""
    near = np.abs(d.feet_z - c.feet_height_target) < 0.01
    return np.sum(near * (1.0 - d.stance_mask), axis=1)


def feet_contact_number(d: StepData, c: RewardConfig) -> Array:
    match = d.contact == (d.stance_mask > 0.5)
    return np.mean(np.where(match, 1.0, -1.0), axis=1)


def default_joint_pos(d: StepData, c: RewardConfig) -> Array:
    """Hip yaw/roll near default: exp(-100 * sum|dq|) - 0.01 ||q - q_default|| (humanoid-gym's reading)."""
    dev = np.sum(np.abs(d.q[:, HIP_YAW_ROLL] - d.q_default[HIP_YAW_ROLL]), axis=1)
    return np.exp(-100.0 * dev) - 0.01 * np.linalg.norm(d.q - d.q_default, axis=1)


def action_smoothness(d: StepData, c: RewardConfig) -> Array:
    return np.sum((d.action - 2 * d.action_last + d.action_last2) ** 2, axis=1)


def feet_slip(d: StepData, c: RewardConfig) -> Array:
    """sum over feet in contact of 1 - exp(-||v_foot_xy||)."""
    v = np.linalg.norm(d.feet_vel_xy, axis=2)
    return np.sum(d.contact * (1.0 - np.exp(-v)), axis=1)


def ref_joint_pos(d: StepData, c: RewardConfig) -> Array:
    diff = np.linalg.norm(d.q - d.q_ref, axis=1)
    return np.exp(-2.0 * diff) - 0.5 * np.minimum(diff, 0.5)


def pelvis_ankle_y(d: StepData, c: RewardConfig) -> Array:
    """Lateral ankle offset from the nominal hip width (0.2 m), when no lateral command."""
    nominal = np.array([0.2, -0.2])
    dev = np.sum(np.abs(d.feet_y_h - nominal), axis=1)
    return dev * (np.abs(d.command[:, 1]) < 0.1)


def upper_joint_constraints(d: StepData, c: RewardConfig) -> Array:
    return np.sum(np.abs(d.q[:, UPPER_CONSTRAINED] - d.q_default[UPPER_CONSTRAINED]), axis=1)


def joint_torque(d: StepData, c: RewardConfig) -> Array:
    return np.sum(d.tau**2, axis=1)


def joint_acc(d: StepData, c: RewardConfig) -> Array:
    return np.sum(d.qdd**2, axis=1)


def feet_contact_forces(d: StepData, c: RewardConfig) -> Array:
    return np.sum(np.maximum(d.contact_force - c.max_contact_force, 0.0), axis=1)


def torque_stand_still(d: StepData, c: RewardConfig) -> Array:
    r = (d.tau - d.tau_last) ** 2 + (d.tau + d.tau_last2 - 2 * d.tau_last) ** 2
    return np.sum(r, axis=1) * _standing(d, c)


def body_pitch(d: StepData, c: RewardConfig) -> Array:
    return np.abs(d.roll_pitch[:, 1] - 0.01)


def body_roll(d: StepData, c: RewardConfig) -> Array:
    return np.abs(d.roll_pitch[:, 0])


def track_vel_hard(d: StepData, c: RewardConfig) -> Array:
    ev = np.linalg.norm(d.command[:, :2] - d.lin_vel_h[:, :2], axis=1)
    ew = np.abs(d.command[:, 2] - d.ang_vel_w[:, 2])
    return 0.5 * (np.exp(-10 * ev) + np.exp(-10 * ew)) - 0.2 * (ev + ew)


def ankle_air_time(d: StepData, c: RewardConfig) -> Array:
    """sum (t_air - 0.2) at each first contact, not when standing still."""
    return np.sum((d.air_time - 0.2) * d.first_contact, axis=1) * (1.0 - _standing(d, c))


def ankle_limits(d: StepData, c: RewardConfig) -> Array:
    """Excess of the ankles beyond 90% of their range (rad)."""
    lo, hi = d.q_limits[ANKLES, 0], d.q_limits[ANKLES, 1]
    mid, half = 0.5 * (lo + hi), 0.45 * (hi - lo)
    q = d.q[:, ANKLES]
    return np.sum(np.maximum(mid - half - q, 0) + np.maximum(q - mid - half, 0), axis=1)


TERMS: dict[str, Callable[[StepData, RewardConfig], Array]] = {
    f.__name__: f
    for f in (
        termination,
        tracking_lin_vel,
        tracking_ang_vel,
        lin_vel_z,
        ang_vel_xy,
        orientation,
        base_height,
        action_rate,
        energy_square,
        stand_still,
        feet_clearance,
        feet_contact_number,
        default_joint_pos,
        action_smoothness,
        feet_slip,
        ref_joint_pos,
        pelvis_ankle_y,
        upper_joint_constraints,
        joint_torque,
        joint_acc,
        feet_contact_forces,
        torque_stand_still,
        body_pitch,
        body_roll,
        track_vel_hard,
        ankle_air_time,
        ankle_limits,
    )
}


def active_weights(cfg: RewardConfig, stage: int, stage2_scale: float = 1.0) -> dict[str, float]:
    """Weights in force at a curriculum stage (stage 2 adds its terms, scaled by ``stage2_scale``, to stage 1's)."""
    w = dict(cfg.stage1)
    if stage >= 2:
        w.update({k: v * stage2_scale for k, v in cfg.stage2.items()})
    unknown = set(w) - set(TERMS)
    if unknown:
        raise KeyError(f"unknown reward terms {sorted(unknown)}; known: {sorted(TERMS)}")
    return {k: v for k, v in w.items() if v != 0.0}


def compute_rewards(
    d: StepData, cfg: RewardConfig, stage: int, dt: float, stage2_scale: float = 1.0
) -> tuple[Array, dict[str, Array]]:
    """Total reward (N,) = sum_i w_i f_i dt, and every weighted term by name."""
    terms = {name: w * TERMS[name](d, cfg) * dt for name, w in active_weights(cfg, stage, stage2_scale).items()}
    rest = [v for k, v in terms.items() if k != "termination"]
    total = np.sum(rest, axis=0) if rest else np.zeros(d.q.shape[0])
    if cfg.only_positive_rewards:
        total = np.maximum(total, 0.0)
    if "termination" in terms:
        total = total + terms["termination"]
    return total, terms
