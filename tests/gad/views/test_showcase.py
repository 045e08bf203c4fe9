"""gad.showcase's walked speed: signed, in the heading frame, the channel styles are binned on."""

from __future__ import annotations

import numpy as np
import pytest

from gad.checkpoint import PRETRAINED_TEACHER
from gad.views.playback import mean_forward_speed
from motionkit.robot.motion import RobotMotion
from motionkit.rotations import yaw_quat


def _walk(v_heading: float, yaw: float, n: int = 101, fps: float = 50.0) -> RobotMotion:
    t = np.arange(n) / fps
    d = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    pos = v_heading * t[:, None] * d + np.array([0.0, 0.0, 1.0])
    return RobotMotion(fps, pos, yaw_quat(np.full(n, yaw)), np.zeros((n, 19)))


@pytest.mark.parametrize("yaw", [0.0, 1.2, -2.5])
def test_walking_backwards_reads_negative_in_any_heading(yaw):
    assert mean_forward_speed(_walk(-0.6, yaw)) == pytest.approx(-0.6, abs=1e-9)
    assert mean_forward_speed(_walk(1.4, yaw)) == pytest.approx(1.4, abs=1e-9)


def test_sideways_drift_is_not_forward_speed():
    m = _walk(0.5, 0.0)
    side = RobotMotion(m.fps, m.root_pos_w[:, [1, 0, 2]], m.root_quat_w, m.joint_pos)  # moves along y, faces x
    assert mean_forward_speed(side) == pytest.approx(0.0, abs=1e-9)


TEACHER = PRETRAINED_TEACHER


@pytest.mark.parametrize("case", ["missing checkpoint", "not a checkpoint", "unknown dataset", "unknown style"])
def test_command_line_errors_are_one_line_and_exit_code_2(case, two_style_dataset, tmp_path, capsys):
    from gad.showcase import main

    ckpt, dataset, style = str(TEACHER), str(two_style_dataset), "slow"
    if case == "missing checkpoint":
        ckpt = str(tmp_path / "none.pt")
    elif case == "not a checkpoint":
        (tmp_path / "x.pt").write_text("hello")
        ckpt = str(tmp_path / "x.pt")
    elif case == "unknown dataset":
        dataset = "0123456789abcdef"
    else:
        style = "medium"
    out = tmp_path / "out"
    assert main([ckpt, "--dataset", dataset, "--style", "slow", "--style", style, "--out", str(out), "--steps", "5"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and len(err.strip().splitlines()) == 1
    assert not out.exists()  # refused before the first rollout
    if case == "unknown style":
        assert "'medium'" in err and "fast, slow" in err
