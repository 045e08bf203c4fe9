"""The teacher reward terms of :mod:`gad.env.rewards`, compiled: one loop over the envs.

:func:`gad.env.rewards.compute_rewards` calls :func:`weighted_terms` on the compiled path. Every term here
follows its numpy twin line by line; the numpy one is the definition, with the paper's reading in its docstring.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from gad.env.compiled import njit
from motionkit.robot.h1 import ANKLE_JOINTS, HIP_YAW_ROLL_JOINTS, LEG_JOINTS, joint_ids

if TYPE_CHECKING:
    from gad.env.config import RewardConfig
    from gad.env.rewards import StepData

Array = NDArray[np.float64]

ORDER = (
    "termination", "tracking_lin_vel", "tracking_ang_vel", "lin_vel_z", "ang_vel_xy", "orientation", "base_height",
    "action_rate", "energy_square", "stand_still", "feet_clearance", "feet_contact_number", "default_joint_pos",
    "action_smoothness", "feet_slip", "ref_joint_pos", "pelvis_ankle_y", "upper_joint_constraints", "joint_torque",
    "joint_acc", "feet_contact_forces", "torque_stand_still", "body_pitch", "body_roll", "track_vel_hard",
    "ankle_air_time", "ankle_limits",
)  # fmt: skip
"""The rows of :func:`weighted_terms`' output: every term of :data:`gad.env.rewards.TERMS`, by name."""
ROW = {name: i for i, name in enumerate(ORDER)}

_LEG = np.array(joint_ids(*LEG_JOINTS))
_HIP_L = np.array(joint_ids(*HIP_YAW_ROLL_JOINTS[:2]))
_HIP_R = np.array(joint_ids(*HIP_YAW_ROLL_JOINTS[2:]))
_ANKLES = np.array(joint_ids(*ANKLE_JOINTS))
_UPPER = np.array(joint_ids("left_shoulder_roll", "left_shoulder_yaw", "right_shoulder_roll", "right_shoulder_yaw", "torso"))
_ANKLE_Y = (0.2, -0.2)  # pelvis_ankle_y's nominal lateral ankle offsets (m)


@njit(cache=True, nogil=True)
def _vel_terms(out, w, i, cmd, lin_h, ang_w, sigma):
    ev2 = (cmd[i, 0] - lin_h[i, 0]) ** 2 + (cmd[i, 1] - lin_h[i, 1]) ** 2
    ew2 = (cmd[i, 2] - ang_w[i, 2]) ** 2
    if w[1] != 0.0:
        out[1, i] = w[1] * math.exp(-ev2 / sigma)
    if w[2] != 0.0:
        out[2, i] = w[2] * math.exp(-ew2 / sigma)
    if w[24] != 0.0:
        ev, ew = math.sqrt(ev2), math.sqrt(ew2)
        out[24, i] = w[24] * (0.5 * (math.exp(-10.0 * ev) + math.exp(-10.0 * ew)) - 0.2 * (ev + ew))


@njit(cache=True, nogil=True)
def _joint_terms(out, w, i, standing, cmd_xy, q, qd, qdd, q0, q_ref, tau, tau1, tau2, a, a1, a2, lims, band):
    rate = smooth = torque = acc = hold = ref = dev_all = 0.0
    for j in range(q.shape[1]):
        rate += (a[i, j] - a1[i, j]) ** 2
        smooth += (a[i, j] - 2.0 * a1[i, j] + a2[i, j]) ** 2
        torque += tau[i, j] ** 2
        acc += qdd[i, j] ** 2
        hold += abs(q[i, j] - q0[j])
        ref += (q[i, j] - q_ref[i, j]) ** 2
        dev_all += (q[i, j] - q0[j]) ** 2
    out[7, i] = w[7] * rate
    out[13, i] = w[13] * smooth
    out[18, i] = w[18] * torque
    out[19, i] = w[19] * acc
    out[9, i] = w[9] * hold * standing
    diff = math.sqrt(ref)
    out[15, i] = w[15] * (math.exp(-2.0 * diff) - 0.5 * min(diff, 0.5))
    energy = 0.0
    for j in _LEG:
        energy += (tau[i, j] * qd[i, j]) ** 2
    out[8, i] = w[8] * energy / (1.0 + cmd_xy)
    left = right = 0.0
    for j in _HIP_L:
        left += (q[i, j] - q0[j]) ** 2
    for j in _HIP_R:
        right += (q[i, j] - q0[j]) ** 2
    dev = max(math.sqrt(left) + math.sqrt(right) - band, 0.0)
    out[12, i] = w[12] * (math.exp(-100.0 * dev) - 0.01 * math.sqrt(dev_all))
    upper = 0.0
    for j in _UPPER:
        upper += abs(q[i, j] - q0[j])
    out[17, i] = w[17] * upper
    still = 0.0
    if standing > 0.0:
        for j in range(q.shape[1]):
            still += (tau[i, j] - tau1[i, j]) ** 2 + (tau[i, j] + tau2[i, j] - 2.0 * tau1[i, j]) ** 2
    out[21, i] = w[21] * still * standing
    excess = 0.0
    for j in _ANKLES:
        mid, half = 0.5 * (lims[j, 0] + lims[j, 1]), 0.45 * (lims[j, 1] - lims[j, 0])
        excess += max(mid - half - q[i, j], 0.0) + max(q[i, j] - mid - half, 0.0)
    out[26, i] = w[26] * excess


