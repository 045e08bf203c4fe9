"""A policy carries the gait clock it was trained on into every env that runs it."""

from __future__ import annotations

from gad.env.config import EnvConfig
from gad.policy import Policy
from gad.rl.networks import mlp_actor_critic


def _policy(kind: str, meta: dict) -> Policy:
    return Policy(mlp_actor_critic(4, 4, 19, (8,)), kind, meta)


def test_a_teacher_runs_on_its_own_clock():
    clock = {"cycle_time": 0.8, "step_rate": [1.0, 0.5]}
    cfg = _policy("teacher", {"action_reference": True, "gait_clock": clock}).env_config(EnvConfig(num_envs=3))
    assert cfg.rewards.step_rate == (1.0, 0.5) and cfg.action_reference and cfg.num_envs == 3


def test_a_policy_without_a_recorded_clock_keeps_the_default_one():
    cfg = _policy("teacher", {"action_reference": True}).env_config(EnvConfig())
    assert cfg.rewards.step_rate == EnvConfig().rewards.step_rate and cfg.rewards.cycle_time == 0.8


def test_a_student_takes_its_teachers_clock_but_not_its_action_convention():
    meta = {"method": "gad", "gait_clock": {"cycle_time": 0.7, "step_rate": [1.2, 0.4]}}
    cfg = _policy("student", meta).env_config(EnvConfig())
    assert cfg.rewards.step_rate == (1.2, 0.4) and cfg.rewards.cycle_time == 0.7 and not cfg.action_reference
