from __future__ import annotations

import numpy as np
import pytest

from motionkit.source.ingest import load_bvh
from motionkit.source.measure import HEAD_TOP, human_height, human_leg_length, root_speeds
from motionkit.source.synthetic import GaitConfig, write_gait_bvh


@pytest.mark.parametrize("speed", [1.2, -0.6])
def test_root_speeds_of_a_synthetic_walk_follow_its_speed_and_direction(tmp_path, speed):
    m = load_bvh(write_gait_bvh(tmp_path / "w.bvh", GaitConfig(speed=speed, duration=4.0, yaw_rate=0.3)))
    sp = root_speeds(m)
    assert sp.forward_median == pytest.approx(speed, rel=0.15)  # along the heading, while the walk turns
    assert sp.median == pytest.approx(abs(speed), rel=0.15) and sp.mean <= sp.p95 <= sp.max


def test_height_is_the_head_joint_extent_plus_the_head_top(tmp_path):
    m = load_bvh(write_gait_bvh(tmp_path / "w.bvh", GaitConfig(duration=2.0)))
    h = human_height(m)
    assert 1.5 < h < 1.9 and HEAD_TOP == pytest.approx(0.10)
    assert 0.3 * h < human_leg_length(m) < 0.6 * h
    assert np.isfinite(h)
