"""The hooks a training method plugs into :class:`gad.rl.runner.OnPolicyRunner` (the teacher's PPO uses the defaults;
:class:`gad.distill.student.StudentMethod` shapes rewards, adds discriminators and imitation losses)."""

from __future__ import annotations

import torch

from gad.env.h1_env import StepResult
from gad.env.observations import Observation
from gad.rl.ppo import PPOConfig


class Method:
    """Hooks a training method plugs into the runner; the default is plain PPO on env rewards."""

    def actor_obs(self, obs: Observation) -> torch.Tensor:
        return obs.privileged

    def critic_obs(self, obs: Observation) -> torch.Tensor:
        return obs.privileged

    def reward(self, res: StepResult) -> tuple[torch.Tensor, dict[str, float]]:
        """Training reward of a step (N,) and shaping means to log."""
        return res.reward, {}

    def aux_target(self, obs: Observation) -> torch.Tensor | None:
        return None

    def extra_loss(self):
        return None

    def before_collect(self, it: int) -> None:
        """Called before each collection (e.g. refresh online teacher data)."""

    def ppo_config(self, it: int, base: PPOConfig) -> PPOConfig:
        """The PPO settings of iteration ``it`` (e.g. an imitation-only warm start); ``base`` by default."""
        return base

    def after_update(self, it: int) -> dict[str, float]:
        return {}

    def log_columns(self) -> tuple[str, ...]:
        """Names of the shaping (``shape_*``) and update logs this method writes, for the CSV header."""
        return ()

    def state_dict(self) -> dict:
        return {}

    def load_state_dict(self, d: dict) -> None:
        pass
