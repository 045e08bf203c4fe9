"""The discriminator-free style metric: Frechet distance on analytic cases, descriptors, G, nearest style."""

from __future__ import annotations

import numpy as np
import pytest

from gad.env.gait import leg_sweep
from gad.metrics.style_metric import (
    DESCRIPTOR_DIM,
    DESCRIPTOR_NAMES,
    descriptor,
    dimension_terms,
    frechet,
    frechet_frames,
    gait_summary,
    gap_closed,
    score_style,
    standardiser,
    step_flips,
    step_rate,
)
from motionkit.data.features import AMP_DIM, layout_slices
from motionkit.robot.h1 import H1_JOINTS, NUM_JOINTS


def test_identical_gaussians_are_at_distance_zero():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(6, 6))
    cov = a @ a.T + 0.1 * np.eye(6)
    mu = rng.normal(size=6)
    fd = frechet(mu, cov, mu, cov)
    assert fd.total == pytest.approx(0.0, abs=1e-8) and fd.mean == 0.0 and fd.cov == pytest.approx(0.0, abs=1e-8)


def test_a_mean_shift_is_all_in_the_mean_term():
    cov = np.diag([1.0, 2.0, 3.0])
    fd = frechet(np.array([3.0, 0.0, 4.0]), cov, np.zeros(3), cov)
    assert fd.mean == pytest.approx(25.0) and fd.cov == pytest.approx(0.0, abs=1e-9) and fd.total == pytest.approx(25.0)


def test_a_scale_is_all_in_the_covariance_term():
    # S_p = a^2 I, S_m = I in D dims: Tr(a^2 I + I - 2 a I) = D (a - 1)^2
    d, a = 5, 3.0
    fd = frechet(np.zeros(d), a**2 * np.eye(d), np.zeros(d), np.eye(d))
    assert fd.cov == pytest.approx(d * (a - 1) ** 2) and fd.mean == 0.0


def test_non_commuting_covariances_match_the_matrix_square_root():
    from scipy.linalg import sqrtm

    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(4, 4)), rng.normal(size=(4, 4))
    s1, s2 = a @ a.T + 0.1 * np.eye(4), b @ b.T + 0.1 * np.eye(4)
    expected = np.trace(s1 + s2 - 2 * np.real(sqrtm(s1 @ s2)))
    assert frechet(np.zeros(4), s1, np.zeros(4), s2).cov == pytest.approx(expected, rel=1e-6)


def test_descriptor_takes_joint_velocities_by_finite_differences_at_the_rate():
    sl = layout_slices()
    s, s2 = np.zeros((3, AMP_DIM)), np.zeros((3, AMP_DIM))
    s[:, sl["joint_pos"]] = 0.1
    s2[:, sl["joint_pos"]] = 0.12
    s[:, sl["joint_vel"]] = 99.0  # the stored velocity channel is not read
    s[:, sl["root_height"]] = 0.98
    s[:, sl["roll_pitch"]] = [0.01, -0.02]
    d = descriptor(s, s2, fps=50.0)
    assert d.shape == (3, DESCRIPTOR_DIM) == (3, 41)
    assert d[0, :19] == pytest.approx(0.1) and d[0, 19:38] == pytest.approx(1.0)
    assert d[0, 38:].tolist() == pytest.approx([0.98, 0.01, -0.02])
    with pytest.raises(ValueError):
        descriptor(s[:, :10], s2[:, :10], 50.0)


def test_standardised_distance_ignores_units_and_gap_closed():
    rng = np.random.default_rng(1)
    clips = rng.normal(size=(4000, 3)) * [1.0, 100.0, 0.01]
    far = clips + [1.0, 100.0, 0.01]  # one pooled std on every axis
    near = clips + [0.5, 50.0, 0.005]
    mean, std = standardiser([clips])
    f_far, f_near = frechet_frames(far, clips, mean, std), frechet_frames(near, clips, mean, std)
    assert f_far.mean == pytest.approx(3.0, rel=0.01) and f_near.mean == pytest.approx(0.75, rel=0.01)
    assert gap_closed(f_near.total, f_far.total) == pytest.approx(0.75, abs=0.02)
    assert gap_closed(1.0, 0.0) != gap_closed(1.0, 0.0)  # nan without a teacher distance


