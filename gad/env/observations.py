"""Observation groups of the paper's Table available_obs.

- student (deployable): command, joint pos, joint vel, last action, base angular
  velocity, roll/pitch; with an N-step history.
- privileged (teacher, and the student's asymmetric critic): adds gait phase, the
  reference-joint difference, base linear velocity, push, friction, body mass and
  contact status (stance mask and foot contact forces).

Layouts are named so they can be inspected and tested.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from gad.env.h1_env import H1Env

STUDENT_LAYOUT: tuple[tuple[str, int], ...] = (
    ("command", 3),
    ("joint_pos", 19),
    ("joint_vel", 19),
    ("last_action", 19),
    ("base_ang_vel", 3),
    ("roll_pitch", 2),
)
PRIVILEGED_LAYOUT: tuple[tuple[str, int], ...] = (
    ("phase", 2),
    ("command", 3),
    ("joint_pos", 19),
    ("joint_vel", 19),
    ("last_action", 19),
    ("ref_diff", 19),
    ("base_lin_vel", 3),
    ("base_ang_vel", 3),
    ("roll_pitch", 2),
    ("push", 2),
    ("friction", 1),
    ("body_mass", 1),
    ("stance_mask", 2),
    ("contact_force", 2),
)
STUDENT_DIM = sum(n for _, n in STUDENT_LAYOUT)
PRIVILEGED_DIM = sum(n for _, n in PRIVILEGED_LAYOUT)

SCALE = {"lin_vel": 2.0, "ang_vel": 0.25, "joint_vel": 0.05, "contact_force": 1.0 / 500.0}
NOISE = np.concatenate(
    [
        np.zeros(3),
        np.full(19, 0.01),
        np.full(19, 1.5 * SCALE["joint_vel"]),
        np.zeros(19),
        np.full(3, 0.2 * SCALE["ang_vel"]),
        np.full(2, 0.05),
    ]
)


def student_obs(env: H1Env, k: dict[str, np.ndarray]) -> np.ndarray:
    """(N, STUDENT_DIM) noiseless student observation."""
    return np.concatenate(
        [
            env.commands,
            env.qpos[:, 7:] - env.q_default,
            env.qvel[:, 6:] * SCALE["joint_vel"],
            env.actions,
            k["ang_vel_b"] * SCALE["ang_vel"],
            k["roll_pitch"],
        ],
        axis=1,
    )


def student_noise(rng: np.random.Generator, shape: tuple[int, ...], scale: float) -> np.ndarray:
    """Uniform observation noise, per-channel magnitudes :data:`NOISE` times ``scale``."""
    if scale <= 0:
        return np.zeros(shape)
    return rng.uniform(-1.0, 1.0, shape) * NOISE * scale


def privileged_obs(env: H1Env, k: dict[str, np.ndarray], stance: np.ndarray, ref: np.ndarray, contact) -> np.ndarray:
    """(N, PRIVILEGED_DIM) privileged observation (noiseless)."""
    ph = env._phase()
    return np.concatenate(
        [
            np.stack([np.sin(2 * np.pi * ph), np.cos(2 * np.pi * ph)], -1),
            env.commands,
            env.qpos[:, 7:] - env.q_default,
            env.qvel[:, 6:] * SCALE["joint_vel"],
            env.actions,
            env.qpos[:, 7:] - ref,
            k["lin_vel_b"] * SCALE["lin_vel"],
            k["ang_vel_b"] * SCALE["ang_vel"],
            k["roll_pitch"],
            env.push,
            env.friction[:, None],
            env.added_mass[:, None] / 10.0,
            stance,
            k["contact_force"] * SCALE["contact_force"],
        ],
        axis=1,
    )
