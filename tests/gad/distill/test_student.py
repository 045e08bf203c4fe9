"""Discriminators by hand, gradient penalty on real samples only, and a smoke iteration of every method."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from gad.distill.discriminator import DiscConfig, Discriminator, lsq_loss, style_reward
from motionkit.data.features import AMP_DIM


def test_lsq_loss_and_reward_by_hand():
    d_real = torch.tensor([1.0, 0.0])
    d_fake = torch.tensor([-1.0, 1.0])
    # real: (0^2 + 1^2)/2 = 0.5 ; fake: (0^2 + 2^2)/2 = 2
    assert float(lsq_loss(d_real, d_fake)) == pytest.approx(2.5)
    r = style_reward(torch.tensor([1.0, -1.0, 0.0, 5.0]))
    assert r.tolist() == pytest.approx([1.0, 0.0, 0.75, 0.0])


def test_gradient_penalty_uses_real_samples_only():
    torch.manual_seed(0)
    d = Discriminator(DiscConfig(hidden=(16,)))
    real = (torch.randn(8, AMP_DIM), torch.randn(8, AMP_DIM), None)
    fake = (torch.randn(8, AMP_DIM) * 10, torch.randn(8, AMP_DIM) * 10, None)
    out = d.loss(real, fake)
    assert float(out["d_real"]) == pytest.approx(float(d(*real[:2]).mean()), rel=1e-6)  # one pass scores and penalises
    assert float(out["d_fake"]) == pytest.approx(float(d(*fake[:2]).mean()), rel=1e-6)
    assert float(out["gp"].detach()) == pytest.approx(float(d.gradient_penalty(real[0], real[1]).detach()), rel=1e-6)
    assert float(out["gp"].detach()) != pytest.approx(float(d.gradient_penalty(fake[0], fake[1]).detach()), rel=1e-3)
    # hand check: biases push every trunk unit into ELU's linear part, so D(a, b) = w2 . (W1 [a, b] + b1) + b2
    # is linear in the normalised inputs and ||grad D||^2 = ||W1^T w2||^2 for every sample
    lin = Discriminator(DiscConfig(hidden=(4,)))
    g = torch.Generator().manual_seed(3)
    with torch.no_grad():
        w1 = 0.1 * torch.randn(4, 2 * AMP_DIM, generator=g)
        w2 = torch.randn(1, 4, generator=g)
        lin.trunk[0].weight.copy_(w1)
        lin.trunk[0].bias.fill_(100.0)
        lin.out.weight.copy_(w2)
    expected = float((w1.T @ w2.T).pow(2).sum())
    got = float(lin.gradient_penalty(*real[:2]).detach())
    assert expected > 0.1 and got == pytest.approx(expected, rel=1e-5)


def test_discriminator_separates_two_distributions():
    torch.manual_seed(1)
    d = Discriminator(DiscConfig(hidden=(64, 32), lr=1e-3, grad_penalty=0.1))
    mu = torch.zeros(AMP_DIM)
    mu[0] = 2.0
    for _ in range(300):
        real = (torch.randn(128, AMP_DIM) + mu, torch.randn(128, AMP_DIM) + mu, None)
        fake = (torch.randn(128, AMP_DIM) - mu, torch.randn(128, AMP_DIM) - mu, None)
        d.update(real, fake)
    with torch.no_grad():
        real = d(torch.randn(256, AMP_DIM) + mu, torch.randn(256, AMP_DIM) + mu).mean()
        fake = d(torch.randn(256, AMP_DIM) - mu, torch.randn(256, AMP_DIM) - mu).mean()
    assert real > 0.5 and fake < -0.5


@pytest.fixture(scope="module")
def tiny_assets(tmp_path_factory, two_style_dataset):
    """A 2-iteration teacher (on a cadence gait clock) and a tiny synthetic dataset."""
    import dataclasses

    from gad.rl.teacher import smoke_config, train_teacher

    root = tmp_path_factory.mktemp("assets")
    cfg = smoke_config(str(root / "teacher"), envs=4, iterations=1)
    clocked = dataclasses.replace(cfg.env, rewards=dataclasses.replace(cfg.env.rewards, step_rate=(1.0, 0.5)))
    train_teacher(dataclasses.replace(cfg, env=clocked))
    return root / "teacher" / "last.pt", two_style_dataset


@pytest.mark.parametrize("method", ["gad", "gad-sd", "dagger", "sd-motion", "sd-full", "dagger-style"])
def test_each_method_runs_a_smoke_iteration(method, tiny_assets, tmp_path):
    import dataclasses

    from gad.distill.student import StudentConfig, train_student
    from gad.distill.teacher_data import TeacherDataConfig
    from gad.env import EnvConfig
    from gad.policy import load_student
    from gad.rl.run_config import RunConfig

    teacher, ds = tiny_assets
    cfg = StudentConfig(
        method=method,
        env=EnvConfig(num_envs=4),
        run=RunConfig(iterations=2, steps_per_env=8, log_dir=str(tmp_path), stage2="never"),
        teacher_data=TeacherDataConfig(num_envs=4, steps_per_iter=8, prefill_steps=10, warmup_s=0.05),
        clips=("slow", "fast"),
    )
    small = {"batch_size": 16, "hidden": (32,)}
    cfg = dataclasses.replace(
        cfg, disc=dataclasses.replace(cfg.disc, **small), dataset_disc=dataclasses.replace(cfg.dataset_disc, **small)
    )
    runner = train_student(cfg, teacher=str(teacher), dataset=str(ds))
    ac, meta = load_student(str(tmp_path / "last.pt"))
    assert meta["method"] == method
    assert meta["gait_clock"]["step_rate"] == [1.0, 0.5]  # the student ran, and records, its teacher's clock
    assert runner.env.clock.step_rate == (1.0, 0.5)
    imitation_only = method in ("dagger", "dagger-style")  # they copy the teacher throughout: nothing held
    assert (len(runner.method.hold_joints) == 0) == imitation_only
    recorded = json.loads((tmp_path / "config.json").read_text())["config"]  # the whole resolved config
    assert recorded["method"] == method and recorded["hold_joints"] == list(cfg.hold_joints)
    assert recorded["dataset_disc"]["batch_size"] == 16
    header = (tmp_path / "log.csv").read_text().splitlines()[0].split(",")
    expected = {
        "gad": {"teacher", "dataset"},
        "gad-sd": {"teacher"},
        "sd-motion": {"dataset"},
        "sd-full": {"full"},
        "dagger-style": {"dataset"},
        "dagger": set(),
    }[method]
    got = {c.removeprefix("shape_r_") for c in header if c.startswith("shape_r_") and c != "shape_r_task"}
    assert got == expected
    assert all(f"d_{name}_total" in header for name in expected)


def test_evaluation_metrics_shape(tiny_assets):
    from gad.metrics.evaluation import evaluate_policy
    from gad.policy import load_policy

    teacher, _ = tiny_assets
    r, rec = evaluate_policy(load_policy(str(teacher)), episodes=2, max_steps=20, record_env=0)
    assert 0 <= r.lin_track <= 10 and 0 <= r.ang_track <= 10 and 1 <= r.survival <= 20
    assert rec is not None and rec["qpos"].shape[1] == 26


def _tiny_gad(tmp_path, iterations: int, **kw):
    """A GAD student config small enough for a test: 4 envs, 8 steps per iteration, a 4-env teacher stream."""
    from gad.distill.student import StudentConfig
    from gad.distill.teacher_data import TeacherDataConfig
    from gad.env import EnvConfig
    from gad.rl.run_config import RunConfig

    return StudentConfig(
        method="gad",
        env=EnvConfig(num_envs=4),
        run=RunConfig(iterations=iterations, steps_per_env=8, log_dir=str(tmp_path), stage2="never"),
        teacher_data=TeacherDataConfig(num_envs=4, steps_per_iter=8, prefill_steps=10, warmup_s=0.05),
        clips=("slow", "fast"),
        **kw,
    )


def test_dagger_warm_start_imitates_then_hands_over_to_rl_with_a_fading_imitation_loss(tiny_assets, tmp_path):
    import csv
    import dataclasses

    from gad.distill.student import train_student
    from gad.rl.ppo import PPOConfig

    teacher, ds = tiny_assets
    cfg = _tiny_gad(
        tmp_path,
        6,
        warmstart_iters=2,
        warmstart_fade=2,
        warmstart_lr=7e-4,
        dagger_std=0.05,
        handover_std=0.2,
        handover_std_posture=0.2,
        rl_lr=0.0,
        ppo=PPOConfig(lr=1e-6, lr_bounds=(1e-8, 1e-2)),
    )
    cfg = dataclasses.replace(cfg, disc=dataclasses.replace(cfg.disc, batch_size=16, hidden=(32,)))
    train_student(cfg, teacher=str(teacher), dataset=str(ds))
    rows = list(csv.DictReader((tmp_path / "log.csv").open()))
    bc = [float(r["bc_coef"]) for r in rows]
    assert bc == [1.0, 1.0, 1.0, 0.5, 0.0, 0.0]
    std = [float(r["action_std"]) for r in rows]
    lr = [float(r["lr"]) for r in rows]
    # warm start: fixed rate, the DAgger std untouched by the (imitation-only) update
    assert lr[:2] == [7e-4, 7e-4] and std[:2] == pytest.approx([0.05, 0.05], abs=1e-7)
    # handover: the RL std, then learned (the surrogate and entropy terms move it)
    assert std[2] == pytest.approx(0.2, rel=0.05) and std[2] != 0.2
    # the adaptive rate restarts from the RL config's rate (1e-6, at most x1.5 per epoch, x7.6 in 5), not the warm start's
    assert lr[2] <= 1e-5  # (logged to 6 decimals; from 7e-4 it would be >= 9e-5)
    assert float(rows[0]["entropy"]) < float(rows[2]["entropy"])


def test_style_posture_lr_and_imitation_mask_after_the_warm_start(tiny_assets, tmp_path):
    import csv
    import dataclasses

    from gad.distill.posture import UPPER_BODY, joint_indices
    from gad.distill.student import train_student
    from gad.policy import load_policy

    teacher, ds = tiny_assets
    cfg = _tiny_gad(
        tmp_path,
        4,
        warmstart_iters=2,
        warmstart_fade=4,
        rl_lr=3e-4,
        handover_std=0.1,
        handover_std_posture=0.4,
    )
    runner = train_student(cfg, teacher=str(teacher), dataset=str(ds))
    rows = list(csv.DictReader((tmp_path / "log.csv").open()))
    assert [float(r["lr"]) for r in rows] == [1e-3, 1e-3, 3e-4, 3e-4]  # warm start's rate, then the fixed RL rate
    arms = joint_indices(UPPER_BODY)
    std = runner.method.student.log_std.detach().exp().numpy()
    legs = np.setdiff1d(np.arange(19), arms)
    assert np.all(std[arms] > 0.3) and np.all(std[legs] < 0.15)  # the handover's two stds (moved a little since)
    loss = runner.method.extra_loss()  # the fade, after the warm start: legs, torso and the held joints only
    held = joint_indices(cfg.hold_joints)
    assert len(held) > 0 and set(held) <= set(arms)
    aux = torch.zeros(3, 19)
    moved = aux.clone()
    moved[:, np.setdiff1d(arms, held)] = 1.0
    assert float(loss(SimpleNamespace(mean=moved), aux)) == 0.0
    moved[:, held[0]] = 1.0
    assert float(loss(SimpleNamespace(mean=moved), aux)) > 0.0
    moved[:, held] = 0.0
    moved[:, 0] = 1.0
    assert float(loss(SimpleNamespace(mean=moved), aux)) > 0.0
    obs = runner.method.env.obs  # the imitation target: the teacher's action, 0 (hold the pose) on the held joints
    target = runner.method.aux_target(obs)
    teacher_action = runner.method.teacher.act_mean(obs.privileged)
    assert torch.all(target[:, held] == 0.0) and torch.any(teacher_action[:, held] != 0.0)
    free = np.setdiff1d(np.arange(19), held)
    assert not torch.allclose(target[:, free], torch.zeros_like(target[:, free]))
    pol = load_policy(str(tmp_path / "last.pt"))
    q_clip = 0.0  # the synthetic clips swing every joint around 0 (conftest), the default pose is not 0
    expected = q_clip - np.asarray(cfg.env.default_pose)[arms]
    assert pol.posture is not None and np.abs(pol.posture.offsets[:, arms] - expected).max() < 0.2
    assert np.all(pol.posture.offsets[:, legs] == 0.0)
    no_posture = dataclasses.replace(cfg, style_posture=(), run=dataclasses.replace(cfg.run, log_dir=str(tmp_path / "plain")))
    train_student(dataclasses.replace(no_posture, run=dataclasses.replace(no_posture.run, iterations=1)), str(teacher), str(ds))
    assert load_policy(str(tmp_path / "plain" / "last.pt")).posture is None


def test_unknown_posture_or_held_joints_are_one_clear_error(tmp_path):
    import dataclasses

    for field in ("hold_joints", "style_posture"):  # the config refuses them; the command says so in one line
        with pytest.raises(ValueError, match=f"{field}: unknown H1 joint.*left_shoulder_yawn"):
            dataclasses.replace(_tiny_gad(tmp_path, 1), **{field: ("left_shoulder_yawn",)})


def test_posture_anchor_loss_by_hand():
    """Per-style batch means of the actions, squared, weighted by the style's share; the swing around them is free."""
    from gad.distill.student import posture_anchor_loss

    hot = torch.tensor([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 1.0]])
    swing = torch.tensor([[0.3], [-0.3], [0.5], [-0.5]])  # zero-mean in each style
    assert float(posture_anchor_loss(swing, hot)) == pytest.approx(0.0, abs=1e-12)
    shifted = swing + torch.tensor([[0.2], [0.2], [0.0], [0.0]])  # style 0 drifts by 0.2
    assert float(posture_anchor_loss(shifted, hot)) == pytest.approx(0.5 * 0.2**2)
    mixed = swing + torch.tensor([[0.2], [0.2], [-0.2], [-0.2]])  # opposite drifts do not cancel across styles
    assert float(posture_anchor_loss(mixed, hot)) == pytest.approx(0.2**2)


