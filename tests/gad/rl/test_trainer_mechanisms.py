"""The trainer's mechanisms, each tested so that removing it fails: command curriculum, critic optimiser
split, reset height from FK, stratified mocap sampling, online teacher refresh, the balance aid schedule,
checkpoints on signals, no NaN checkpoints, one-line user errors."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
import torch

from gad.env import EnvConfig, H1Env
from gad.env.commands import CommandCurriculum, CommandRanges, CurriculumSampler


def test_command_curriculum_widens_on_tracking_and_waits_between_widenings():
    final = CommandRanges(vx=(-1.0, 3.5), vy=(-0.8, 0.8), wz=(-1.0, 1.0))
    cur = CommandCurriculum(
        start=CommandRanges(vx=(-0.5, 1.0), vy=(-0.3, 0.3), wz=(-0.5, 0.5)), levels=5, threshold=0.6, min_iterations=10
    )
    s = CurriculumSampler(final, cur)
    assert s.ranges.vx == (-0.5, 1.0)
    assert not s.update(5, 0.5, 0.5)  # under the threshold: nothing widens
    assert s.update(20, 0.7, 0.1) and s.level_lin == 1 and s.level_ang == 0
    assert s.ranges.vx == pytest.approx((-0.6, 1.5)) and s.ranges.wz == (-0.5, 0.5)
    assert not s.update(25, 0.9, 0.9)  # within min_iterations of the last widening
    assert s.update(40, 0.9, 0.9) and s.level_lin == 2 and s.level_ang == 1
    for it in range(50, 500, 10):
        s.update(it, 1.0, 1.0)
    assert s.ranges == final
    assert not s.update(1000, 0.1, 0.1)  # bad tracking never narrows nor widens


def test_curriculum_keeps_a_share_of_full_range_commands():
    rng = np.random.default_rng(0)
    s = CurriculumSampler(CommandRanges(), CommandCurriculum(full_range_fraction=0.2), standing_fraction=0.0)
    c = s.sample(rng, 5000)
    beyond = (c[:, 0] > 1.0) | (c[:, 0] < -0.5)
    assert 0.1 < beyond.mean() < 0.2  # a fifth from the full range, of which about 2/3 lies outside the start range
    none = CurriculumSampler(CommandRanges(), CommandCurriculum(full_range_fraction=0.0), standing_fraction=0.0)
    assert ((none.sample(rng, 2000)[:, 0] <= 1.0) & (none.sample(rng, 2000)[:, 0] >= -0.5)).all()


def test_critic_has_its_own_fixed_rate_optimiser():
    from gad.rl.networks import mlp_actor_critic
    from gad.rl.ppo import PPO, PPOConfig, Storage

    ac = mlp_actor_critic(4, 4, 2, (8,))
    ppo = PPO(ac, PPOConfig(lr=1e-3, critic_lr=5e-4, epochs=2, minibatches=1))
    actor_ids = {id(p) for g in ppo.opt.param_groups for p in g["params"]}
    critic_ids = {id(p) for g in ppo.critic_opt.param_groups for p in g["params"]}
    assert not actor_ids & critic_ids
    assert critic_ids == {id(p) for p in ac.critic.parameters()}
    assert id(ac.log_std) in actor_ids
    st = Storage(8, 4, 4, 4, 2)
    g = torch.Generator().manual_seed(0)
    for _ in range(8):
        o = torch.randn(4, 4, generator=g)
        st.add(actor_obs=o, critic_obs=o, actions=torch.randn(4, 2, generator=g) * 3, mu=torch.zeros(4, 2), logp=torch.full((4,), -10.0),
               values=torch.zeros(4), rewards=10 * torch.randn(4, generator=g), dones=torch.zeros(4, dtype=torch.bool), aux=torch.zeros(4, 2))  # fmt: skip
    critic_before = [p.detach().clone() for p in ac.critic.parameters()]
    ppo.update(st, torch.zeros(4))
    assert ppo.critic_opt.param_groups[0]["lr"] == 5e-4  # fixed, whatever the KL did to the actor's
    assert ppo.opt.param_groups[0]["lr"] == ppo.lr != 1e-3  # the actor's adapted (large KL of the fake data)
    assert any(not torch.equal(a, b) for a, b in zip(critic_before, ac.critic.parameters(), strict=True))


def test_value_loss_is_not_clipped_by_default():
    from gad.rl.ppo import PPOConfig, ppo_losses

    assert PPOConfig().clip_value is False
    v, v_old, ret = torch.tensor([1.0]), torch.tensor([0.0]), torch.tensor([5.0])
    out = ppo_losses(torch.zeros(1), torch.zeros(1), torch.ones(1), v, v_old, ret, clip=0.2, clip_value=False)
    assert float(out["value"]) == pytest.approx(16.0)


def test_reset_puts_the_lowest_foot_point_on_the_floor():
    env = H1Env(EnvConfig(num_envs=6, seed=3))
    k = env._kinematics()
    np.testing.assert_allclose(k.feet_z.min(axis=1), 0.0, atol=1e-9)


def test_stratified_mocap_sampling_weighs_styles_equally():
    from gad.distill.discriminator import ExpertSet

    groups = np.array([0] * 900 + [1] * 90 + [2] * 10)
    s = np.arange(1000, dtype=np.float32)[:, None].repeat(47, 1)
    es = ExpertSet(s, s, groups=groups)
    x, _, _ = es.sample(3000, torch.Generator().manual_seed(0))
    g = np.asarray(groups)[x[:, 0].long().numpy()]
    assert np.bincount(g).tolist() == [1000, 1000, 1000]
    plain = ExpertSet(s, s)
    y, _, _ = plain.sample(3000, torch.Generator().manual_seed(0))
    assert (np.asarray(groups)[y[:, 0].long().numpy()] == 0).mean() > 0.8


def test_online_teacher_stream_refreshes_and_drops_the_settling_second(tmp_path):
    from gad.distill.teacher_data import TeacherDataConfig, TeacherStream
    from gad.env.commands import final_ranges_sampler
    from gad.env.observations import PRIVILEGED_DIM
    from gad.rl.networks import mlp_actor_critic

    teacher = mlp_actor_critic(PRIVILEGED_DIM, PRIVILEGED_DIM, 19, (16,))
    cfg = EnvConfig(num_envs=4, random_start_step=False)
    tdc = TeacherDataConfig(num_envs=4, steps_per_iter=10, prefill_steps=0, capacity=60, warmup_s=0.1)
    stream = TeacherStream(teacher, cfg, final_ranges_sampler(CommandRanges()), tdc, "cpu")
    assert len(stream) == 0
    kept = stream.steps(10)
    assert kept == 4 * (10 - 5)  # 0.1 s = 5 steps after the reset are dropped
    first = stream.buffer.s[:4].clone()
    stream.steps(20)  # FIFO of 60: the oldest transitions are overwritten
    assert len(stream) == 60 and not torch.equal(stream.buffer.s[:4], first)


def _tiny_teacher_cmd(log_dir: str, iterations: int) -> list[str]:
    return [
        sys.executable,
        "-m",
        "gad.train",
        "teacher",
        "--envs",
        "4",
        "--steps",
        "8",
        "--iterations",
        str(iterations),
        "--log-dir",
        log_dir,
    ]


def test_sigterm_saves_a_resumable_checkpoint(tmp_path):
    p = subprocess.Popen(
        _tiny_teacher_cmd(str(tmp_path / "t"), 100000), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    assert p.stdout is not None
    lines: list[str] = []
    ready = threading.Event()

    def read():
        for line in p.stdout:  # type: ignore[union-attr]
            lines.append(line)
            if line.startswith("it "):
                ready.set()

    threading.Thread(target=read, daemon=True).start()
    assert ready.wait(120), "".join(lines)
    p.send_signal(signal.SIGTERM)
    assert p.wait(60) == 0
    assert any("stopped by signal" in x for x in lines)
    from gad.checkpoint import load_checkpoint

    ck = load_checkpoint(tmp_path / "t" / "last.pt")
    assert int(ck["iteration"]) >= 1


def test_non_finite_update_stops_and_keeps_the_last_good_checkpoint(tmp_path, monkeypatch):
    from gad.checkpoint import load_checkpoint
    from gad.errors import TrainingError
    from gad.rl.ppo import PPO
    from gad.rl.teacher import smoke_config, train_teacher

    real = PPO.update
    calls = {"n": 0}

    def poisoned(self, *a, **k):
        out = real(self, *a, **k)
        calls["n"] += 1
        if calls["n"] == 2:  # the second update diverges
            with torch.no_grad():
                self.ac.log_std.fill_(float("nan"))
            out["surrogate"] = float("nan")
        return out

    monkeypatch.setattr(PPO, "update", poisoned)
    with pytest.raises(TrainingError, match="non-finite"):
        train_teacher(smoke_config(str(tmp_path / "t"), envs=4, iterations=5))
    ck = load_checkpoint(tmp_path / "t" / "last.pt")
    assert int(ck["iteration"]) == 1 and all(torch.isfinite(v).all() for v in ck["model"].values() if v.is_floating_point())


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--method", "nope", "--teacher", "x.pt"], "invalid choice"),
        (["--method", "gad-sd", "--teacher", "missing.pt"], "no such checkpoint"),
        (["--method", "sd-motion", "--teacher", "TEACHER"], "no dataset under processed/datasets"),
        (["--method", "gad", "--teacher", "TEACHER", "--dataset", "ffff"], "no dataset"),
        (["--method", "gad", "--teacher", "TEACHER", "--dataset", "DATASET", "--clips", "slow,limp"], "unknown style"),
        (["--method", "dagger", "--teacher", "CORRUPT"], "not a readable gad checkpoint"),
        (["teacher", "--steps", "0"], "must be positive"),
        (["teacher", "--keep-every", "-1"], "must be 0 or more"),
    ],
)
def test_user_errors_are_one_line_and_exit_2(args, needle, tmp_path):
    from gad.rl.teacher import smoke_config, train_teacher

    if "TEACHER" in args:
        train_teacher(smoke_config(str(tmp_path / "t"), envs=4, iterations=1))
    if "DATASET" in args:
        from motionkit.data.dataset import build_dataset, input_entry
        from motionkit.data.formats import write_motion
        from motionkit.data.segment import SegmentConfig
        from motionkit.robot.motion import RobotMotion
        from motionkit.rotations import yaw_quat

        t = np.arange(120) / 30.0
        pos = np.stack([0.6 * t, 0 * t, 1 + 0 * t], -1)
        m = RobotMotion(30.0, pos, yaw_quat(0 * t), 0.2 * np.sin(t)[:, None] * np.ones(19))
        ds = build_dataset([input_entry(write_motion(m, tmp_path / "m.npz"))], SegmentConfig(), root=tmp_path / "ds")
        args = [str(ds.path) if a == "DATASET" else a for a in args]
    (tmp_path / "corrupt.pt").write_bytes(b"not a checkpoint")
    args = [a.replace("TEACHER", str(tmp_path / "t" / "last.pt")).replace("CORRUPT", str(tmp_path / "corrupt.pt")) for a in args]
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    p = subprocess.run([sys.executable, "-m", "gad.train", *args, "--log-dir", str(tmp_path / "o"), "--iterations", "1"],
                       capture_output=True, text=True, timeout=300, cwd=tmp_path, env=env)  # fmt: skip
    assert p.returncode == 2, p.stderr
    err = [ln for ln in p.stderr.strip().splitlines() if ln.strip()]
    assert needle in p.stderr and "Traceback" not in p.stderr
    assert len([ln for ln in err if ln.startswith("error") or "error:" in ln]) == 1


def test_default_dataset_is_the_only_local_one(tmp_path, monkeypatch):
    from gad.errors import GadError
    from gad.train import default_dataset
    from motionkit.data.dataset import build_dataset, input_entry
    from motionkit.data.formats import write_motion
    from motionkit.data.segment import SegmentConfig
    from motionkit.robot.motion import RobotMotion
    from motionkit.rotations import yaw_quat

    monkeypatch.chdir(tmp_path)
    with pytest.raises(GadError, match="no dataset under"):
        default_dataset()
    t = np.arange(120) / 30.0
    m = RobotMotion(30.0, np.stack([0.6 * t, 0 * t, 1 + 0 * t], -1), yaw_quat(0 * t), np.zeros((120, 19)))
    demo = build_dataset(
        [input_entry(write_motion(m, tmp_path / "d.npz"))], SegmentConfig(), root=Path("processed/demo/datasets")
    )
    with pytest.raises(GadError, match=f"--dataset processed/demo/datasets/{demo.dataset_id}"):
        default_dataset()  # a dataset elsewhere under processed/ (the demo's) is named in the hint
    ids = []
    for speed in (0.6, 2.8):
        m = RobotMotion(30.0, np.stack([speed * t, 0 * t, 1 + 0 * t], -1), yaw_quat(0 * t), np.zeros((120, 19)))
        src = input_entry(write_motion(m, tmp_path / f"m{speed}.npz"))
        ids.append(build_dataset([src], SegmentConfig(), root=tmp_path / "processed" / "datasets").dataset_id)
        if len(ids) == 1:
            assert default_dataset() == ids[0]
    with pytest.raises(GadError, match="2 datasets"):
        default_dataset()


def test_reference_gait_strides_with_the_command():
    """At vx = 0 the reference steps in place (humanoid-gym); forward, each stance hip sweeps front -> back
    (backward: the reverse), the ankle keeps the foot level, and the reference is continuous in phase."""
    from gad.env.gait import stance_and_reference
    from motionkit.robot.h1 import H1_NOMINAL_POSE, joint_ids, per_joint

    q0 = np.array(per_joint(H1_NOMINAL_POSE, default=0.0))
    hip, knee, ankle = joint_ids("left_hip_pitch", "left_knee", "left_ankle")
    phase = np.linspace(0.0, 1.0, 401)[:-1]
    n = len(phase)
    still = np.zeros(n, bool)
    _, in_place = stance_and_reference(phase, still, q0, 0.17)
    _, zero = stance_and_reference(phase, still, q0, 0.17, np.zeros(n), 0.25)
    np.testing.assert_array_equal(zero, in_place)
    for v, sign in ((1.0, 1.0), (-0.8, -1.0)):
        _, ref = stance_and_reference(phase, still, q0, 0.17, np.full(n, v), 0.25)
        d = ref - q0
        stance = phase < 0.5  # left stance half
        assert sign * (d[stance, hip][-1] - d[stance, hip][0]) > 0.4 * abs(v)  # hip goes back (forward walking)
        np.testing.assert_allclose((d - (in_place - q0))[:, hip] + (d - (in_place - q0))[:, ankle], 0.0, atol=1e-12)
        assert np.abs(np.diff(ref - in_place, axis=0)).max() < 0.02  # the stride has no jump, double support included
        np.testing.assert_array_equal(d[:, knee], (in_place - q0)[:, knee])
    _, standing = stance_and_reference(phase, np.ones(n, bool), q0, 0.17, np.full(n, 1.5), 0.25)
    np.testing.assert_array_equal(standing, np.tile(q0, (n, 1)))


def test_keep_every_keeps_a_loadable_checkpoint_per_period(tmp_path):
    from dataclasses import replace

    from gad.checkpoint import load_checkpoint
    from gad.rl.teacher import smoke_config, train_teacher

    cfg = smoke_config(str(tmp_path / "t"), envs=4, iterations=5)
    train_teacher(replace(cfg, run=replace(cfg.run, keep_every=2)))
    kept = sorted(p.name for p in (tmp_path / "t").glob("model_*.pt"))
    assert kept == ["model_2.pt", "model_4.pt"]
    assert [int(load_checkpoint(tmp_path / "t" / k)["iteration"]) for k in kept] == [2, 4]
    assert int(load_checkpoint(tmp_path / "t" / "last.pt")["iteration"]) == 5


def test_a_second_run_into_a_used_folder_is_refused_and_the_first_names_its_checkpoint(tmp_path):
    first = subprocess.run(_tiny_teacher_cmd(str(tmp_path / "t"), 1), capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr
    assert "start: teacher" in first.stdout and f"saved {tmp_path / 't' / 'last.pt'} (iteration 1)" in first.stdout
    again = subprocess.run(_tiny_teacher_cmd(str(tmp_path / "t"), 1), capture_output=True, text=True, timeout=300)
    assert again.returncode == 2 and "already holds a run" in again.stderr and "--resume" in again.stderr
    assert again.stderr.count("\n") == 1
