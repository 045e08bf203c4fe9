"""The committed teacher (checkpoints/teacher_h1.pt) does what the README says, in today's env.

It is loaded the way every consumer loads it (``gad.policy.load_policy``) and evaluated with the
paper's reading; an env, observation or action change that silently breaks the shipped checkpoint
fails here.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gad.env.config import EnvConfig
from gad.evaluate import evaluate_policy
from gad.policy import load_policy

TEACHER = Path(__file__).resolve().parents[1] / "checkpoints" / "teacher_h1.pt"


def teacher_dt() -> float:
    c = EnvConfig()
    return c.sim_dt * c.decimation


@pytest.fixture(scope="module")
def teacher():
    if not TEACHER.is_file():
        pytest.fail(f"{TEACHER} is missing: the demo, notebook 03 and the student defaults need it")
    return load_policy(TEACHER)


def test_committed_teacher_reproduces_the_readme_table(teacher):
    """README: seed 12345, 32 episodes -> linear 5.44, survival 971."""
    r, _ = evaluate_policy(teacher, episodes=32, seed=12345)
    assert r.lin_track == pytest.approx(5.44, abs=0.05)
    assert r.survival >= 900


def test_committed_teacher_walks_at_a_fixed_command(teacher):
    """At a 1 m/s forward command it walks forward (not in place) and does not fall."""
    r, rec = evaluate_policy(teacher, episodes=4, seed=3, max_steps=250, record_env=0, fixed_command=(1.0, 0.0, 0.0))
    assert r.survival == 250
    assert rec is not None
    qpos = np.asarray(rec["qpos"])
    speed = np.linalg.norm(qpos[-1, :2] - qpos[50, :2]) / ((len(qpos) - 51) * teacher_dt())
    assert 0.6 < speed < 1.4
