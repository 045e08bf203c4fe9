"""The paper's teacher reward terms (Table teacher_reward), one named function each.

Each function maps a batch :class:`StepData` to an (N,) array of the *unweighted*
term; :func:`compute_rewards` multiplies by the weight and the policy dt, and
:func:`combine` sums them in the configured form. Where the paper's formula is
ambiguous the docstring says how it is read here. The tracking kernel
(:func:`track_exp`), the velocity errors and the leg energy are defined here once
and used by the students and the evaluation too.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from gad.env.config import REWARD_FORMS, RewardConfig
from gad.errors import TrainingError
from motionkit.robot.h1 import ANKLE_JOINTS, HIP_YAW_ROLL_JOINTS, LEG_JOINTS, joint_ids, joint_span

Array = NDArray[np.float64]

LEG = joint_span(*LEG_JOINTS)
HIP_YAW_ROLL_L = joint_span(*HIP_YAW_ROLL_JOINTS[:2])
HIP_YAW_ROLL_R = joint_span(*HIP_YAW_ROLL_JOINTS[2:])
ANKLES = list(joint_ids(*ANKLE_JOINTS))
UPPER_CONSTRAINED = list(
    joint_ids("left_shoulder_roll", "left_shoulder_yaw", "right_shoulder_roll", "right_shoulder_yaw", "torso")
)
"""Paper indices [12:14], [16:18] and 10: shoulder roll/yaw of both arms and the torso."""
ANKLE_Y_NOMINAL = np.array([0.2, -0.2])
"""Lateral position (m) of the left and right ankle relative to the pelvis that ``pelvis_ankle_y`` holds them to."""


def track_exp(err_sq: Array, sigma: float) -> Array:
    """The tracking kernel r_task = exp(-|e|^2 / sigma) (paper, Preliminaries)."""
    return np.exp(-err_sq / sigma)


def _norm(x: Array, axis: int) -> Array:
    """Euclidean norm over ``axis``: np.linalg.norm's value, without its per-call overhead."""
    return np.sqrt(np.add.reduce(x * x, axis=axis))


def velocity_errors(command: Array, lin_vel_h: Array, ang_vel_w: Array) -> tuple[Array, Array]:
    """Squared tracking errors (N,) of the planar velocity (heading frame) and of the yaw rate."""
    ev = command[:, :2] - lin_vel_h[:, :2]
    ew = command[:, 2] - ang_vel_w[:, 2]
    return np.sum(ev * ev, axis=1), ew * ew


def leg_energy(tau: Array, qd: Array, command: Array) -> Array:
    """The paper's Energy Square: sum over the 10 leg joints of (tau qd)^2 / (1 + ||command_xy||)."""
    p = tau[:, LEG] * qd[:, LEG]
    return np.sum(p * p, axis=1) / (1.0 + _norm(command[:, :2], 1))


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

    @cached_property
    def command_norm(self) -> Array:
        """(N,) ||command|| over (vx, vy, wz), read by every term that asks whether the command is to stand."""
        return _norm(self.command, 1)

    @cached_property
    def velocity_errors(self) -> tuple[Array, Array]:
        """:func:`velocity_errors` of this step, computed once for the terms that read it."""
        return velocity_errors(self.command, self.lin_vel_h, self.ang_vel_w)


def _standing(d: StepData, c: RewardConfig) -> Array:
    return (d.command_norm < c.stand_still_threshold).astype(float)


def termination(d: StepData, c: RewardConfig) -> Array:
    """1 on a reset that is not a timeout (a fall)."""
    return d.fell.astype(float)


def tracking_lin_vel(d: StepData, c: RewardConfig) -> Array:
    """exp(-||v*_xy - v_xy||^2 / sigma), heading frame (the paper's r_task; norm read as squared)."""
    return track_exp(d.velocity_errors[0], c.tracking_sigma)


def tracking_ang_vel(d: StepData, c: RewardConfig) -> Array:
    """exp(-(w*_z - w_z)^2 / sigma)."""
    return track_exp(d.velocity_errors[1], c.tracking_sigma)