@njit(cache=True, nogil=True)
def _foot_terms(out, w, i, standing, cmd, feet_z, vel_xy, y_h, contact, force, first, air, stance, p):
    clear_target, f_max, air_min = p[2], p[4], p[5]
    near = slip = match = forces = air_pay = lateral = 0.0
    for f in range(2):
        if abs(feet_z[i, f] - clear_target) < 0.01:
            near += 1.0 - stance[i, f]
        if contact[i, f]:
            slip += 1.0 - math.exp(-math.sqrt(vel_xy[i, f, 0] ** 2 + vel_xy[i, f, 1] ** 2))
        match += 1.0 if contact[i, f] == (stance[i, f] > 0.5) else -1.0
        forces += max(force[i, f] - f_max, 0.0)
        if first[i, f]:
            air_pay += air[i, f] - air_min
        lateral += abs(y_h[i, f] - _ANKLE_Y[f])
    out[10, i] = w[10] * near
    out[14, i] = w[14] * slip
    out[11, i] = w[11] * match / 2.0
    out[20, i] = w[20] * forces
    out[25, i] = w[25] * air_pay * (1.0 - standing)
    out[16, i] = w[16] * lateral * (1.0 if abs(cmd[i, 1]) < 0.1 else 0.0)


@njit(cache=True, nogil=True)
def _batch(out, w, p, cmd, lin_b, ang_b, lin_h, ang_w, grav, rp, height, feet_z, vel_xy, y_h, contact, force, first, air,
           stance, q, qd, qdd, q0, q_ref, lims, tau, tau1, tau2, a, a1, a2, fell, rows, pos, neg):  # fmt: skip
    sigma, stand_thr, band = p[0], p[3], p[6]
    for i in range(q.shape[0]):
        cmd_norm = math.sqrt(cmd[i, 0] ** 2 + cmd[i, 1] ** 2 + cmd[i, 2] ** 2)
        standing = 1.0 if cmd_norm < stand_thr else 0.0
        out[0, i] = w[0] * (1.0 if fell[i] else 0.0)
        _vel_terms(out, w, i, cmd, lin_h, ang_w, sigma)
        out[3, i] = w[3] * lin_b[i, 2] ** 2
        out[4, i] = w[4] * (ang_b[i, 0] ** 2 + ang_b[i, 1] ** 2)
        out[5, i] = w[5] * (grav[i, 0] ** 2 + grav[i, 1] ** 2)
        out[22, i] = w[22] * abs(rp[i, 1] - 0.01)
        out[23, i] = w[23] * abs(rp[i, 0])
        cmd_xy = math.sqrt(cmd[i, 0] ** 2 + cmd[i, 1] ** 2)
        _joint_terms(out, w, i, standing, cmd_xy, q, qd, qdd, q0, q_ref, tau, tau1, tau2, a, a1, a2, lims, band)
        _foot_terms(out, w, i, standing, cmd, feet_z, vel_xy, y_h, contact, force, first, air, stance, p)
        out[6, i] = w[6] * math.exp(-100.0 * abs(height[i] - min(feet_z[i, 0], feet_z[i, 1]) - p[1]))
        pos[i] = neg[i] = 0.0
        for r in rows:  # combine's sums, in the order of the terms
            pos[i] += max(out[r, i], 0.0)
            neg[i] += min(out[r, i], 0.0)


def weighted_terms(d: StepData, cfg: RewardConfig, weights: dict[str, float], dt: float) -> tuple[dict[str, Array], Array, Array]:
    """Each term of ``weights`` (name -> weight) times its weight and ``dt``, (N,) by name in ``weights``' order,
    and the sums P and N of :func:`gad.env.rewards.combine` over them (termination aside), in one compiled pass."""
    if cfg.base_height_target is None:
        raise ValueError("RewardConfig.base_height_target must be resolved (the env sets it from FK)")
    w = np.zeros(len(ORDER))
    for name, weight in weights.items():
        w[ROW[name]] = weight * dt
    rows = np.array([ROW[name] for name in weights if name != "termination"], dtype=np.int64)
    p = np.array([cfg.tracking_sigma, cfg.base_height_target, cfg.feet_height_target, cfg.stand_still_threshold,
                  cfg.max_contact_force, cfg.air_time_min, cfg.default_joint_deadband])  # fmt: skip
    n = len(d.fell)
    out, pos, neg = np.empty((len(ORDER), n)), np.empty(n), np.empty(n)
    _batch(
        out, w, p, d.command, d.lin_vel_b, d.ang_vel_b, d.lin_vel_h, d.ang_vel_w, d.projected_gravity, d.roll_pitch,
        d.base_height, d.feet_z, d.feet_vel_xy, d.feet_y_h, d.contact, d.contact_force, d.first_contact, d.air_time,
        d.stance_mask, d.q, d.qd, d.qdd, d.q_default, d.q_ref, d.q_limits, d.tau, d.tau_last, d.tau_last2, d.action,
        d.action_last, d.action_last2, d.fell, rows, pos, neg,
    )  # fmt: skip
    return {name: out[ROW[name]] for name in weights}, pos, neg
