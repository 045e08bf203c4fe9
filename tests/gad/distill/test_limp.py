"""Synthetic gait styles and the limp figure's measurement (gad.limp, gad.metrics.style_metric.gait_asymmetry)."""

from __future__ import annotations

import numpy as np
import pytest

from gad.distill.limp import STIFF_JOINTS, LimpReport, make_dataset, measure, student_config
from gad.distill.posture import UPPER_BODY
from gad.metrics.style_metric import Asymmetry, gait_asymmetry
from motionkit.retarget import retarget
from motionkit.robot.h1 import H1_JOINTS
from motionkit.source.ingest import load_bvh
from motionkit.source.synthetic import GaitConfig, write_gait_bvh

TEACHER = "checkpoints/teacher_h1.pt"


@pytest.fixture(scope="module")
def styles(tmp_path_factory):
    root = tmp_path_factory.mktemp("styles")
    return {s: retarget(load_bvh(write_gait_bvh(root / f"{s}.bvh", GaitConfig(duration=6.0, style=s)))) for s in ("normal", "limp", "arms_high")}  # fmt: skip


def test_the_limp_has_a_stiff_right_knee_and_a_shorter_right_stance(styles):
    normal = gait_asymmetry(styles["normal"].joint_pos, styles["normal"].contacts)
    limp = gait_asymmetry(styles["limp"].joint_pos, styles["limp"].contacts)
    assert abs(normal.stance_ratio - 1) < 0.1 and abs(normal.knee_range_ratio - 1) < 0.1
    assert limp.knee_range_ratio > 1.8 and limp.stance_ratio > 1.3  # left knee swings more, left foot stands longer


def test_arms_high_holds_the_arms_out(styles):
    roll = [H1_JOINTS.index("left_shoulder_roll"), H1_JOINTS.index("right_shoulder_roll")]
    hi, lo = np.abs(styles["arms_high"].joint_pos[:, roll]).mean(), np.abs(styles["normal"].joint_pos[:, roll]).mean()
    assert hi > lo + 0.4


def test_unknown_gait_style_is_refused():
    with pytest.raises(ValueError, match="gait style"):
        GaitConfig(style="hop")


def test_asymmetry_by_hand_and_moved():
    q = np.zeros((100, 19))
    q[:, H1_JOINTS.index("left_knee")] = np.linspace(0, 1.0, 100)
    q[:, H1_JOINTS.index("right_knee")] = np.linspace(0, 0.5, 100)
    c = np.zeros((100, 2), bool)
    c[:60, 0], c[:30, 1] = True, True
    a = gait_asymmetry(q, c)
    assert a.stance_ratio == pytest.approx(2.0) and a.knee_range_ratio == pytest.approx(2.0)
    r = LimpReport(0.5, Asymmetry(2.0, 3.0), Asymmetry(1.0, 1.0), Asymmetry(1.5, 1.0), 500.0)
    assert r.moved("stance_ratio") == pytest.approx(0.5) and r.moved("knee_range_ratio") == 0.0


def test_measure_puts_the_teacher_beside_the_limp_clips(tmp_path):
    ds = make_dataset(tmp_path, seconds=4.0)
    r = measure(TEACHER, str(ds), TEACHER)
    assert r.clips.knee_range_ratio > 1.8 and abs(r.teacher.knee_range_ratio - 1) < 0.3
    assert r.student == r.teacher and r.moved("knee_range_ratio") == pytest.approx(0.0)
    assert 0.2 < r.command_vx < 1.0 and r.survival > 400


def test_the_limp_recipe_holds_the_stiff_knee_at_the_clips_pose(tmp_path):
    cfg = student_config(tmp_path, minutes=1.0)
    assert STIFF_JOINTS == ("right_knee",)
    assert set(cfg.style_posture) == {*UPPER_BODY, "right_knee"}  # offset to the clips' mean, unseen by D_teacher
    assert "right_knee" in cfg.hold_joints and "left_knee" not in cfg.hold_joints  # held through the warm start
    plain = student_config(tmp_path, minutes=1.0, stiff=())
    assert "right_knee" not in plain.style_posture and "right_knee" not in plain.hold_joints
    assert cfg.run.time_limit_s == 60.0 and cfg.clips == ("slow",) and cfg.w_dataset > cfg.w_teacher