def test_nearest_style_and_gait_summary():
    rng = np.random.default_rng(2)
    j = H1_JOINTS.index("left_hip_pitch")
    clips = {}
    for k, (style, amp) in enumerate((("slow", 0.2), ("fast", 0.8))):
        x = rng.normal(scale=0.05, size=(3000, DESCRIPTOR_DIM))
        x[:, j] = amp * np.sin(np.linspace(0, 60, 3000))
        x[:, 38] = 1.0 - 0.02 * k
        clips[style] = x
    std = standardiser(list(clips.values()))
    policy = clips["fast"][::2] + rng.normal(scale=0.01, size=clips["fast"][::2].shape)
    sc = score_style("slow", 0.6, policy, clips, std)
    assert sc.nearest == "fast" and sc.fd_by_style["fast"] < sc.fd_by_style["slow"] and sc.fd.total == sc.fd_by_style["slow"]
    g = gait_summary(clips["fast"])
    # left: 0.8 sin -> p95 - p5 = 1.6 sin(0.45 pi); right: N(0, 0.05) -> 2 * 1.645 * 0.05; mean of the two
    assert g["range hip_pitch"] == pytest.approx(0.5 * (1.6 * np.sin(0.45 * np.pi) + 2 * 1.645 * 0.05), rel=0.05)
    assert set(g) >= {"mean left_shoulder_roll", "mean right_elbow", "range knee", "range shoulder_pitch"}


def test_dimension_terms_split_the_distance_by_dimension():
    rng = np.random.default_rng(3)
    clips = rng.normal(size=(20000, DESCRIPTOR_DIM))
    policy = rng.normal(size=(20000, DESCRIPTOR_DIM))
    policy[:, 38] = 0.5 + 1.0 * policy[:, 38]  # root height shifted by half a std
    policy[:, 40] = 3.0 * policy[:, 40]  # pitch three times as spread
    mean, std = standardiser([clips])
    terms = dimension_terms(policy.mean(0), policy.std(0, ddof=1), clips, mean, std)
    assert [t.name for t in terms[:2]] == ["pitch", "root_height"] and {t.name for t in terms} == set(DESCRIPTOR_NAMES)
    assert terms[0].spread == pytest.approx(4.0, rel=0.05) and terms[1].mean == pytest.approx(0.25, rel=0.1)
    assert terms[1].policy_mean == pytest.approx(0.5, abs=0.03) and terms[1].clips_mean == pytest.approx(0.0, abs=0.03)
    fd = frechet_frames(policy, clips, mean, std)
    assert sum(t.mean for t in terms) == pytest.approx(fd.mean, rel=1e-6)  # the mean term is exactly their sum
    assert sum(t.spread for t in terms) == pytest.approx(fd.cov, rel=0.05)  # independent dimensions: cov ~ diagonal


def _walking(freq_hz: float, seconds: float, fps: float, noise: float = 0.0, seed: int = 0) -> np.ndarray:
    """(T, 19) joints whose hip pitches swing in antiphase at ``freq_hz`` (two steps per cycle)."""
    t = np.arange(int(seconds * fps)) / fps
    q = np.zeros((len(t), NUM_JOINTS))
    swing = 0.4 * np.sin(2 * np.pi * freq_hz * t) + np.random.default_rng(seed).normal(scale=noise, size=len(t))
    q[:, H1_JOINTS.index("left_hip_pitch")] = swing
    q[:, H1_JOINTS.index("right_hip_pitch")] = -swing
    return q


def test_the_step_rate_is_two_steps_per_gait_cycle():
    sweep = lambda *a, **k: leg_sweep(_walking(*a, **k))
    assert step_rate([sweep(0.9, 10.0, 50.0)], 50.0) == pytest.approx(1.8, rel=0.02)
    # jitter about the median that a one-level crossing would count as extra steps
    jittery = sweep(1.0, 8.0, 100.0, noise=0.08)
    assert step_rate([jittery], 100.0) == pytest.approx(2.0, rel=0.03)
    assert len(step_flips(jittery, threshold=0.0)) > 1.5 * len(step_flips(jittery))
    # pooled over motions of different rates: steps over seconds between each one's first and last step
    pooled = step_rate([sweep(1.0, 6.0, 50.0), sweep(2.0, 6.0, 50.0)], 50.0)
    assert 2.0 < pooled < 4.0
    assert np.isnan(step_rate([np.zeros(100)], 50.0))
    assert len(step_flips(leg_sweep(_walking(1.0, 3.0, 50.0)))) in (5, 6, 7)