def test_the_posture_anchor_runs_after_the_fade_on_the_posture_joints(tiny_assets, tmp_path):
    from gad.distill.posture import joint_indices
    from gad.distill.student import train_student

    teacher, ds = tiny_assets
    cfg = _tiny_gad(tmp_path, 3, warmstart_iters=1, warmstart_fade=1, posture_anchor=1.0)
    runner = train_student(cfg, teacher=str(teacher), dataset=str(ds))
    m = runner.method
    assert m._anchoring()  # iteration 2: warm start (0) and fade (1) are over
    aux = m.aux_target(m.env.obs)
    n_styles = len(m.styles.names)
    assert torch.all(aux[:, :n_styles].sum(1) == 1.0) and torch.all(aux[:, n_styles:] == 0.0)
    loss = m.extra_loss()
    mean = torch.zeros(len(aux), 19)
    mean[:, 0] = 1.0  # a leg joint: not anchored
    assert float(loss(SimpleNamespace(mean=mean), aux)) == 0.0
    mean[:, joint_indices(cfg.style_posture)[0]] = 0.5
    assert float(loss(SimpleNamespace(mean=mean), aux)) == pytest.approx(0.25)
    m.it = 0  # inside the warm start the imitation loss is the extra loss, not the anchor
    assert not m._anchoring()


