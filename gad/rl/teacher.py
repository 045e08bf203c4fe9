"""The privileged RL teacher: PPO on the paper's reward with a two-stage curriculum."""

from __future__ import annotations

import sys
from dataclasses import asdict, dataclass, field, replace

import torch

from gad.checkpoint import load_checkpoint
from gad.env import EnvConfig, H1Env
from gad.policy import TEACHER_HIDDEN, teacher_network
from gad.rl.method import Method
from gad.rl.networks import ActorCritic
from gad.rl.ppo import PPOConfig
from gad.rl.run_config import RunConfig
from gad.rl.runner import OnPolicyRunner
from motionkit.robot.h1 import per_joint


@dataclass(frozen=True)
class TeacherConfig:
    """Teacher training: env, PPO, run, network."""

    env: EnvConfig = field(default_factory=lambda: EnvConfig(action_reference=True))
    """The task; the teacher acts around the gait reference pose (``action_reference``)."""
    ppo: PPOConfig = field(default_factory=PPOConfig)
    """The PPO update."""
    run: RunConfig = field(default_factory=lambda: RunConfig(assist="adaptive"))
    """Length, curricula and checkpoints; the balance aid fades as the teacher learns to stand (``adaptive``)."""
    hidden: tuple[int, ...] = TEACHER_HIDDEN
    """Actor and critic hidden sizes."""
    init_std: dict[str, float] = field(
        default_factory=lambda: {"hip": 0.6, "knee": 0.6, "ankle": 0.5, "torso": 0.2, "shoulder": 0.3, "elbow": 0.3}
    )
    """Initial action std per joint kind: the legs explore, the trunk and arms less (their random motion
    is the largest early penalty and does not help walking)."""


def build_teacher(cfg: TeacherConfig) -> tuple[H1Env, ActorCritic]:
    env = H1Env(cfg.env)
    ac = teacher_network(cfg.hidden, per_joint(cfg.init_std))
    return env, ac


def train_teacher(cfg: TeacherConfig, resume: str | None = None) -> OnPolicyRunner:
    torch.manual_seed(cfg.run.seed)
    env, ac = build_teacher(cfg)
    meta = {
        "kind": "teacher",
        "hidden": list(cfg.hidden),
        "action_reference": cfg.env.action_reference,
        "env": repr(cfg.env),
        "run": asdict(cfg.run),
        "ppo": repr(cfg.ppo),
    }
    runner = OnPolicyRunner(env, ac, Method(), cfg.run, cfg.ppo, meta=meta, config=cfg)
    if resume:
        runner.load(resume)
        was = load_checkpoint(resume)["meta"].get("gait_clock")
        if was and cfg.run.clock_iterations == 0 and was != env.clock.record():
            print(f"note: {resume} acted on the gait clock {was}; this run uses {env.clock.record()}", file=sys.stderr)
    runner.learn()
    return runner


def smoke_config(log_dir: str, envs: int = 8, iterations: int = 2) -> TeacherConfig:
    """A tiny configuration for tests and demos."""
    return TeacherConfig(
        env=EnvConfig(num_envs=envs),
        run=replace(RunConfig(), iterations=iterations, steps_per_env=8, log_dir=log_dir, save_every=1),
    )
