"""Observation groups of the paper's Table available_obs, as pure functions of named arrays.

- student (deployable): command, joint pos, joint vel, last action, base angular
  velocity, roll/pitch; with an N-step history. A clocked student (``StudentConfig.clock_obs``) also reads
  the gait clock, which a robot runs on board from its command (:class:`gad.env.gait.GaitClock`).
- privileged (teacher, and the student's asymmetric critic): adds gait phase, the
  reference-joint difference, base linear velocity, push, friction, body mass and
  contact status (stance mask and foot contact forces).

Layouts are named so they can be inspected and tested.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from numpy.typing import NDArray

from motionkit.robot.h1 import NUM_JOINTS

Array = NDArray[np.float64]
History = NDArray[np.float32]
"""(N, H, STUDENT_DIM) the last H noisy student frames."""

CLOCK_DIM = 2
"""Width of the gait clock as an observation reads it (sin, cos of 2 pi phase; :func:`clock_features`)."""

STUDENT_LAYOUT: tuple[tuple[str, int], ...] = (
    ("command", 3),
    ("joint_pos", NUM_JOINTS),
    ("joint_vel", NUM_JOINTS),
    ("last_action", NUM_JOINTS),
    ("base_ang_vel", 3),
    ("roll_pitch", 2),
)
PRIVILEGED_LAYOUT: tuple[tuple[str, int], ...] = (
    ("phase", CLOCK_DIM),
    ("command", 3),
    ("joint_pos", NUM_JOINTS),
    ("joint_vel", NUM_JOINTS),
    ("last_action", NUM_JOINTS),
    ("ref_diff", NUM_JOINTS),
    ("base_lin_vel", 3),
    ("base_ang_vel", 3),
    ("roll_pitch", 2),
    ("push", 2),
    ("friction", 1),
    ("body_mass", 1),
    ("stance_mask", 2),
    ("contact_force", 2),
)


def layout_starts(layout: tuple[tuple[str, int], ...]) -> dict[str, int]:
    """Name -> first column of each block of ``layout`` (:data:`STUDENT_LAYOUT`, :data:`PRIVILEGED_LAYOUT`)."""
    starts = np.cumsum([0] + [n for _, n in layout[:-1]])
    return {name: int(at) for (name, _), at in zip(layout, starts, strict=True)}


STUDENT_DIM = sum(n for _, n in STUDENT_LAYOUT)
PRIVILEGED_DIM = sum(n for _, n in PRIVILEGED_LAYOUT)

SCALE = {"lin_vel": 2.0, "ang_vel": 0.25, "joint_vel": 0.05, "contact_force": 1.0 / 500.0, "mass": 0.1}
NOISE = np.concatenate(
    [
        np.zeros(3),
        np.full(NUM_JOINTS, 0.01),
        np.full(NUM_JOINTS, 1.5 * SCALE["joint_vel"]),
        np.zeros(NUM_JOINTS),
        np.full(3, 0.2 * SCALE["ang_vel"]),
        np.full(2, 0.05),
    ]
)
"""Per-channel magnitude of the student's uniform observation noise (scaled units)."""


@dataclass(frozen=True)
class Observation:
    """What a policy may read after a step (torch, batch first)."""

    student: torch.Tensor  # (N, STUDENT_DIM) current deployable observation (noisy)
    student_history: torch.Tensor  # (N, history * STUDENT_DIM) oldest first, the current one last
    privileged: torch.Tensor  # (N, PRIVILEGED_DIM) noiseless, teacher and critics
    command: torch.Tensor  # (N, 3)
    clock: torch.Tensor  # (N, CLOCK_DIM) the gait clock (sin, cos of 2 pi phase): a clocked student's extra input

    def to(self, device: torch.device | str) -> Observation:
        fields = ("student", "student_history", "privileged", "command", "clock")
        return Observation(*(getattr(self, f).to(device) for f in fields))


def clock_features(phase: Array) -> Array:
    """(N, CLOCK_DIM) sin and cos of 2 pi ``phase`` (N,): the gait clock as an observation reads it."""
    return np.stack([np.sin(2 * np.pi * phase), np.cos(2 * np.pi * phase)], -1)