def test_the_posture_anchor_is_inactive_without_a_style_posture(tiny_assets, tmp_path):
    """The anchor is on by default; a student without a style posture (the paper's form) trains without it."""
    from gad.distill.student import train_student

    teacher, ds = tiny_assets
    cfg = _tiny_gad(tmp_path, 3, warmstart_iters=1, warmstart_fade=1, style_posture=(), hold_joints=())
    assert cfg.posture_anchor > 0
    m = train_student(cfg, teacher=str(teacher), dataset=str(ds)).method
    assert not m._anchoring() and m.aux_target(m.env.obs) is None


def test_a_clocked_student_is_paid_to_step_on_its_gait_clock(tiny_assets, tmp_path):
    from gad.distill.student import r_task, train_student
    from gad.errors import GadError
    from gad.policy import load_policy

    teacher, ds = tiny_assets
    with pytest.raises(GadError, match="clock_obs"):  # a student that cannot read the clock cannot follow it
        train_student(_tiny_gad(tmp_path / "blind", 1, w_gait=0.5), teacher=str(teacher), dataset=str(ds))
    runner = train_student(_tiny_gad(tmp_path, 1, clock_obs=True, w_gait=0.5), teacher=str(teacher), dataset=str(ds))
    m, env = runner.method, runner.env
    res = env.step(np.random.default_rng(0).uniform(-1, 1, (env.n, 19)))
    match = res.info.stance_match
    assert set(np.unique(match)) <= {-1.0, 0.0, 1.0}
    w = env.cfg.rewards.stage1["feet_contact_number"]  # the teacher's own term reads the same match
    assert res.info.terms["feet_contact_number"] == pytest.approx(w * env.dt * match.mean(), abs=1e-9)
    r, logs = m.collection_reward(res)
    rt = r_task(res, env.cfg.rewards.tracking_sigma)
    expected = rt + 0.5 * torch.as_tensor(match, dtype=torch.float32) * rt  # in proportion to the tracking
    torch.testing.assert_close(r, expected)
    assert logs["r_gait"] == pytest.approx(float(match.mean()))
    policy = load_policy(str(tmp_path / "last.pt"))
    assert policy.clock_obs and policy.meta["w_gait"] == 0.5
    assert "shape_r_gait" in (tmp_path / "log.csv").read_text().splitlines()[0].split(",")


