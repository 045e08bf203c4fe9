"""Students with collection beside the update: the reward splits exactly, the warm-start schedule is kept."""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest
import torch

from gad.distill.student import StudentConfig, train_student
from gad.distill.teacher_data import TeacherDataConfig
from gad.env import EnvConfig
from gad.env.records import Transition
from gad.rl.ppo import PPO
from gad.rl.run_config import RunConfig
from gad.rl.runner import OnPolicyRunner


@pytest.fixture(scope="module")
def teacher(tmp_path_factory):
    from gad.rl.teacher import smoke_config, train_teacher

    root = tmp_path_factory.mktemp("teacher")
    train_teacher(smoke_config(str(root), envs=4, iterations=1))
    return str(root / "last.pt")


def _cfg(log_dir, method: str = "gad", iterations: int = 1, overlap: bool = False, **kw) -> StudentConfig:
    cfg = StudentConfig(
        method=method,
        env=EnvConfig(num_envs=4),
        run=RunConfig(iterations=iterations, steps_per_env=8, log_dir=str(log_dir), stage2="never", overlap=overlap),
        teacher_data=TeacherDataConfig(num_envs=4, steps_per_iter=8, prefill_steps=10, warmup_s=0.05),
        clips=("slow", "fast"),
        **kw,
    )
    small = {"batch_size": 16, "hidden": (32,)}
    return dataclasses.replace(
        cfg, disc=dataclasses.replace(cfg.disc, **small), dataset_disc=dataclasses.replace(cfg.dataset_disc, **small)
    )


@pytest.mark.parametrize("method", ["gad", "sd-full", "dagger-style"])
def test_the_reward_is_the_collectors_part_plus_the_learners(method, teacher, two_style_dataset, tmp_path):
    runner = train_student(_cfg(tmp_path, method), teacher=teacher, dataset=str(two_style_dataset))
    m, env = runner.method, runner.env
    res = env.step(np.random.default_rng(0).uniform(-1, 1, (env.n, 19)))
    whole, logs = m.reward(res)
    task, task_logs = m.collection_reward(res)
    style, style_logs = m.learner_reward([Transition(res.amp_s, res.amp_s_next, res.info.command)])
    assert style is not None and style.shape == (1, env.n)
    torch.testing.assert_close(task + style[0], whole)
    assert logs == {**task_logs, **style_logs}
    if m.spec.rl:
        assert float(style.abs().sum()) > 0  # the discriminators pay (something) in the learner's part
    else:
        assert float(whole.abs().sum()) == 0  # imitation only: no RL signal in either part


def test_overlapped_students_keep_the_warm_start_schedule(teacher, two_style_dataset, tmp_path, monkeypatch):
    seen: list[tuple[float, bool]] = []
    acting_std: list[float] = []
    update, collect = PPO.update, OnPolicyRunner.collect

    def recording_collect(self, ac=None, *a):
        acting_std.append(float((ac if ac is not None else self.ac).log_std.detach().exp().mean()))
        return collect(self, ac, *a)

    def recording(self, st, last_v, extra_loss=None, progress=None):
        seen.append((self.cfg.policy_coef, extra_loss is not None))
        return update(self, st, last_v, extra_loss, progress)

    monkeypatch.setattr(PPO, "update", recording)
    monkeypatch.setattr(OnPolicyRunner, "collect", recording_collect)
    kw = {"warmstart_iters": 2, "warmstart_fade": 2, "iterations": 6}
    schedules, bc, stds = [], [], []
    for overlap in (False, True):
        seen.clear()
        acting_std.clear()
        train_student(_cfg(tmp_path / str(overlap), overlap=overlap, **kw), teacher=teacher, dataset=str(two_style_dataset))
        schedules.append(list(seen))
        stds.append(list(acting_std))
        log = (tmp_path / str(overlap) / "log.csv").read_text().splitlines()
        col = log[0].split(",").index("bc_coef")
        bc.append([float(row.split(",")[col]) for row in log[1:]])
    assert schedules[0] == schedules[1]
    assert [p for p, _ in schedules[1]] == [0.0, 0.0, 1.0, 1.0, 1.0, 1.0]  # imitation only during the warm start
    assert bc[0] == bc[1] and bc[1][0] > 0 and bc[1][-1] == 0.0  # the fade, then the anchor
    assert stds[1][:3] == pytest.approx(stds[0][:3])  # the warm start's collections act with its std from the first


def test_a_multi_critic_student_keeps_each_reward_source_in_its_own_value_head(teacher, two_style_dataset, tmp_path):
    from gad.policy import load_student

    runner = train_student(_cfg(tmp_path, "gad", multi_critic=True), teacher=teacher, dataset=str(two_style_dataset))
    m, env, ac = runner.method, runner.env, runner.ac
    assert ac.value_heads == 3 and runner.ppo_cfg.advantage_weights == (1.0, m.cfg.w_teacher, m.cfg.w_dataset)
    res = env.step(np.random.default_rng(0).uniform(-1, 1, (env.n, 19)))
    heads, logs = m.reward(res)
    assert heads.shape == (env.n, 3)
    task, _ = m.collection_reward(res)
    torch.testing.assert_close(heads[:, 0], task)  # the task's column, then each discriminator's own reward
    assert float(heads[:, 1].mean()) == pytest.approx(logs["r_teacher"]) and float(heads[:, 2].mean()) == pytest.approx(
        logs["r_dataset"]
    )
    obs = env.obs
    assert ac.value(m.critic_obs(obs)).shape == (env.n, 3)
    loaded, meta = load_student(str(tmp_path / "last.pt"))
    assert loaded.value_heads == 3 and meta["value_heads"] == 3
    with pytest.raises(Exception, match="without --overlap"):
        train_student(
            _cfg(tmp_path / "o", "gad", overlap=True, multi_critic=True), teacher=teacher, dataset=str(two_style_dataset)
        )