def student_obs(
    command: Array, joint_pos_rel: Array, joint_vel: Array, last_action: Array, ang_vel_b: Array, roll_pitch: Array
) -> Array:
    """(N, STUDENT_DIM) noiseless student observation; ``joint_pos_rel`` = q - q_default."""
    return np.concatenate(
        [command, joint_pos_rel, joint_vel * SCALE["joint_vel"], last_action, ang_vel_b * SCALE["ang_vel"], roll_pitch], axis=1
    )


def noise_draws(rng: np.random.Generator, shape: tuple[int, ...], scale: float) -> Array | None:
    """The unit draws u in [0, 1) of the student's observation noise (``shape``), or None where ``scale`` <= 0 (none).

    The noise is ``(2 u - 1) * NOISE * scale``: uniform in (-1, 1) times the per-channel magnitudes :data:`NOISE`
    and ``scale``; 2 u - 1 is what ``rng.uniform(-1, 1)`` returns for the same draws, at half its cost."""
    return rng.random(shape) if scale > 0 else None


def privileged_obs(
    clock: Array,
    student_clean: Array,
    ref_diff: Array,
    lin_vel_b: Array,
    push: Array,
    friction: Array,
    added_mass: Array,
    stance: Array,
    contact_force: Array,
) -> Array:
    """(N, PRIVILEGED_DIM) privileged observation (noiseless), built around the clean student block; ``clock``
    (N, CLOCK_DIM) from :func:`clock_features`."""
    s = student_clean
    j = 3 + 3 * NUM_JOINTS  # command, joint pos, joint vel, last action
    return np.concatenate(
        [
            clock,
            s[:, :j],
            ref_diff,
            lin_vel_b * SCALE["lin_vel"],
            s[:, j:],
            push,
            friction[:, None],
            added_mass[:, None] * SCALE["mass"],
            stance,
            contact_force * SCALE["contact_force"],
        ],
        axis=1,
    )


@dataclass(frozen=True)
class ObservationInputs:
    """What the observation groups read now, (N, ...) numpy."""

    command: Array  # (N, 3)
    joint_pos_rel: Array  # (N, 19) q minus the pose actions are taken around
    joint_vel: Array  # (N, 19)
    last_action: Array  # (N, 19)
    ang_vel_b: Array  # (N, 3)
    roll_pitch: Array  # (N, 2)
    phase: Array  # (N,) gait clock
    ref_diff: Array  # (N, 19) q minus the gait reference
    lin_vel_b: Array  # (N, 3)
    push: Array  # (N, 2)
    friction: Array  # (N,)
    added_mass: Array  # (N,)
    stance: Array  # (N, 2)
    contact_force: Array  # (N, 2)


def observe(x: ObservationInputs, draws: Array | None, noise_scale: float, history: History) -> tuple[Observation, History]:
    """The observation (torch, float32) and the new history (N, H, STUDENT_DIM) float32, the current noisy frame last.

    ``draws`` from :func:`noise_draws` (None: no noise), ``noise_scale`` its scale; ``history`` the previous frames
    (float32: the history tensor of the observation is a view of the new history, which is a new array)."""
    clean = student_obs(x.command, x.joint_pos_rel, x.joint_vel, x.last_action, x.ang_vel_b, x.roll_pitch)
    noisy = clean if draws is None else clean + (-1.0 + 2.0 * draws) * NOISE * noise_scale
    hist = np.concatenate([history[:, 1:], noisy[:, None].astype(np.float32)], axis=1)
    clock = clock_features(x.phase)
    priv = privileged_obs(clock, clean, x.ref_diff, x.lin_vel_b, x.push, x.friction, x.added_mass, x.stance, x.contact_force)
    f32 = lambda a: torch.as_tensor(a, dtype=torch.float32)
    return Observation(f32(noisy), f32(hist.reshape(len(hist), -1)), f32(priv), f32(x.command), f32(clock)), hist