def lin_vel_z(d: StepData, c: RewardConfig) -> Array:
    return d.lin_vel_b[:, 2] ** 2


def ang_vel_xy(d: StepData, c: RewardConfig) -> Array:
    return np.sum(d.ang_vel_b[:, :2] ** 2, axis=1)


def orientation(d: StepData, c: RewardConfig) -> Array:
    return np.sum(d.projected_gravity[:, :2] ** 2, axis=1)


def base_height(d: StepData, c: RewardConfig) -> Array:
    """exp(-100 |h - h_target|), h = pelvis z above the lower (stance) sole; target from FK by default."""
    if c.base_height_target is None:
        raise ValueError("RewardConfig.base_height_target must be resolved (the env sets it from FK)")
    h = d.base_height - d.feet_z.min(axis=1)
    return np.exp(-100.0 * np.abs(h - c.base_height_target))


def action_rate(d: StepData, c: RewardConfig) -> Array:
    return np.sum((d.action - d.action_last) ** 2, axis=1)


def energy_square(d: StepData, c: RewardConfig) -> Array:
    """sum over the 10 leg joints of (tau qd)^2, divided by 1 + ||command_xy||."""
    return leg_energy(d.tau, d.qd, d.command)


def stand_still(d: StepData, c: RewardConfig) -> Array:
    standing = _standing(d, c)
    if not standing.any():  # the usual batch: nothing to read
        return standing
    return np.sum(np.abs(d.q - d.q_default), axis=1) * standing


def feet_clearance(d: StepData, c: RewardConfig) -> Array:
    """Swing feet (phase clock) within 1 cm of the clearance target."""
    near = np.abs(d.feet_z - c.feet_height_target) < 0.01
    return np.sum(near * (1.0 - d.stance_mask), axis=1)


def feet_contact_number(d: StepData, c: RewardConfig) -> Array:
    match = d.contact == (d.stance_mask > 0.5)
    return np.where(match, 1.0, -1.0).sum(axis=1) / match.shape[1]  # the mean over the feet


def default_joint_pos(d: StepData, c: RewardConfig) -> Array:
    """Hip yaw/roll near default, humanoid-gym's reading: per-leg norms summed, less a dead band,
    exp(-100 max(dev - band, 0)) - 0.01 ||q - q_default||."""
    dq = d.q - d.q_default
    dev = _norm(dq[:, HIP_YAW_ROLL_L], 1) + _norm(dq[:, HIP_YAW_ROLL_R], 1)
    dev = np.maximum(dev - c.default_joint_deadband, 0.0)
    return np.exp(-100.0 * dev) - 0.01 * _norm(dq, 1)


def action_smoothness(d: StepData, c: RewardConfig) -> Array:
    return np.sum((d.action - 2 * d.action_last + d.action_last2) ** 2, axis=1)


def feet_slip(d: StepData, c: RewardConfig) -> Array:
    """sum over feet in contact of 1 - exp(-||v_foot_xy||)."""
    v = _norm(d.feet_vel_xy, 2)
    return np.sum(d.contact * (1.0 - np.exp(-v)), axis=1)


def ref_joint_pos(d: StepData, c: RewardConfig) -> Array:
    diff = _norm(d.q - d.q_ref, 1)
    return np.exp(-2.0 * diff) - 0.5 * np.minimum(diff, 0.5)


def pelvis_ankle_y(d: StepData, c: RewardConfig) -> Array:
    """Lateral ankle offset from the nominal hip width (0.2 m), when no lateral command."""
    dev = np.sum(np.abs(d.feet_y_h - ANKLE_Y_NOMINAL), axis=1)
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
    standing = _standing(d, c)
    if not standing.any():
        return standing
    r = (d.tau - d.tau_last) ** 2 + (d.tau + d.tau_last2 - 2 * d.tau_last) ** 2
    return np.sum(r, axis=1) * standing


def body_pitch(d: StepData, c: RewardConfig) -> Array:
    return np.abs(d.roll_pitch[:, 1] - 0.01)


def body_roll(d: StepData, c: RewardConfig) -> Array:
    return np.abs(d.roll_pitch[:, 0])


