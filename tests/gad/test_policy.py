"""A policy carries the gait clock it was trained on into every env that runs it; a clocked student reads it."""

from __future__ import annotations

import numpy as np
import torch

from gad.env.config import EnvConfig
from gad.env.observations import PRIVILEGED_DIM, STUDENT_DIM, Observation, clock_features
from gad.policy import Policy, student_network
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


def _obs(n: int, dim: int, history: int, phase: float) -> Observation:
    g = torch.Generator().manual_seed(0)
    clock = torch.as_tensor(clock_features(np.full(n, phase)), dtype=torch.float32)
    return Observation(torch.randn(n, dim, generator=g), torch.randn(n, history * dim, generator=g),
                       torch.randn(n, PRIVILEGED_DIM, generator=g), torch.randn(n, 3, generator=g), clock)  # fmt: skip


def test_a_clocked_student_reads_the_gait_clock_and_a_plain_one_does_not():
    torch.manual_seed(0)
    plain = Policy(student_network(2), "student", {"history": 2})
    clocked = Policy(student_network(2, clock=True), "student", {"history": 2, "clock_obs": True})
    a, b = _obs(3, STUDENT_DIM, 2, 0.1), _obs(3, STUDENT_DIM, 2, 0.6)
    assert clocked.inputs(a).shape == (3, 3 * STUDENT_DIM + 5) and plain.inputs(a).shape == (3, 3 * STUDENT_DIM + 3)
    assert torch.equal(clocked.inputs(a)[:, -2:], a.clock)
    assert np.abs(clocked.act(a) - clocked.act(b)).max() > 1e-4  # the same observation at another phase
    assert np.array_equal(plain.act(a), plain.act(b))
