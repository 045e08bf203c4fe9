"""gad.showcase's walked speed: signed, in the heading frame, the channel styles are binned on."""

from __future__ import annotations

import numpy as np
import pytest

from gad.showcase import mean_forward_speed
from motionkit.robot_motion import RobotMotion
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
