"""The teacher reward terms of :mod:`gad.env.rewards`, compiled: one loop over the envs.

Every term here follows its numpy twin line by line; the numpy one is the definition, with the paper's reading
in its docstring. The weights, the joint sets and the reward forms come from :mod:`gad.env.rewards`.
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

from gad.env.compiled import njit
from gad.env.config import RewardConfig
from gad.env.rewards import (
    ANKLE_Y_NOMINAL,
    ANKLES,
    HIP_YAW_ROLL_L,
    HIP_YAW_ROLL_R,
    LEG,
    TERMS,
    UPPER_CONSTRAINED,
    RewardDiagnostics,
    StepData,
    active_weights,
    combine_sums,
)

Array = NDArray[np.float64]

ORDER = tuple(TERMS)
"""The rows of :func:`weighted_terms`' output: the terms of :data:`gad.env.rewards.TERMS`, in its order."""
Row = IntEnum("Row", {name: i for i, name in enumerate(ORDER)})  # type: ignore[misc]  # members from TERMS
"""Each term's row, by name (``Row.feet_slip``, ``Row["feet_slip"]``)."""

_span = lambda s: np.arange(s.start, s.stop)
_LEG, _HIP_L, _HIP_R = _span(LEG), _span(HIP_YAW_ROLL_L), _span(HIP_YAW_ROLL_R)
_ANKLES, _UPPER, _ANKLE_Y = np.array(ANKLES), np.array(UPPER_CONSTRAINED), ANKLE_Y_NOMINAL


@njit(cache=True, nogil=True)
def _put(out, w, row, i, value):
    out[row, i] = w[row] * value  # the term's weight times dt


@njit(cache=True, nogil=True)
def _vel_terms(out, w, i, cmd, lin_h, ang_w, sigma):
    ev2 = (cmd[i, 0] - lin_h[i, 0]) ** 2 + (cmd[i, 1] - lin_h[i, 1]) ** 2
    ew2 = (cmd[i, 2] - ang_w[i, 2]) ** 2
    if w[Row.tracking_lin_vel] != 0.0:
        _put(out, w, Row.tracking_lin_vel, i, math.exp(-ev2 / sigma))
    if w[Row.tracking_ang_vel] != 0.0:
        _put(out, w, Row.tracking_ang_vel, i, math.exp(-ew2 / sigma))
    if w[Row.track_vel_hard] != 0.0:
        ev, ew = math.sqrt(ev2), math.sqrt(ew2)
        _put(out, w, Row.track_vel_hard, i, (0.5 * (math.exp(-10.0 * ev) + math.exp(-10.0 * ew)) - 0.2 * (ev + ew)))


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
    _put(out, w, Row.action_rate, i, rate)
    _put(out, w, Row.action_smoothness, i, smooth)
    _put(out, w, Row.joint_torque, i, torque)
    _put(out, w, Row.joint_acc, i, acc)
    _put(out, w, Row.stand_still, i, hold * standing)
    diff = math.sqrt(ref)
    _put(out, w, Row.ref_joint_pos, i, (math.exp(-2.0 * diff) - 0.5 * min(diff, 0.5)))
    energy = 0.0
    for j in _LEG:
        energy += (tau[i, j] * qd[i, j]) ** 2
    _put(out, w, Row.energy_square, i, energy / (1.0 + cmd_xy))
    left = right = 0.0
    for j in _HIP_L:
        left += (q[i, j] - q0[j]) ** 2
    for j in _HIP_R:
        right += (q[i, j] - q0[j]) ** 2
    dev = max(math.sqrt(left) + math.sqrt(right) - band, 0.0)
    _put(out, w, Row.default_joint_pos, i, (math.exp(-100.0 * dev) - 0.01 * math.sqrt(dev_all)))
    upper = 0.0
    for j in _UPPER:
        upper += abs(q[i, j] - q0[j])
    _put(out, w, Row.upper_joint_constraints, i, upper)
    still = 0.0
    if standing > 0.0:
        for j in range(q.shape[1]):
            still += (tau[i, j] - tau1[i, j]) ** 2 + (tau[i, j] + tau2[i, j] - 2.0 * tau1[i, j]) ** 2
    _put(out, w, Row.torque_stand_still, i, still * standing)
    excess = 0.0
    for j in _ANKLES:
        mid, half = 0.5 * (lims[j, 0] + lims[j, 1]), 0.45 * (lims[j, 1] - lims[j, 0])
        excess += max(mid - half - q[i, j], 0.0) + max(q[i, j] - mid - half, 0.0)
    _put(out, w, Row.ankle_limits, i, excess)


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
    _put(out, w, Row.feet_clearance, i, near)
    _put(out, w, Row.feet_slip, i, slip)
    _put(out, w, Row.feet_contact_number, i, match / 2.0)
    _put(out, w, Row.feet_contact_forces, i, forces)
    _put(out, w, Row.ankle_air_time, i, air_pay * (1.0 - standing))
    _put(out, w, Row.pelvis_ankle_y, i, lateral * (1.0 if abs(cmd[i, 1]) < 0.1 else 0.0))


