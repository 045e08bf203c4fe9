"""Named records the H1 env returns and keeps (kinematics of a state, a step's result and diagnostics) and the
interface of a style posture it is handed."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import torch
from numpy.typing import NDArray

import gad.env.observations as ob
from gad.env.rewards import RewardDiagnostics

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Kinematics:
    """Base and foot quantities of the current state, batched over N envs."""

    quat_w: Array  # (N, 4) base orientation, wxyz
    lin_vel_w: Array  # (N, 3)
    lin_vel_b: Array  # (N, 3) base frame
    lin_vel_h: Array  # (N, 3) heading frame (yaw of the base)
    ang_vel_b: Array  # (N, 3)
    ang_vel_w: Array  # (N, 3)
    gravity_b: Array  # (N, 3) unit gravity in the base frame
    roll_pitch: Array  # (N, 2)
    feet_z: Array  # (N, 2) lowest collision point of each foot (m)
    sole_vel_w: Array  # (N, 2, 3) world velocity of the sole sites
    feet_y_h: Array  # (N, 2) lateral sole position relative to the pelvis, heading frame
    contact_force: Array  # (N, 2) touch sensors (N)
    tau: Array  # (N, 19) actuator forces (N m)


@dataclass(frozen=True)
class EpisodeStats:
    """Episodes that ended this step (k of them)."""

    length: Array  # (k,) policy steps
    ret: Array  # (k,) training return
    terms: dict[str, Array]  # term -> (k,) episode sum / max episode seconds (legged_gym's normalisation)


@dataclass(frozen=True)
class StepInfo:
    """Diagnostics of one step, numpy, batch first."""

    command: Array  # (N, 3) the command in force during the step
    lin_vel_h: Array  # (N, 3) after the step
    ang_vel_w: Array  # (N, 3)
    tau: Array  # (N, 19)
    qd: Array  # (N, 19)
    stance_match: Array  # (N,) feet whose contact matches the gait clock's stance, +1 both .. -1 neither (unweighted)
    terms: dict[str, float]  # batch mean of each weighted reward term
    reward: RewardDiagnostics
    episodes: EpisodeStats | None


@dataclass(frozen=True)
class StepResult:
    """What :meth:`H1Env.step` returns (torch tensors, batch first)."""

    obs: ob.Observation  # after resets
    reward: torch.Tensor  # (N,)
    done: torch.Tensor  # (N,) bool, fall or timeout
    timeout: torch.Tensor  # (N,) bool, episode length reached (bootstrap)
    amp_s: torch.Tensor  # (N, 47) AMP state before the step
    amp_s_next: torch.Tensor  # (N, 47) AMP state after the step, before any reset
    info: StepInfo


@dataclass(frozen=True)
class Transition:
    """A step's AMP transition and the commands it was taken under (what a reward computed after the collection reads)."""

    amp_s: torch.Tensor  # (N, 47)
    amp_s_next: torch.Tensor  # (N, 47)
    command: Array  # (N, 3) vx, vy, wz


class PostureSource(Protocol):
    """Per-env offsets of the pose actions are taken around (:class:`gad.distill.posture.StylePosture`)."""

    @property
    def swing(self) -> Array | None:
        """(S, 19) swing amplitudes per style, or None for a posture without a swing."""
        ...

    def __call__(self, commands: Array) -> Array:
        """(N, 3) commands -> (N, 19) constant offsets."""
        ...

    def swing_of(self, commands: Array) -> Array:
        """(N, 3) commands -> (N, 19) amplitudes of the offsets that follow the gait clock's leg sweep."""
        ...
