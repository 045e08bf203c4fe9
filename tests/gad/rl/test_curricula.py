"""The curricula a run moves: the balance aid fades while falls are rare and gates the other two."""

from __future__ import annotations

import pytest

from gad.env import EnvConfig, H1Env
from gad.env.observations import PRIVILEGED_DIM
from gad.rl.curricula import Curricula
from gad.rl.method import Method
from gad.rl.networks import mlp_actor_critic
from gad.rl.run_config import IterationStats, RunConfig
from gad.rl.runner import OnPolicyRunner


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


def test_the_gait_clock_moves_from_its_start_rate_to_its_target_and_checkpoints_record_it(tmp_path):
    from dataclasses import replace

    from gad.checkpoint import load_checkpoint

    cfg = EnvConfig(num_envs=4)
    env = H1Env(replace(cfg, rewards=replace(cfg.rewards, step_rate_from=(3.0, 1.0), step_rate=(1.0, 0.5))))
    run = RunConfig(log_dir=str(tmp_path), clock_iterations=4, steps_per_env=8)
    r = OnPolicyRunner(env, mlp_actor_critic(PRIVILEGED_DIM, PRIVILEGED_DIM, 19, (16,)), Method(), run)
    r.it = 10  # a fine-tune: the clock moves from the iteration it starts at
    r.curricula.start(env, r.it)
    assert env.clock.step_rate == (3.0, 1.0)
    stats = IterationStats(episodes={}, falls=0)
    r.curricula.update(env, r.it, stats, lambda: None)  # after iteration 10: a quarter of the way
    assert env.clock.step_rate == pytest.approx((2.5, 0.875))
    assert load_checkpoint(r.save())["meta"]["gait_clock"]["step_rate"] == pytest.approx([2.5, 0.875])
    for it in range(11, 20):
        r.curricula.update(env, it, stats, lambda: None)
    assert env.clock.step_rate == pytest.approx((1.0, 0.5))  # there, and held
    resumed = Curricula(run)
    resumed.load_state_dict(r.curricula.state_dict())
    assert resumed.clock_start == 10


def test_resuming_a_teacher_on_another_clock_says_so(tmp_path, capsys):
    from dataclasses import replace

    from gad.rl.teacher import smoke_config, train_teacher

    cfg = smoke_config(str(tmp_path / "a"), envs=4, iterations=1)
    cadence = replace(cfg, env=replace(cfg.env, rewards=replace(cfg.env.rewards, step_rate=(1.0, 0.5))))
    train_teacher(cadence)
    train_teacher(smoke_config(str(tmp_path / "b"), envs=4, iterations=2), resume=str(tmp_path / "a" / "last.pt"))
    assert "acted on the gait clock" in capsys.readouterr().err
    train_teacher(
        replace(cadence, run=replace(cadence.run, iterations=2, log_dir=str(tmp_path / "c"))),
        resume=str(tmp_path / "a" / "last.pt"),
    )
    assert "acted on the gait clock" not in capsys.readouterr().err  # the same clock: nothing to say
