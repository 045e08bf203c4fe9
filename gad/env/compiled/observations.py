"""The observation groups of :mod:`gad.env.observations` and the student's history, compiled.

One pass writes what :func:`gad.env.observations.observe` builds from :func:`~gad.env.observations.student_obs`,
:func:`~gad.env.observations.noise_draws` (the env's random draws, scaled here), the history shift,
:func:`~gad.env.observations.clock_features` and :func:`~gad.env.observations.privileged_obs`. Each block goes
to the column its layout table names (:data:`~gad.env.observations.STUDENT_LAYOUT`,
:data:`~gad.env.observations.PRIVILEGED_LAYOUT`), so the tables stay the one definition of the order.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from numpy.typing import NDArray

import gad.env.observations as ob
from gad.env.compiled import njit

Array = NDArray[np.float64]


_S, _P = ob.layout_starts(ob.STUDENT_LAYOUT), ob.layout_starts(ob.PRIVILEGED_LAYOUT)
_STUDENT_AT = np.array([_S[k] for k in ("command", "joint_pos", "joint_vel", "last_action", "base_ang_vel", "roll_pitch")])
_PRIV_AT = np.array(
    [_P[k] for k in ("phase", "command", "joint_pos", "joint_vel", "last_action", "ref_diff", "base_lin_vel", "base_ang_vel",
                     "roll_pitch", "push", "friction", "body_mass", "stance_mask", "contact_force")]
)  # fmt: skip
_SCALES = np.array([ob.SCALE[k] for k in ("joint_vel", "ang_vel", "lin_vel", "contact_force", "mass")])


@njit(cache=True, nogil=True)
def _student(i, sa, sc, x, cmd, jp, jv, act, ang, rp):
    for c in range(3):
        x[sa[0] + c] = cmd[i, c]
        x[sa[4] + c] = ang[i, c] * sc[1]
    for j in range(jp.shape[1]):
        x[sa[1] + j] = jp[i, j]
        x[sa[2] + j] = jv[i, j] * sc[0]
        x[sa[3] + j] = act[i, j]
    x[sa[5]], x[sa[5] + 1] = rp[i, 0], rp[i, 1]


@njit(cache=True, nogil=True)
def _privileged(i, pa, sa, sc, x, p, clock, ref_diff, lin_b, push, friction, mass, stance, force):
    p[i, pa[0]], p[i, pa[0] + 1] = clock[i, 0], clock[i, 1]
    for k, s in ((1, 0), (2, 1), (3, 2), (4, 3), (7, 4), (8, 5)):  # the student's blocks, clean
        width = (pa[k + 1] if k + 1 < len(pa) else p.shape[1]) - pa[k]
        for c in range(width):
            p[i, pa[k] + c] = x[sa[s] + c]
    for j in range(ref_diff.shape[1]):
        p[i, pa[5] + j] = ref_diff[i, j]
    for c in range(3):
        p[i, pa[6] + c] = lin_b[i, c] * sc[2]
    for f in range(2):
        p[i, pa[9] + f] = push[i, f]
        p[i, pa[12] + f] = stance[i, f]
        p[i, pa[13] + f] = force[i, f] * sc[3]
    p[i, pa[10]] = friction[i]
    p[i, pa[11]] = mass[i] * sc[4]


@njit(cache=True, nogil=True)
def _batch(cmd, jp, jv, act, ang, rp, draws, noise, scale, phase, ref_diff, lin_b, push, friction, mass, stance, force, history,
           sa, pa, sc, student, hist, priv, clock):  # fmt: skip
    n, h, d = history.shape
    x = np.empty(d)
    for i in range(n):
        _student(i, sa, sc, x, cmd, jp, jv, act, ang, rp)
        clock[i, 0], clock[i, 1] = math.sin(2 * np.pi * phase[i]), math.cos(2 * np.pi * phase[i])
        _privileged(i, pa, sa, sc, x, priv, clock, ref_diff, lin_b, push, friction, mass, stance, force)
        for t in range(h - 1):
            for c in range(d):
                hist[i, t, c] = history[i, t + 1, c]
        for c in range(d):
            v = x[c] + (-1.0 + 2.0 * draws[i, c]) * noise[c] * scale if draws.shape[0] else x[c]
            student[i, c] = hist[i, h - 1, c] = v


def observe(
    x: ob.ObservationInputs, draws: Array | None, noise_scale: float, history: ob.History
) -> tuple[ob.Observation, ob.History]:
    """:func:`gad.env.observations.observe`, in one compiled pass."""
    n, h, d = history.shape
    student, hist = np.empty((n, d), np.float32), np.empty((n, h, d), np.float32)  # the history: float32, as observed
    priv, clock = np.empty((n, ob.PRIVILEGED_DIM), np.float32), np.empty((n, ob.CLOCK_DIM), np.float32)
    _batch(
        x.command, x.joint_pos_rel, x.joint_vel, x.last_action, x.ang_vel_b, x.roll_pitch,
        draws if draws is not None else np.empty((0, d)), ob.NOISE, noise_scale, x.phase, x.ref_diff, x.lin_vel_b, x.push, x.friction,
        x.added_mass, x.stance, x.contact_force, history, _STUDENT_AT, _PRIV_AT, _SCALES, student, hist, priv, clock,
    )  # fmt: skip
    f32 = torch.from_numpy
    obs = ob.Observation(f32(student), f32(hist.reshape(n, h * d)), f32(priv), f32(x.command.astype(np.float32)), f32(clock))
    return obs, hist
