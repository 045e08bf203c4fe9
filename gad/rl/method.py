"""The hooks a training method plugs into :class:`gad.rl.runner.OnPolicyRunner` (the teacher's PPO uses the defaults;
:class:`gad.distill.student.StudentMethod` shapes rewards, adds discriminators and imitation losses)."""

from __future__ import annotations

import torch

from gad.env.h1_env import StepResult, Transition
from gad.env.observations import Observation
from gad.rl.ppo import PPOConfig


class Method:
    """Hooks a training method plugs into the runner; the default is plain PPO on env rewards."""

    concurrent_collection = True
    """``collection_reward`` and ``aux_target`` read nothing the updates change, so the next collection may run
    beside the update (``RunConfig.overlap``); what does read them goes to ``learner_reward``."""

    side = "both"
    """Where this copy of the method runs its own updates (``collector_update``): ``both`` (here: the default),
    ``learner`` (the learner's copy, with ``RunConfig.collector_updates``: the collector process runs them) or
    ``collector`` (that process's copy)."""

    def actor_obs(self, obs: Observation) -> torch.Tensor:
        return obs.privileged

    def critic_obs(self, obs: Observation) -> torch.Tensor:
        return obs.privileged

    def reward(self, res: StepResult) -> tuple[torch.Tensor, dict[str, float]]:
        """Training reward of a step (N,) and shaping means to log."""
        return res.reward, {}

    def collection_reward(self, res: StepResult) -> tuple[torch.Tensor, dict[str, float]]:
        """With ``RunConfig.overlap``: the part of ``reward`` the collector computes beside the update."""
        return self.reward(res)

    @property
    def reads_transitions(self) -> bool:
        """``learner_reward`` reads the AMP transitions (a collector process sends them back only then)."""
        return type(self).learner_reward is not Method.learner_reward

    def learner_reward(self, transitions: list[Transition]) -> tuple[torch.Tensor | None, dict[str, float]]:
        """With ``RunConfig.overlap``: the rest of ``reward`` (T, N) for a collection's AMP transitions, computed
        by the learner before its update (e.g. from the discriminators it trains), and its shaping means."""
        return None, {}

    def aux_target(self, obs: Observation) -> torch.Tensor | None:
        return None

    def extra_loss(self, it: int | None = None):
        """The auxiliary actor loss of the update on iteration ``it``'s collection (None: the current one)."""
        return None

    def before_collect(self, it: int) -> None:
        """Called before each collection (e.g. refresh online teacher data)."""

    def ppo_config(self, it: int, base: PPOConfig) -> PPOConfig:
        """The PPO settings of iteration ``it`` (e.g. an imitation-only warm start); ``base`` by default."""
        return base

    def after_update(self, it: int) -> dict[str, float]:
        return {}

    def forked(self) -> None:
        """In a forked collector process, before its first collection: start again what a fork does not copy (the
        threads of a simulator the method owns)."""

    def collector_update(self, weights: dict[str, torch.Tensor] | None) -> dict[str, float]:
        """With ``RunConfig.collector_updates``, in the collector process before each of its collections but the first:
        the method's own updates, which read nothing of the learner's but the behaviour ``weights`` (a student's
        teacher stream and discriminators, which ``before_collect`` and ``after_update`` run otherwise); their logs.
        The process then computes ``learner_reward`` itself. ``weights`` None: the run's last update, which no
        collection follows (``after_update``'s part only)."""
        return {}

    def log_columns(self) -> tuple[str, ...]:
        """Names of the shaping (``shape_*``) and update logs this method writes, for the CSV header."""
        return ()

    def collector_state(self) -> dict:
        """What ``collection_reward`` and ``aux_target`` read of this method that its learner side moves (a collector
        process is given it before each collection); plain values."""
        return {}

    def load_collector_state(self, d: dict) -> None:
        """Take a :meth:`collector_state`."""

    def state_dict(self) -> dict:
        return {}

    def load_state_dict(self, d: dict) -> None:
        pass
