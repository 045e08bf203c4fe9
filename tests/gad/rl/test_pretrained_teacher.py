"""The committed teacher (checkpoints/teacher_h1.pt) does what the README says, in today's env.

It is loaded the way every consumer loads it (``gad.policy.load_policy``) and evaluated with the
paper's reading; an env, observation or action change that silently breaks the shipped checkpoint
fails here.
"""

from __future__ import annotations

import numpy as np
import pytest

from gad.checkpoint import PRETRAINED_TEACHER
from gad.env.config import EnvConfig
from gad.metrics.evaluation import evaluate_policy
from gad.policy import load_policy

TEACHER = PRETRAINED_TEACHER


def teacher_dt() -> float:
    c = EnvConfig()
    return c.sim_dt * c.decimation


@pytest.fixture(scope="module")
def teacher():
    if not TEACHER.is_file():
        pytest.fail(f"{TEACHER} is missing: the demo, notebook 03 and the student defaults need it")
    return load_policy(TEACHER)


def test_committed_teacher_tracks_and_survives(teacher):
    """Seed 12345, 32 episodes. The reading differs across CPUs (5.44 and 5.38 on two 2-core machines, 5.26-5.45
    over evaluation seeds), so this asserts a floor that holds everywhere; `python bench/teacher.py` prints the
    exact figure of a machine."""
    r, _ = evaluate_policy(teacher, episodes=32, seed=12345)
    assert r.lin_track > 4.8
    assert r.survival >= 900


@pytest.mark.parametrize("vx", [1.0, -0.5])
def test_committed_teacher_walks_at_a_fixed_command(teacher, vx):
    """At a fixed command it walks that way (signed speed in the heading frame, not the net distance) without falling."""
    from gad.views.playback import mean_forward_speed
    from motionkit.robot.motion import RobotMotion

    r, rec = evaluate_policy(teacher, episodes=4, seed=3, max_steps=250, record_env=0, fixed_command=(vx, 0.0, 0.0))
    assert r.survival == 250
    assert rec is not None
    q = np.asarray(rec["qpos"])[50:]
    speed = mean_forward_speed(RobotMotion(1.0 / teacher_dt(), q[:, :3], q[:, 3:7], q[:, 7:]))
    assert 0.6 * vx < speed < 1.4 * vx if vx > 0 else 1.4 * vx < speed < 0.6 * vx


def test_the_committed_teacher_is_found_from_any_folder(tmp_path, monkeypatch):
    from gad.checkpoint import PRETRAINED_TEACHER, resolve_teacher

    monkeypatch.chdir(tmp_path)
    assert PRETRAINED_TEACHER == TEACHER
    assert resolve_teacher("checkpoints/teacher_h1.pt") == str(TEACHER)  # as a student's meta records it
    assert resolve_teacher("elsewhere/mine.pt") == "elsewhere/mine.pt"  # anything else is left for the loader


def test_committed_cadence_teacher_steps_on_its_clock_and_tracks():
    """checkpoints/teacher_h1_cadence.pt carries its cadence clock, tracks above the same kind of floor, and at the
    slow style's speed takes fewer, longer steps than the fixed-clock teacher (1.6 against 2.9 per second on one
    machine: the margin, not the figure, is asserted)."""
    from gad.checkpoint import CADENCE_TEACHER
    from gad.env.gait import leg_sweep
    from gad.metrics.style_metric import step_rate
    from gad.views.playback import Schedule, play

    if not CADENCE_TEACHER.is_file():
        pytest.fail(f"{CADENCE_TEACHER} is missing")
    cadence = load_policy(CADENCE_TEACHER)
    a, b = cadence.gait_clock["step_rate"]
    assert 1.0 < a < 1.5 and 0.4 < b < 0.8  # 1.6 steps per second at 0.66 m/s
    r, _ = evaluate_policy(cadence, episodes=32, seed=12345)
    assert r.lin_track > 4.6 and r.survival >= 900
    rates = []
    for policy in (cadence, load_policy(TEACHER)):
        run = play(policy, Schedule.constant((0.66, 0.0, 0.0)), 400, 7)
        assert run.survived == 400
        rates.append(step_rate([leg_sweep(run.motion.joint_pos[50:])], 1.0 / run.dt))
    assert rates[0] < 0.8 * rates[1]
