"""gad.style_gap: per-feature gaps and linear separability between mocap and policy AMP states."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gad.checkpoint import PRETRAINED_TEACHER
from gad.metrics.style_report import feature_gaps, feature_names, rollout_transitions, separability
from gad.policy import load_policy
from gad.style_gap import main
from motionkit.data.features import AMP_DIM, layout_slices


def _states(seed: int, n: int = 4000) -> np.ndarray:
    return np.random.default_rng(seed).standard_normal((n, AMP_DIM))


def test_feature_names_follow_the_layout():
    names = feature_names()
    assert len(names) == AMP_DIM
    sl = layout_slices()
    assert names[sl["joint_pos"].start + 12] == "joint_pos[left_shoulder_roll]"
    assert names[sl["root_height"].start] == "root_height[0]"


def test_a_shifted_feature_has_the_analytic_effect_and_comes_first():
    real = _states(0)
    fake = real.copy()
    i = layout_slices()["joint_pos"].start + 16  # right_shoulder_roll
    fake[:, i] += 2.0 * real[:, i].std()  # same spread, mean moved by 2 std: Cohen's d = 2
    gaps = feature_gaps(real, fake)
    assert gaps[0].name == "joint_pos[right_shoulder_roll]"
    assert gaps[0].effect == pytest.approx(2.0, rel=1e-9)
    assert all(abs(g.effect) < 1e-9 for g in gaps[1:])


def test_separability_is_chance_for_one_distribution_and_names_the_separating_group():
    real, same = _states(1), _states(2)
    assert all(abs(v - 0.5) < 0.05 for v in separability(real, same).values())
    fake = _states(3)
    fake[:, layout_slices()["root_height"]] += 6.0  # disjoint in root height only
    sep = separability(real, fake)
    assert sep["root_height"] > 0.99 and sep["all"] > 0.99
    assert abs(sep["joint_vel"] - 0.5) < 0.05


def test_separability_balances_unequal_class_sizes():
    real, fake = _states(4, 6000), _states(5, 300)  # same distribution, 20:1
    assert abs(separability(real, fake)["all"] - 0.5) < 0.08
    fake[:, 0] += 4.0  # a gap in one feature: found although the policy class is 20 times smaller
    assert separability(real, fake)["joint_pos"] > 0.95


def test_bad_shapes_are_refused():
    with pytest.raises(ValueError, match="AMP states"):
        feature_gaps(np.zeros((10, 3)), np.zeros((10, AMP_DIM)))


def test_cli_rolls_a_policy_against_a_dataset(two_style_dataset, tmp_path):
    out = tmp_path / "gap.json"
    args = ["checkpoints/teacher_h1.pt", "--dataset", str(two_style_dataset), "--clips", "slow,fast"]
    small = ["--envs", "2", "--steps", "12", "--skip", "2", "--seeds", "1"]
    assert main([*args, *small, "--features", "--terms", "3", "--json", str(out)]) == 0
    rep = json.loads(out.read_text())
    wanted = [(r["style"], c) for r in rep["rows"] for c in dict.fromkeys((r["style"], r["nearest"]))]
    assert [(t["style"], t["clips"]) for t in rep["terms"]] == wanted  # own style's clips, then the nearest's
    assert all(len(t["terms"]) == 3 for t in rep["terms"])
    feats = rep["features"]["checkpoints/teacher_h1.pt"]
    assert len(feats["gaps"]) == AMP_DIM and set(feats["separability"]) == {"all", *layout_slices()}
    rows = rep["rows"]
    assert [r["style"] for r in rows] == ["slow", "fast"] and all(r["g"] == 0.0 for r in rows)  # the teacher is its own baseline
    assert all(r["fd"] == pytest.approx(r["fd_mean"] + r["fd_cov"]) and r["nearest"] in ("slow", "fast") for r in rows)
    assert set(rep["clip_steps_per_s"]) == {"slow", "fast"} and all("steps per s" in r for r in rows)
    assert main([*args, "--clips", "slow,nosuch", "--steps", "12", "--skip", "2"]) == 2


@pytest.mark.parametrize("bad", [["--steps", "10", "--skip", "20"], ["--envs", "0"], ["--skip", "-1"]])
def test_cli_refuses_bad_counts(bad):
    with pytest.raises(SystemExit) as e:
        main(["checkpoints/teacher_h1.pt", "--dataset", "x", *bad])
    assert e.value.code == 2


def test_compare_adds_style_columns(two_style_dataset, tmp_path, capsys):
    from gad.compare import main as compare

    out = tmp_path / "table.json"
    args = ["checkpoints/teacher_h1.pt", "--episodes", "2", "--dataset", str(two_style_dataset), "--clips", "slow,fast"]
    assert compare([*args, "--style-envs", "2", "--style-steps", "12", "--json", str(out)]) == 0
    assert "StyleFD" in capsys.readouterr().out
    row = json.loads(out.read_text())["teacher"]
    assert row["g"] == 0.0 and row["g_min"] == 0.0 and row["fd"] > 0  # the teacher is its own baseline
    gap = tmp_path / "gap.json"  # the same rollouts through gad.style_gap: the same nearest styles
    small = ["--envs", "2", "--steps", "12", "--skip", "6", "--clips", "slow,fast", "--json", str(gap)]
    assert main(["checkpoints/teacher_h1.pt", "--dataset", str(two_style_dataset), *small]) == 0
    rows = json.loads(gap.read_text())["rows"]
    assert row["own"] == sum(r["nearest"] == r["style"] for r in rows)
    assert row["g_min"] == min(r["g"] for r in rows) and row["fd"] == pytest.approx(np.mean([r["fd"] for r in rows]))


def test_rollouts_keep_each_envs_joints_in_time_beside_the_pooled_transitions():
    r = rollout_transitions(load_policy(str(PRETRAINED_TEACHER)), 1.0, (3, 4), envs=2, steps=40, skip=10)
    assert len(r.joint_pos) == 4 and sum(len(q) for q in r.joint_pos) == len(r.s) == len(r.s_next)
    joints = layout_slices()["joint_pos"]
    # the pooled rows are step-major: (seed, step, env); each env's track is the same rows in time order
    first_seed = np.stack([r.joint_pos[0], r.joint_pos[1]], axis=1).reshape(-1, 19)  # no falls in 40 steps at 1 m/s
    np.testing.assert_array_equal(first_seed, r.s[: len(first_seed), joints])


def test_compare_keeps_several_checkpoints_of_one_method(tmp_path, capsys):
    import shutil

    from gad.compare import main as compare
    from gad.compare import row_key

    shutil.copy("checkpoints/teacher_h1.pt", tmp_path / "model_750.pt")
    out = tmp_path / "table.json"
    assert compare(["checkpoints/teacher_h1.pt", str(tmp_path / "model_750.pt"), "--episodes", "1", "--json", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert any(line.startswith("Teacher ") for line in lines) and any(line.startswith("Teacher model_750") for line in lines)
    assert set(json.loads(out.read_text())) == {"teacher", "teacher@model_750"}
    assert row_key("gad", "a/model_750.pt", {"gad": 1, "gad@model_750": 2}) == "gad@a/model_750"
