"""What makes a style reward move a student: posture by construction, a critic that ranks far samples,
a teacher discriminator blind to the upper body, reference state initialisation, the freer optimiser."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from gad.distill.discriminator import DiscConfig, Discriminator, critic_reward
from gad.distill.posture import UPPER_BODY, StylePosture, joint_indices, swing_amplitudes
from gad.distill.styles import StyleTable
from gad.env import EnvConfig, H1Env
from gad.env.commands import fixed_sampler
from gad.env.gait import swing_signal
from gad.env.reference_init import ReferenceStates, state_from_amp
from motionkit.data.features import AMP_DIM, layout_slices
from motionkit.robot.h1 import NUM_JOINTS

TABLE = StyleTable(
    ("slow", "fast"), "vx", {"slow": {"vx": (0.3, 1.0), "vy": (-0.2, 0.2), "wz": (-0.5, 0.5)}, "fast": {"vx": (2.0, 3.0), "vy": (-0.2, 0.2), "wz": (-0.5, 0.5)}}
)  # fmt: skip
ARMS = joint_indices(UPPER_BODY)
HIP_L, HIP_R, SHOULDER_L = joint_indices(("left_hip_pitch", "right_hip_pitch", "left_shoulder_pitch"))


def _posture() -> StylePosture:
    q_default = np.array(EnvConfig().default_pose)
    clips = {"slow": np.tile(q_default, (5, 1)), "fast": np.tile(q_default, (5, 1))}
    clips["slow"][:, ARMS] += 0.4
    clips["fast"][:, ARMS] -= 0.2
    return StylePosture.from_clips(TABLE, clips, q_default)


def test_posture_offsets_are_the_clips_mean_pose_on_the_upper_body_and_survive_the_meta():
    p = _posture()
    assert p.offsets[0, ARMS] == pytest.approx(0.4) and p.offsets[1, ARMS] == pytest.approx(-0.2)
    legs = np.setdiff1d(np.arange(NUM_JOINTS), ARMS)
    assert np.all(p.offsets[:, legs] == 0.0)
    got = p(np.array([[0.5, 0.0, 0.0], [2.5, 0.0, 0.0], [1.4, 0.0, 0.0]]))  # 1.4 is nearer the slow range
    assert got[0, ARMS] == pytest.approx(0.4) and got[1, ARMS] == pytest.approx(-0.2) and got[2, ARMS] == pytest.approx(0.4)
    q = StylePosture.from_meta(p.to_meta())
    assert np.array_equal(q.offsets, p.offsets) and q.table == p.table


def test_env_takes_actions_observations_and_resets_around_the_style_pose():
    cfg = EnvConfig(
        num_envs=2, random_start_step=False, randomization=dataclasses.replace(EnvConfig().randomization, obs_noise=0.0)
    )
    plain = H1Env(cfg, fixed_sampler((0.5, 0.0, 0.0)))
    styled = H1Env(cfg, fixed_sampler((0.5, 0.0, 0.0)), posture=_posture())
    arms_plain, arms_styled = plain.qpos[:, 7:][:, ARMS], styled.qpos[:, 7:][:, ARMS]
    assert np.allclose(arms_styled - arms_plain, 0.4)  # reset pose (same seed: same noise)
    jp = slice(3, 3 + NUM_JOINTS)  # joint positions in the student observation, relative to the pose in force
    assert torch.allclose(styled.obs.student[:, jp], plain.obs.student[:, jp], atol=1e-6)
    for _ in range(40):  # zero action holds the style pose: the arms stay near default + 0.4
        styled.step(np.zeros((2, NUM_JOINTS)))
        plain.step(np.zeros((2, NUM_JOINTS)))
    diff = styled.qpos[:, 7:][:, ARMS] - plain.qpos[:, 7:][:, ARMS]
    assert np.all(np.abs(diff - 0.4) < 0.1)


def _swinging_clip(delta: float, sweep_amp: float = 0.4, arm_amp: float = 0.3) -> np.ndarray:
    """Clip joint positions whose legs sweep at ``sweep_amp`` and whose left shoulder pitch swings at
    ``arm_amp``, ``delta`` radians off the sweep."""
    t = np.linspace(0.0, 4 * 2 * np.pi, 400, endpoint=False)
    q = np.tile(np.array(EnvConfig().default_pose), (len(t), 1))
    q[:, HIP_L] += sweep_amp * np.sin(t)
    q[:, HIP_R] -= sweep_amp * np.sin(t)
    q[:, SHOULDER_L] += arm_amp * np.sin(t + delta)
    return q


def test_swing_amplitude_is_the_in_phase_part_of_a_joint_against_the_leg_sweep():
    assert swing_amplitudes(_swinging_clip(0.0))[SHOULDER_L] == pytest.approx(0.3, abs=1e-6)
    assert swing_amplitudes(_swinging_clip(np.pi))[SHOULDER_L] == pytest.approx(-0.3, abs=1e-6)
    assert swing_amplitudes(_swinging_clip(np.pi / 3))[SHOULDER_L] == pytest.approx(0.15, abs=1e-6)
    assert swing_amplitudes(_swinging_clip(np.pi / 2))[SHOULDER_L] == pytest.approx(0.0, abs=1e-6)
    assert np.all(swing_amplitudes(_swinging_clip(0.0, sweep_amp=0.01)) == 0.0)  # no gait to swing with


def test_env_swings_the_arms_with_the_robots_own_legs():
    q_default = np.array(EnvConfig().default_pose)
    clips = {"slow": _swinging_clip(0.0), "fast": np.tile(q_default, (5, 1))}
    p = StylePosture.from_clips(TABLE, clips, q_default, swing=True)
    assert p.swing is not None and p.swing[0, SHOULDER_L] == pytest.approx(0.3, abs=1e-6)
    assert np.array_equal(StylePosture.from_meta(p.to_meta()).swing, p.swing)
    assert StylePosture.from_clips(TABLE, clips, q_default).swing is None
    env = H1Env(EnvConfig(num_envs=2, random_start_step=False), fixed_sampler((0.5, 0.0, 0.0)), posture=p)
    env.state[:, 8 + HIP_L], env.state[:, 8 + HIP_R] = q_default[HIP_L], q_default[HIP_R]  # no sweep
    base = env.q_base[:, SHOULDER_L].copy()
    env.state[:, 8 + HIP_L] -= 0.1  # left leg forward, right leg back: a sweep of -0.1 rad
    env.state[:, 8 + HIP_R] += 0.1
    signal = swing_signal(np.full(2, -0.1), env.sweep_rms)
    assert signal[0] < -0.5
    np.testing.assert_allclose(env.q_base[:, SHOULDER_L] - base, 0.3 * signal, atol=1e-3)
    ref = env._gait()[1]
    np.testing.assert_allclose(ref[:, SHOULDER_L], env.q_base[:, SHOULDER_L])  # the reference swings too


def test_reference_states_round_trip_through_the_simulator_state():
    rng = np.random.default_rng(0)
    sl = layout_slices()
    frames = np.zeros((6, AMP_DIM))
    frames[:, sl["joint_pos"]] = rng.uniform(-0.3, 0.3, (6, NUM_JOINTS))
    frames[:, sl["joint_vel"]] = rng.uniform(-1, 1, (6, NUM_JOINTS))
    frames[:, sl["root_lin_vel_b"]] = rng.uniform(-1, 1, (6, 3))
    frames[:, sl["root_ang_vel_b"]] = rng.uniform(-1, 1, (6, 3))
    frames[:, sl["roll_pitch"]] = rng.uniform(-0.2, 0.2, (6, 2))
    frames[:, sl["root_height"]] = 1.0
    env = H1Env(EnvConfig(num_envs=6), fixed_sampler((0.5, 0.0, 0.0)))
    qpos, qvel = state_from_amp(frames, rng.uniform(-3, 3, 6), env.nq, env.nv)
    env.state[:, 1 : 1 + env.nq], env.state[:, 1 + env.nq : 1 + env.nq + env.nv] = qpos, qvel
    assert np.allclose(env.amp_features(), frames, atol=1e-9)  # the AMP features of the state are the frames


def test_a_share_of_resets_starts_from_mocap_frames_of_the_commanded_style():
    frames = (np.zeros((3, AMP_DIM)), np.zeros((3, AMP_DIM)))
    sl = layout_slices()
    for k, f in enumerate(frames):
        f[:, sl["root_height"]] = 1.0
        f[:, sl["joint_pos"]] = 0.1 * (k + 1)
    ref = ReferenceStates(TABLE, frames, fraction=0.5)
    env = H1Env(EnvConfig(num_envs=64), fixed_sampler((2.5, 0.0, 0.0)), reference_states=ref)
    share = env.from_reference.mean()
    assert 0.3 < share < 0.7
    q = env.qpos[env.from_reference, 7:]
    assert np.allclose(q, 0.2)  # fast command: the fast frames
    assert not np.allclose(env.qpos[~env.from_reference, 7:], 0.2)


def _gaussians(shift: float, n: int = 256):
    g = torch.Generator().manual_seed(0)
    mu = torch.zeros(AMP_DIM)
    mu[0] = shift
    return torch.randn(n, AMP_DIM, generator=g) + mu, torch.randn(n, AMP_DIM, generator=g) + mu, None


def test_the_wasserstein_critic_still_ranks_students_far_from_the_mocap():
    """Disjoint supports: the least-squares reward is exactly 0 (flat) on the students; the critic's reward
    rises along the way from the students to the mocap."""
    torch.manual_seed(0)
    real, far = _gaussians(0.0), _gaussians(-30.0)
    lsq = Discriminator(DiscConfig(hidden=(64, 32), lr=1e-3))
    wgan = Discriminator(DiscConfig(hidden=(64, 32), lr=1e-3, form="wasserstein", grad_penalty=10.0))
    for d in (lsq, wgan):
        for _ in range(200):
            d.update(real, far)
    assert float(lsq.reward(*far[:2]).mean()) < 0.01  # saturated at D = -1 where the student is: no signal
    path = [float(wgan.reward(*_gaussians(shift)[:2]).mean()) for shift in (-30.0, -20.0, -10.0, 0.0)]
    assert all(b - a > 0.02 for a, b in zip(path, path[1:], strict=False)), path
    assert critic_reward(torch.tensor([0.0]), 0.3).item() == pytest.approx(0.5)


def test_a_discriminator_without_the_arm_features_does_not_see_them():
    from gad.distill.discriminator import features_without

    feats = features_without(ARMS)
    assert feats is not None and len(feats) == AMP_DIM - 2 * len(ARMS)
    d = Discriminator(DiscConfig(hidden=(16,)), 0, feats)
    s, s2, _ = _gaussians(0.0, 8)
    moved, moved2 = s.clone(), s2.clone()
    sl = layout_slices()
    moved[:, sl["joint_pos"].start + ARMS] += 1.0
    moved2[:, sl["joint_vel"].start + ARMS] -= 3.0
    assert torch.equal(d(s, s2), d(moved, moved2))
    moved[:, 0] += 1.0  # a leg joint
    assert not torch.equal(d(s, s2), d(moved, moved2))
    assert features_without(np.zeros(0, np.int64)) is None
