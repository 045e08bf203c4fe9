"""Where an overlapped run collects (``RunConfig.collector``): a forked process trains what a thread does."""

from __future__ import annotations

from dataclasses import replace

import pytest
import torch

from gad.checkpoint import load_checkpoint
from gad.env import EnvConfig, H1Env
from gad.errors import TrainingError
from gad.rl.curricula import apply_settings, settings_of
from gad.rl.method import Method
from gad.rl.run_config import RunConfig
from gad.rl.teacher import smoke_config, train_teacher


def test_a_collector_process_trains_the_weights_a_collector_thread_does(tmp_path):
    """The balance aid fades every iteration here: the child's env is given each new strength."""
    runs, rngs, aids = [], [], []
    for collector in ("thread", "process"):
        cfg = smoke_config(str(tmp_path / collector), envs=4, iterations=4)
        runner = train_teacher(
            replace(cfg, run=replace(cfg.run, overlap=True, collector=collector, assist="linear", assist_iterations=8))
        )
        runs.append(runner.ac.state_dict())
        rngs.append(load_checkpoint(tmp_path / collector / "last.pt")["env_rng"])
        aids.append(runner.env.assist_scale)
    assert all(torch.equal(runs[0][k], runs[1][k]) for k in runs[0])
    assert rngs[0] == rngs[1]  # the checkpoint keeps the collecting env's random state
    assert 0.0 < aids[0] == aids[1] < 1.0


def test_curriculum_settings_carry_over_to_another_env():
    a, b = H1Env(EnvConfig(num_envs=2)), H1Env(EnvConfig(num_envs=2))
    a.set_stage(2, 0.25)
    a.set_assist(0.5)
    a.clock.step_rate = (1.0, 0.5)
    a.command_source.level_lin = 3  # type: ignore[attr-defined]
    apply_settings(b, settings_of(a))
    assert settings_of(b) == settings_of(a)
    assert (b.stage, b.stage2_scale, b.assist_scale, b.clock.step_rate) == (2, 0.25, 0.5, (1.0, 0.5))
    assert b.command_source.level_lin == 3  # type: ignore[attr-defined]


class _Failing(Method):
    def collection_reward(self, res):
        raise RuntimeError("no reward here")


def test_a_failure_in_the_collector_process_is_a_training_error(tmp_path):
    from gad.policy import teacher_network
    from gad.rl.runner import OnPolicyRunner

    env = H1Env(EnvConfig(num_envs=2))
    run = RunConfig(iterations=2, steps_per_env=4, log_dir=str(tmp_path), overlap=True, collector="process")
    runner = OnPolicyRunner(env, teacher_network((16,), 0.5), _Failing(), run)
    with pytest.raises(TrainingError, match="no reward here"):
        runner.learn()


def test_an_unknown_collector_or_one_without_overlap_is_refused():
    with pytest.raises(ValueError, match="collector"):
        RunConfig(collector="cluster", overlap=True)
    with pytest.raises(ValueError, match="overlap"):
        RunConfig(collector="process")


def test_a_collector_process_ends_when_the_learner_is_gone(tmp_path):
    """The child closes its copy of the learner's end of the pipe, so the learner's going ends the pipe."""
    from gad.policy import teacher_network
    from gad.rl.collector import ProcessCollector
    from gad.rl.runner import OnPolicyRunner

    run = RunConfig(iterations=2, steps_per_env=4, log_dir=str(tmp_path), overlap=True, collector="process")
    runner = OnPolicyRunner(H1Env(EnvConfig(num_envs=2)), teacher_network((16,), 0.5), Method(), run)
    collector = ProcessCollector(runner, torch.Generator().manual_seed(0))
    collector.conn.close()  # as a learner that died would leave it
    collector.proc.join(timeout=60)
    assert collector.proc.exitcode == 1


def test_only_a_method_that_reads_transitions_gets_them_back():
    from gad.distill.student import StudentMethod

    assert not Method().reads_transitions and not _Failing().reads_transitions
    assert object.__new__(StudentMethod).reads_transitions  # its discriminators' rewards are the learner's
