"""The privileged RL teacher: PPO on the paper's reward with a two-stage curriculum."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import torch

from gad.env import EnvConfig, H1Env
from gad.env.observations import PRIVILEGED_DIM
from gad.networks import ActorCritic, mlp_actor_critic
from gad.ppo import PPOConfig
from gad.runner import Method, OnPolicyRunner, RunConfig


@dataclass(frozen=True)
class TeacherConfig:
    """Teacher training: env, PPO, run."""

    env: EnvConfig = field(default_factory=EnvConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)
    run: RunConfig = field(default_factory=RunConfig)
    hidden: tuple[int, ...] = (256, 128, 64)
    """Actor and critic hidden sizes."""


def build_teacher(cfg: TeacherConfig) -> tuple[H1Env, ActorCritic]:
    env = H1Env(cfg.env)
    ac = mlp_actor_critic(PRIVILEGED_DIM, PRIVILEGED_DIM, 19, cfg.hidden)
    return env, ac


def train_teacher(cfg: TeacherConfig, resume: str | None = None) -> OnPolicyRunner:
    torch.manual_seed(cfg.run.seed)
    env, ac = build_teacher(cfg)
    runner = OnPolicyRunner(
        env, ac, Method(), cfg.run, cfg.ppo, meta={"kind": "teacher", "hidden": cfg.hidden, "env": repr(cfg.env)}
    )
    if resume:
        runner.load(resume)
    runner.learn()
    return runner


def load_teacher(path: str, hidden: tuple[int, ...] = (256, 128, 64)) -> ActorCritic:
    """A trained teacher's actor-critic (normalisers restored) for distillation and evaluation."""
    ck = torch.load(path, map_location="cpu", weights_only=False)
    hidden = tuple(ck.get("meta", {}).get("hidden", hidden))
    ac = mlp_actor_critic(PRIVILEGED_DIM, PRIVILEGED_DIM, 19, hidden)
    ac.load_state_dict(ck["model"])
    ac.eval()
    return ac


def smoke_config(log_dir: str, envs: int = 8, iterations: int = 2) -> TeacherConfig:
    """A tiny configuration for tests and demos."""
    return TeacherConfig(
        env=EnvConfig(num_envs=envs),
        run=replace(RunConfig(), iterations=iterations, steps_per_env=8, log_dir=log_dir, save_every=1),
    )
