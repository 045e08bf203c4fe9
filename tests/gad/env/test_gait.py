"""The gait clock: a fixed cycle, or a cadence set by the commanded forward speed."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from gad.env.config import EnvConfig
from gad.env.gait import GaitClock
from gad.env.h1_env import H1Env


def test_fixed_clock_is_the_step_count_clock():
    clock = GaitClock(0.8, (0.0, 0.0), np.zeros(3))
    vx = np.array([0.0, 1.0, 3.0])
    for k in range(1, 58):
        clock.advance(0.02, vx, np.full(3, k))
    assert np.all(clock.phase == (57 * 0.02 / 0.8) % 1.0)  # t / cycle, mod 1, exactly: no rounding built up
    np.testing.assert_array_equal(clock.cycles(vx), [0.8, 0.8, 0.8])


def test_cadence_clock_steps_at_its_rate_for_each_speed():
    clock = GaitClock(0.8, (1.0, 0.5), np.zeros(3))
    vx = np.array([0.0, 2.0, -2.0])
    np.testing.assert_allclose(clock.cycles(vx), [2.0, 1.0, 1.0])  # 1 and 2 steps/s; backward as forward
    dt, steps = 0.02, 25  # half a second
    for k in range(1, steps + 1):
        clock.advance(dt, vx, np.full(3, k))
    np.testing.assert_allclose(clock.phase, [0.25, 0.5, 0.5], atol=1e-12)


def test_env_clock_follows_the_command_and_restarts_at_reset():
    cfg = EnvConfig(num_envs=2, random_start_step=False)
    cfg = replace(cfg, rewards=replace(cfg.rewards, step_rate=(1.0, 0.5)))
    env = H1Env(cfg)
    env.commands[:] = [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]]
    for _ in range(10):
        env._simulate(np.zeros((2, 19)))
    np.testing.assert_allclose(env.clock.phase, [10 * env.dt / 2.0, 10 * env.dt / 1.0], atol=1e-12)
    stance, _ = env._gait()
    assert stance[1, 0] == 1.0 and stance[1, 1] == 0.0  # the walking env's left foot is in its stance half
    env._reset_ids(np.array([1]))
    assert env.clock.phase[1] == 0.0 and env.clock.phase[0] > 0.0


def test_a_longer_cycle_strides_further():
    from gad.env.gait import stance_and_reference
    from motionkit.robot.h1 import H1_NOMINAL_POSE, joint_ids, per_joint

    q0 = np.array(per_joint(H1_NOMINAL_POSE, default=0.0))
    phase, still, vx = np.array([0.0, 0.5]), np.zeros(2, bool), np.full(2, 0.8)
    _, base = stance_and_reference(phase, still, q0, 0.17, vx, 0.25, 0.5)
    _, long = stance_and_reference(phase, still, q0, 0.17, vx, 0.25, 0.5, stride_scale=1.5)
    hip = joint_ids("left_hip_pitch")[0]
    np.testing.assert_allclose(long[:, hip] - q0[hip], 1.5 * (base[:, hip] - q0[hip]))


def test_the_gait_is_computed_once_per_command_and_clock():
    env = H1Env(EnvConfig(num_envs=3, random_start_step=False))
    env.commands[:] = [0.2, 0.0, 0.0]
    first = env._gait()
    assert env._gait() is first  # nothing changed: the same arrays
    env.commands[1, 0] = 1.0  # a new command: a longer stride
    moved = env._gait()
    assert moved is not first and not np.allclose(moved[1][1], first[1][1])
    env.clock.advance(env.dt, env.commands[:, 0], env.step_count + 1)  # the clock moved: a new phase
    assert env._gait() is not moved