def test_a_student_collected_in_a_process_trains_as_one_collected_on_a_thread(teacher, two_style_dataset, tmp_path):
    """Through the warm start and the fade (the collector process follows the imitation schedule it is sent)."""
    weights = []
    for collector in ("thread", "process"):
        cfg = _cfg(tmp_path / collector, overlap=True, warmstart_iters=2, warmstart_fade=2, iterations=5)
        cfg = dataclasses.replace(cfg, run=dataclasses.replace(cfg.run, collector=collector))
        weights.append(train_student(cfg, teacher=teacher, dataset=str(two_style_dataset)).ac.state_dict())
    assert all(torch.equal(weights[0][k], weights[1][k]) for k in weights[0])


@pytest.mark.parametrize("method", ["gad", "sd-full"])
def test_discriminators_updated_in_the_collector_process_train_the_same_student(
    method, teacher, two_style_dataset, tmp_path, monkeypatch
):
    """``run.collector_updates``: the teacher stream, the discriminators and their rewards in the child give the
    weights, discriminators and optimiser states of the learner-side schedule, bit for bit, and every checkpoint
    (kept ones, the stage switch's and the last) holds the child's discriminators."""
    from gad.distill.discriminator import Discriminator

    update, steps = Discriminator.update, tmp_path / "steps.txt"

    def recording(self, *a):
        with steps.open("a") as f:
            f.write(f"{os.getpid()}\n")
        return update(self, *a)

    monkeypatch.setattr(Discriminator, "update", recording)
    runs, logs, where = [], [], []
    for updates in (False, True):
        steps.write_text("")
        cfg = _cfg(tmp_path / str(updates), method, overlap=True, warmstart_iters=1, warmstart_fade=1, iterations=5)
        run = dataclasses.replace(
            cfg.run, collector="process", collector_updates=updates, keep_every=2, stage2="iteration", stage2_iter=3
        )
        runner = train_student(dataclasses.replace(cfg, run=run), teacher=teacher, dataset=str(two_style_dataset))
        assert runner.method.side == "both"
        saves = [torch.load(tmp_path / str(updates) / f) for f in ("last.pt", "model_2.pt", "model_4.pt", "stage1_last.pt")]
        runs.append((runner.ac.state_dict(), runner.method.state_dict(), saves))
        log = (tmp_path / str(updates) / "log.csv").read_text().splitlines()
        logs.append({k: v for k, v in zip(log[0].split(","), log[-1].split(","), strict=True)})
        where.append(steps.read_text().split())
    assert len(where[0]) == len(where[1]) > 0
    assert set(where[0]) == {str(os.getpid())} and str(os.getpid()) not in where[1]  # the learner's, then the child's
    (w0, m0, ck0), (w1, m1, ck1) = runs
    assert all(torch.equal(w0[k], w1[k]) for k in w0)
    flat = lambda d: dict(_leaves(d))
    a, b = flat(m0), flat(m1)
    assert a.keys() == b.keys() and len(a) > 4
    assert all(torch.equal(a[k], b[k]) if torch.is_tensor(a[k]) else a[k] == b[k] for k in a)
    for s0, s1 in zip(ck0, ck1, strict=True):
        c0, c1 = flat(s0["method"]), flat(s1["method"])
        assert c0.keys() == a.keys() and all(torch.equal(c0[k], c1[k]) if torch.is_tensor(c0[k]) else c0[k] == c1[k] for k in c0)
    step = next(k for k in a if k.endswith("opt.state.0.step"))  # a discriminator's optimiser steps so far
    assert flat(ck0[1]["method"])[step] < flat(ck0[2]["method"])[step] < a[step]  # model_2, model_4, the end
    paid = [k for k in logs[0] if k.startswith("shape_r_")]
    assert len(paid) >= 2 and all(logs[0][k] == logs[1][k] for k in paid)  # the rewards the child paid are the learner's
    with pytest.raises(ValueError, match="collector=process"):
        RunConfig(overlap=True, collector_updates=True)


def _leaves(d, prefix=""):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _leaves(v, f"{prefix}{k}.")
        elif isinstance(v, list):
            for i, x in enumerate(v):
                yield from _leaves(x, f"{prefix}{k}.{i}.") if isinstance(x, dict) else [(f"{prefix}{k}.{i}", x)]
        else:
            yield f"{prefix}{k}", v


def test_a_non_finite_discriminator_step_in_the_collector_process_stops_the_run_before_a_save(
    teacher, two_style_dataset, tmp_path, monkeypatch
):
    from gad.distill.discriminator import Discriminator
    from gad.errors import TrainingError

    update = Discriminator.update
    monkeypatch.setattr(Discriminator, "update", lambda self, *a: {**update(self, *a), "total": float("nan")})
    for updates in (False, True):
        cfg = _cfg(tmp_path / str(updates), overlap=True, warmstart_iters=1, warmstart_fade=1, iterations=4)
        run = dataclasses.replace(cfg.run, collector="process", collector_updates=updates, save_every=1)
        with pytest.raises(TrainingError, match="non-finite d_teacher_total"):
            train_student(dataclasses.replace(cfg, run=run), teacher=teacher, dataset=str(two_style_dataset))
        assert not (tmp_path / str(updates) / "last.pt").exists()
