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