def track_vel_hard(d: StepData, c: RewardConfig) -> Array:
    ev2, ew2 = d.velocity_errors
    ev, ew = np.sqrt(ev2), np.sqrt(ew2)
    return 0.5 * (np.exp(-10 * ev) + np.exp(-10 * ew)) - 0.2 * (ev + ew)


def ankle_air_time(d: StepData, c: RewardConfig) -> Array:
    """sum (t_air - air_time_min) at each first contact, not when standing still."""
    return np.sum((d.air_time - c.air_time_min) * d.first_contact, axis=1) * (1.0 - _standing(d, c))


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
        raise TrainingError(f"unknown reward terms {sorted(unknown)}; known: {sorted(TERMS)}")
    return {k: v for k, v in w.items() if v != 0.0}


@dataclass(frozen=True)
class RewardDiagnostics:
    """How far the summed reward is from the paper's plain sum, as fractions of the batch's steps."""

    negative_fraction: float
    """Steps whose plain sum (without termination) is negative: what only_positive_rewards clips to 0."""
    saturated_fraction: float
    """Steps whose penalties exceed the budget b (the bounded and multiplicative forms scale them by less than 1/e)."""


def combine(terms: dict[str, Array], cfg: RewardConfig, dt: float) -> tuple[Array, RewardDiagnostics]:
    """Sum weighted terms (each (N,)) in the configured :attr:`RewardConfig.form`; termination outside.

    P is the sum of the positive parts of the terms, N <= 0 the sum of the negative parts, and
    b = penalty_budget * dt.

    - multiplicative: P exp(N / b) (Walk These Ways' form). Positive by construction and with no
      free alive bonus: a step is worth what it earns, scaled down by its penalties; near an
      operating point with P ~ b the gradients keep the paper's ratios.
    - bounded: P + b exp(N / b). For |N| << b the paper's P + N plus the constant b (an alive
      bonus); a large penalty saturates instead of making the step worth less than a fall.
    - clipped: max(P + N, 0) (legged_gym's only_positive_rewards); raw: P + N.
    """
    rest = [v for k, v in terms.items() if k != "termination"]
    n = len(next(iter(terms.values()))) if terms else 0
    stacked = np.stack(rest) if rest else np.zeros((1, n))
    pos = np.sum(np.maximum(stacked, 0.0), axis=0)
    neg = np.sum(np.minimum(stacked, 0.0), axis=0)
    return combine_sums(pos, neg, terms.get("termination"), cfg, dt)


def combine_sums(
    pos: Array, neg: Array, termination: Array | None, cfg: RewardConfig, dt: float
) -> tuple[Array, RewardDiagnostics]:
    """:func:`combine` from the sums P (``pos``) and N (``neg``), (N,) each, and the weighted termination term (or None)."""
    b = cfg.penalty_budget * dt
    if cfg.form == "multiplicative":
        total = pos * np.exp(neg / b)
    elif cfg.form == "bounded":
        total = pos + b * np.exp(neg / b)
    elif cfg.form == "clipped":
        total = np.maximum(pos + neg, 0.0)
    elif cfg.form == "raw":
        total = pos + neg
    else:
        raise ValueError(f"unknown reward form {cfg.form!r}; choose from {REWARD_FORMS}")
    if termination is not None:
        total = total + termination
    n = len(pos)
    diag = RewardDiagnostics(np.count_nonzero(pos + neg < 0.0) / n if n else 0.0, np.count_nonzero(neg < -b) / n if n else 0.0)
    return total, diag


def compute_rewards(
    d: StepData, cfg: RewardConfig, stage: int, dt: float, stage2_scale: float = 1.0
) -> tuple[Array, dict[str, Array], RewardDiagnostics]:
    """Total reward (N,), every weighted term w_i f_i dt by name, and the form's diagnostics
    (:func:`gad.env.compiled.rewards.compute_rewards`: the same, compiled)."""
    terms = {name: w * TERMS[name](d, cfg) * dt for name, w in active_weights(cfg, stage, stage2_scale).items()}
    total, diag = combine(terms, cfg, dt)
    return total, terms, diag