@njit(cache=True, nogil=True)
def _batch(out, w, p, cmd, lin_b, ang_b, lin_h, ang_w, grav, rp, height, feet_z, vel_xy, y_h, contact, force, first, air,
           stance, q, qd, qdd, q0, q_ref, lims, tau, tau1, tau2, a, a1, a2, fell, rows, pos, neg):  # fmt: skip
    sigma, stand_thr, band = p[0], p[3], p[6]
    for i in range(q.shape[0]):
        cmd_norm = math.sqrt(cmd[i, 0] ** 2 + cmd[i, 1] ** 2 + cmd[i, 2] ** 2)
        standing = 1.0 if cmd_norm < stand_thr else 0.0
        _put(out, w, Row.termination, i, (1.0 if fell[i] else 0.0))
        _vel_terms(out, w, i, cmd, lin_h, ang_w, sigma)
        _put(out, w, Row.lin_vel_z, i, lin_b[i, 2] ** 2)
        _put(out, w, Row.ang_vel_xy, i, (ang_b[i, 0] ** 2 + ang_b[i, 1] ** 2))
        _put(out, w, Row.orientation, i, (grav[i, 0] ** 2 + grav[i, 1] ** 2))
        _put(out, w, Row.body_pitch, i, abs(rp[i, 1] - 0.01))
        _put(out, w, Row.body_roll, i, abs(rp[i, 0]))
        cmd_xy = math.sqrt(cmd[i, 0] ** 2 + cmd[i, 1] ** 2)
        _joint_terms(out, w, i, standing, cmd_xy, q, qd, qdd, q0, q_ref, tau, tau1, tau2, a, a1, a2, lims, band)
        _foot_terms(out, w, i, standing, cmd, feet_z, vel_xy, y_h, contact, force, first, air, stance, p)
        _put(out, w, Row.base_height, i, math.exp(-100.0 * abs(height[i] - min(feet_z[i, 0], feet_z[i, 1]) - p[1])))
        pos[i] = neg[i] = 0.0
        for r in rows:  # combine's sums, in the order of the terms
            pos[i] += max(out[r, i], 0.0)
            neg[i] += min(out[r, i], 0.0)


def weighted_terms(d: StepData, cfg: RewardConfig, weights: dict[str, float], dt: float) -> tuple[dict[str, Array], Array, Array]:
    """Each term of ``weights`` (name -> weight) times its weight and ``dt``, (N,) by name in ``weights``' order,
    and the sums P and N of :func:`gad.env.rewards.combine` over them (termination aside), in one compiled pass."""
    if cfg.base_height_target is None:
        raise ValueError("RewardConfig.base_height_target must be resolved (the env sets it from FK)")
    names, index, w, rows = _weight_table(tuple(weights.items()), dt)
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
    return {name: out[i] for name, i in zip(names, index, strict=True)}, pos, neg


_TABLES: dict[tuple, tuple[tuple[str, ...], tuple[int, ...], Array, NDArray[np.int64]]] = {}
"""Weight tables of :func:`weighted_terms` by (weights, dt): a run uses one or two."""


def _weight_table(
    weights: tuple[tuple[str, float], ...], dt: float
) -> tuple[tuple[str, ...], tuple[int, ...], Array, NDArray[np.int64]]:
    """The terms' names and rows, each row's weight times dt, and the rows that the sums P and N take in."""
    key = (weights, dt)
    table = _TABLES.get(key)
    if table is None:
        if len(_TABLES) > 64:  # weights that change every iteration (a ramp): keep the cache small
            _TABLES.clear()
        w = np.zeros(len(ORDER))
        for name, weight in weights:
            w[Row[name]] = weight * dt
        rows = np.array([Row[name] for name, _ in weights if name != "termination"], dtype=np.int64)
        table = _TABLES[key] = tuple(n for n, _ in weights), tuple(int(Row[n]) for n, _ in weights), w, rows
    return table


def compute_rewards(
    d: StepData, cfg: RewardConfig, stage: int, dt: float, stage2_scale: float = 1.0
) -> tuple[Array, dict[str, Array], RewardDiagnostics]:
    """:func:`gad.env.rewards.compute_rewards`, the terms and their sums in one compiled pass."""
    terms, pos, neg = weighted_terms(d, cfg, active_weights(cfg, stage, stage2_scale), dt)
    total, diag = combine_sums(pos, neg, terms.get("termination"), cfg, dt)
    return total, terms, diag
