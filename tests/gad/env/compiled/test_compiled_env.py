"""The env on the compiled path steps exactly as on the numpy path: gait, observations, rewards, resets."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from gad.distill.posture import StylePosture
from gad.distill.styles import StyleTable
from gad.env import EnvConfig, H1Env
from gad.env.compiled import HAVE_NUMBA
from gad.env.compiled import gait as compiled_gait
from gad.env.config import DomainRandomization
from gad.env.gait import stance_and_reference
from gad.env.observations import noise_draws
from gad.env.reference_init import ReferenceStates
from motionkit.data.features import AMP_DIM, layout_slices
from motionkit.robot.h1 import NUM_JOINTS

pytestmark = pytest.mark.skipif(not HAVE_NUMBA, reason="numba is not installed")


@pytest.mark.parametrize("stride", [None, 0.3])
def test_compiled_gait_equals_the_numpy_gait(stride):
    rng = np.random.default_rng(0)
    n = 300
    phase = rng.random(n)
    phase[:20] = [0.0, 0.25, 0.5, 0.75, 0.99] * 4  # on and around the stance edges
    standing = rng.random(n) < 0.2
    q0 = rng.uniform(-0.3, 0.3, 19)
    vx = rng.uniform(-1, 3, n) if stride is not None else None
    args = (phase, standing, q0, 0.17, vx, stride or 0.0, 0.5, rng.uniform(0.7, 1.3, n))
    for got, want in zip(compiled_gait.stance_and_reference(*args), stance_and_reference(*args), strict=True):
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def _pair(**kw) -> tuple[H1Env, H1Env]:
    return H1Env(EnvConfig(compiled=True, **kw)), H1Env(EnvConfig(compiled=False, **kw))


def _assert_same_obs(a, b):
    for name in ("student", "student_history", "privileged", "command", "clock"):
        np.testing.assert_allclose(getattr(a, name).numpy(), getattr(b, name).numpy(), rtol=1e-6, atol=1e-6, err_msg=name)


@pytest.mark.parametrize(("stage", "noise"), [(2, 1.0), (1, 0.0)])
def test_compiled_env_steps_as_the_numpy_env(stage, noise):
    """Through falls, resets and command resamples: the same observations, rewards, terms, dones and states."""
    rand = DomainRandomization(obs_noise=noise)
    fast, ref = _pair(num_envs=24, nthread=1, command_resample_s=0.2, randomization=rand, stage=stage)
    _assert_same_obs(fast.obs, ref.obs)
    rng = np.random.default_rng(3)
    resets = 0
    for _ in range(40):
        a = torch.as_tensor(rng.uniform(-1.5, 1.5, (24, 19)), dtype=torch.float32)
        f, r = fast.step(a), ref.step(a)
        resets += int(r.done.sum())
        _assert_same_obs(f.obs, r.obs)
        np.testing.assert_allclose(f.reward.numpy(), r.reward.numpy(), rtol=1e-5, atol=1e-6)
        assert f.info.terms.keys() == r.info.terms.keys()
        for name, v in r.info.terms.items():
            assert f.info.terms[name] == pytest.approx(v, rel=1e-9, abs=1e-12), name
        assert torch.equal(f.done, r.done)
        np.testing.assert_allclose(fast.state, ref.state, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(fast.history, ref.history, rtol=1e-12, atol=1e-12)
    assert resets > 0  # the reset paths ran


def _student_setting():
    """A style posture with an arm swing and resets from mocap frames: what a student's env adds."""
    table = StyleTable(("slow", "fast"), "vx", {"slow": {"vx": (0.0, 1.0)}, "fast": {"vx": (1.0, 3.0)}})
    rng = np.random.default_rng(5)
    offsets, swing = rng.uniform(-0.3, 0.3, (2, NUM_JOINTS)), rng.uniform(0.0, 0.3, (2, NUM_JOINTS))
    sl = layout_slices()
    frames = []
    for _ in range(2):
        f = np.zeros((4, AMP_DIM))
        f[:, sl["joint_pos"]] = np.array(EnvConfig().default_pose) + rng.uniform(-0.1, 0.1, (4, NUM_JOINTS))
        f[:, sl["root_height"]] = 1.0
        frames.append(f)
    return StylePosture(table, offsets, swing), ReferenceStates(table, tuple(frames), fraction=0.5)


def test_compiled_env_steps_as_the_numpy_env_with_a_students_setting():
    """Posture with swing, resets from mocap frames and PD targets around the gait reference."""
    posture, ref_states = _student_setting()
    kw = dict(num_envs=16, nthread=1, command_resample_s=0.2, action_reference=True)
    fast, ref = (H1Env(EnvConfig(compiled=c, **kw), posture=posture, reference_states=ref_states) for c in (True, False))
    rng = np.random.default_rng(4)
    for _ in range(30):
        a = torch.as_tensor(rng.uniform(-1.5, 1.5, (16, 19)), dtype=torch.float32)
        f, r = fast.step(a), ref.step(a)
        _assert_same_obs(f.obs, r.obs)
        np.testing.assert_allclose(f.reward.numpy(), r.reward.numpy(), rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(fast.state, ref.state, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(fast.reference_offset(), ref.reference_offset(), rtol=1e-12, atol=1e-12)
    assert ref.from_reference.any()


def test_noise_draws_give_the_uniform_noise_of_the_same_stream():
    """2 u - 1 of the unit draws is what rng.uniform(-1, 1) returns from the same generator, bit for bit."""
    u = noise_draws(np.random.default_rng(7), (64, 65), 1.0)
    assert u is not None
    np.testing.assert_array_equal(-1.0 + 2.0 * u, np.random.default_rng(7).uniform(-1.0, 1.0, (64, 65)))
    assert noise_draws(np.random.default_rng(7), (64, 65), 0.0) is None