def test_a_teacher_discriminator_blind_to_the_leg_pose_judges_leg_velocities_only(tiny_assets, tmp_path):
    from gad.distill.posture import UPPER_BODY, joint_indices
    from gad.distill.student import train_student
    from motionkit.data.features import layout_slices
    from motionkit.robot.h1 import LEG_JOINTS

    teacher, ds = tiny_assets
    sl, legs, arms = layout_slices(), joint_indices(LEG_JOINTS), joint_indices(UPPER_BODY)
    seen = {}
    for sees in (True, False):
        cfg = _tiny_gad(tmp_path / str(sees), 1, teacher_d_sees_leg_pose=sees)
        (d_teacher,) = [s.disc for s in train_student(cfg, str(teacher), str(ds)).method.slots if s.name == "teacher"]
        seen[sees] = set(d_teacher.features)
    leg_pos = {sl["joint_pos"].start + int(j) for j in legs}
    leg_vel = {sl["joint_vel"].start + int(j) for j in legs}
    root_pose = set(range(sl["root_height"].start, sl["root_height"].stop)) | set(
        range(sl["roll_pitch"].start, sl["roll_pitch"].stop)
    )
    arm_feats = {sl["joint_pos"].start + int(j) for j in arms} | {sl["joint_vel"].start + int(j) for j in arms}
    assert leg_pos | root_pose <= seen[True] and not arm_feats & seen[True]  # the default: legs and root, no arms
    assert not (leg_pos | root_pose | arm_feats) & seen[False] and leg_vel <= seen[False]
    assert seen[True] - seen[False] == leg_pos | root_pose


def test_the_papers_form_has_a_teacher_discriminator_that_sees_every_feature():
    from gad.distill.posture import UPPER_BODY, joint_indices
    from gad.distill.student import StudentConfig, teacher_features
    from motionkit.data.features import AMP_DIM
    from motionkit.robot.h1 import LEG_JOINTS

    arms = joint_indices(UPPER_BODY)
    assert teacher_features(StudentConfig().paper(), arms) is None
    default = teacher_features(StudentConfig(), arms)  # the recipe: no arms, no leg pose, no root height and tilt
    assert default is not None and len(default) == AMP_DIM - 2 * len(arms) - len(LEG_JOINTS) - 3
