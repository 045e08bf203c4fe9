"""The curricula a run moves: the balance aid fades while falls are rare and gates the other two."""

from __future__ import annotations

import pytest

from gad.env import EnvConfig, H1Env
from gad.env.observations import PRIVILEGED_DIM
from gad.rl.networks import mlp_actor_critic
from gad.rl.runner import IterationStats, Method, OnPolicyRunner, RunConfig


def test_adaptive_balance_aid_fades_while_falls_are_rare_and_gates_the_curricula(tmp_path):
    env = H1Env(EnvConfig(num_envs=4))
    ac = mlp_actor_critic(PRIVILEGED_DIM, PRIVILEGED_DIM, 19, (16,))
    run = RunConfig(
        log_dir=str(tmp_path), assist="adaptive", assist_step=0.1, assist_max_falls=0.5, stage2_iter=0, steps_per_env=24
    )
    r = OnPolicyRunner(env, ac, Method(), run)
    env.set_assist(1.0)
    full = {"length": [1000.0] * 4, "rew_tracking_lin_vel": [9.0] * 4, "rew_tracking_ang_vel": [9.0] * 4}
    r.curricula.update(env, r.it, IterationStats(episodes=dict(full), falls=0), lambda: None)
    assert env.assist_scale == pytest.approx(0.9) and env.stage == 1  # aided: no stage switch, no widening
    assert env.command_source.level_lin == 0
    r.curricula.update(env, r.it, IterationStats(episodes=dict(full), falls=10), lambda: None)  # many falls: the aid stays
    assert env.assist_scale == pytest.approx(0.9)
    for _ in range(12):
        r.it += 40
        r.curricula.update(env, r.it, IterationStats(episodes=dict(full), falls=0), lambda: None)
    assert env.assist_scale == 0.0 and env.stage == 2 and env.command_source.level_lin > 0
