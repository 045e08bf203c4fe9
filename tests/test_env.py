"""The H1 environment: observation layouts, rewards by hand, resets, AMP pairs, determinism."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from gad.env import EnvConfig, H1Env
from gad.env.config import RewardConfig
from gad.env.observations import PRIVILEGED_DIM, PRIVILEGED_LAYOUT, STUDENT_DIM, STUDENT_LAYOUT
from gad.env.rewards import TERMS, StepData, active_weights, compute_rewards
from motionkit.features import AMP_DIM


def _data(n=3, **kw) -> StepData:
    z = lambda *s: np.zeros((n, *s))
    base = dict(
        command=z(3),
        lin_vel_b=z(3),
        ang_vel_b=z(3),
        lin_vel_h=z(3),
        ang_vel_w=z(3),
        projected_gravity=np.tile([0, 0, -1.0], (n, 1)),
        roll_pitch=z(2),
        base_height=np.full(n, 1.0),
        feet_z=z(2),
        feet_vel_xy=z(2, 2),
        feet_y_h=np.tile([0.2, -0.2], (n, 1)),
        contact=np.ones((n, 2), bool),
        contact_force=np.full((n, 2), 250.0),
        first_contact=np.zeros((n, 2), bool),
        air_time=z(2),
        stance_mask=np.ones((n, 2)),
        q=z(19),
        qd=z(19),
        qdd=z(19),
        q_default=np.zeros(19),
        q_ref=z(19),
        q_limits=np.tile([-1.0, 1.0], (19, 1)),
        tau=z(19),
        tau_last=z(19),
        tau_last2=z(19),
        action=z(19),
        action_last=z(19),
        action_last2=z(19),
        fell=np.zeros(n, bool),
    )
    base.update(kw)
    return StepData(**base)


def test_reward_terms_by_hand():
    c = RewardConfig()
    d = _data(
        command=np.array([[1.0, 0.0, 0.5]] * 3), lin_vel_h=np.array([[0.8, 0.1, 0.0]] * 3), ang_vel_w=np.array([[0, 0, 0.2]] * 3)
    )
    e2 = 0.2**2 + 0.1**2
    np.testing.assert_allclose(TERMS["tracking_lin_vel"](d, c), np.exp(-e2 / 0.1))
    np.testing.assert_allclose(TERMS["tracking_ang_vel"](d, c), np.exp(-(0.3**2) / 0.1))
    d2 = _data(action=np.ones((3, 19)), action_last=np.zeros((3, 19)), action_last2=np.ones((3, 19)))
    np.testing.assert_allclose(TERMS["action_rate"](d2, c), 19.0)
    np.testing.assert_allclose(TERMS["action_smoothness"](d2, c), 19 * (1 - 0 + 1) ** 2)
    d3 = _data(contact_force=np.array([[600.0, 100.0]] * 3))
    np.testing.assert_allclose(TERMS["feet_contact_forces"](d3, c), 50.0)
    d4 = _data(base_height=np.full(3, 1.0), feet_z=np.full((3, 2), 0.02))
    np.testing.assert_allclose(TERMS["base_height"](d4, c), np.exp(-100 * 0.0))
    d5 = _data(fell=np.array([True, False, False]))
    total, terms = compute_rewards(d5, c, stage=1, dt=0.02)
    assert terms["termination"][0] == pytest.approx(-1000 * 0.02) and terms["termination"][1] == 0
    assert set(terms) == set(active_weights(c, 1))
    assert set(active_weights(c, 2)) > set(active_weights(c, 1))
    half = active_weights(c, 2, stage2_scale=0.5)
    assert half["track_vel_hard"] == pytest.approx(25.0) and half["tracking_lin_vel"] == pytest.approx(10.0)
    rest = sum(v for k, v in terms.items() if k != "termination")
    np.testing.assert_allclose(total, np.maximum(rest, 0.0) + terms["termination"])
    import dataclasses

    raw, _ = compute_rewards(d5, dataclasses.replace(c, only_positive_rewards=False), stage=1, dt=0.02)
    np.testing.assert_allclose(raw, np.sum(list(terms.values()), axis=0))


def test_observation_layouts_and_history():
    env = H1Env(EnvConfig(num_envs=4, history=3))
    o = env.obs
    assert STUDENT_DIM == sum(n for _, n in STUDENT_LAYOUT) == 65
    assert PRIVILEGED_DIM == sum(n for _, n in PRIVILEGED_LAYOUT)
    assert (
        o["student"].shape == (4, 65)
        and o["student_history"].shape == (4, 3 * 65)
        and o["privileged"].shape == (4, PRIVILEGED_DIM)
    )
    r = env.step(np.zeros((4, 19)))
    h = r.obs["student_history"].reshape(4, 3, 65)
    assert torch.allclose(h[:, -1], r.obs["student"])
    r2 = env.step(np.zeros((4, 19)))
    h2 = r2.obs["student_history"].reshape(4, 3, 65)
    assert torch.allclose(h2[:, -2], h[:, -1])


def test_amp_pairs_never_straddle_a_reset():
    env = H1Env(EnvConfig(num_envs=8, seed=1))
    seen_done = False
    for _ in range(150):
        s_before = torch.as_tensor(env.amp_features(), dtype=torch.float32)
        r = env.step(np.random.default_rng(0).uniform(-1, 1, (8, 19)))
        assert r.amp_s.shape == (8, AMP_DIM)
        assert torch.allclose(r.amp_s, s_before)
        if r.done.any():
            seen_done = True
            k = int(torch.nonzero(r.done)[0])
            after = env.amp_features()[k]
            # the pair ends in the pre-reset state; the env now holds a fresh standing state
            assert not np.allclose(r.amp_s_next[k].numpy(), after, atol=1e-4)
            assert abs(after[-1] - env.cfg.init_height) < 1e-6
    assert seen_done


def test_timeouts_are_flagged_separately():
    env = H1Env(EnvConfig(num_envs=2, episode_steps=5, seed=0))
    for _ in range(5):
        r = env.step(np.zeros((2, 19)))
    assert r.done.all() and r.timeout.all()


def test_same_seed_same_first_iterations(tmp_path):
    from gad.teacher import smoke_config, train_teacher

    logs = []
    for k in range(2):
        cfg = smoke_config(str(tmp_path / f"r{k}"), envs=4, iterations=2)
        train_teacher(cfg)
        logs.append((tmp_path / f"r{k}" / "log.csv").read_text().splitlines())
    strip = lambda lines: [",".join(c for j, c in enumerate(row.split(",")) if j not in _timing_cols(lines[0])) for row in lines]
    assert strip(logs[0]) == strip(logs[1])


def _timing_cols(header: str) -> set[int]:
    return {j for j, n in enumerate(header.split(",")) if n in ("collect_s", "update_s", "steps_per_s")}


def test_teacher_smoke_and_resume(tmp_path):
    from gad.teacher import smoke_config, train_teacher

    cfg = smoke_config(str(tmp_path / "t"), envs=4, iterations=2)
    train_teacher(cfg)
    import dataclasses

    cfg2 = dataclasses.replace(cfg, run=dataclasses.replace(cfg.run, iterations=3))
    runner = train_teacher(cfg2, resume=str(tmp_path / "t" / "last.pt"))
    assert runner.it == 3
    rows = (tmp_path / "t" / "log.csv").read_text().splitlines()
    assert len(rows) == 1 + 3
