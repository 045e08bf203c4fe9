"""A take's measures read one smoothed track at a time, and its foot locks applied a window at a time, give the
values of the whole take's."""

from __future__ import annotations

import numpy as np
import pytest

from motionkit.retarget import preset_for
from motionkit.retarget.contacts import blend_locked, runs, stance_ramp
from motionkit.retarget.keypoints import SmoothedTracks, mapped_joints, smoothed
from motionkit.retarget.take import measures
from motionkit.robot.h1 import H1_LEG_LENGTH, load_h1
from motionkit.source.ingest import load_bvh
from motionkit.source.measure import (
    HEAD_TOP,
    chain_height,
    human_arm_length,
    human_height,
    human_leg_length,
    tpose_height,
)
from motionkit.source.motion import Motion
from motionkit.source.synthetic import GaitConfig, write_gait_bvh


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    path = tmp_path_factory.mktemp("w") / "walk.bvh"
    return load_bvh(write_gait_bvh(path, GaitConfig(speed=1.3, duration=3.0, yaw_rate=0.5)))


def test_smoothed_tracks_are_the_smoothed_takes_tracks(walk):
    whole = smoothed(walk, 2.0, mapped_joints(walk))
    tracks = SmoothedTracks(walk, 2.0)
    for name in ("left_ankle", "right_toe", "head", "left_wrist"):
        assert np.array_equal(tracks.canonical(name), whole.canonical(name))
    assert np.array_equal(SmoothedTracks(walk, 0.0).canonical("pelvis"), walk.canonical("pelvis"))
    assert not np.array_equal(tracks.canonical("left_ankle"), walk.canonical("left_ankle"))


@pytest.mark.parametrize("tpose", [True, False])
def test_measures_from_tracks_equal_the_measures_of_the_smoothed_take(walk, tpose):
    """With a T-pose at the start (held a few frames, so that it stays one when smoothed) the height is read
    there, smoothed in its own window; without, from the chain of median lengths."""
    h1, cfg = load_h1(), preset_for("lafan1")
    held = np.concatenate([np.repeat(walk.positions_w[:1], 6, axis=0), walk.positions_w[1:]])
    motion = Motion(**{**walk.__dict__, "positions_w": held, "quats_w": np.zeros((len(held), len(walk.joint_names), 4))})
    motion = motion if tpose else motion.slice(7)
    sigma = cfg.target_smoothing_sigma
    whole = smoothed(motion, sigma, mapped_joints(motion))
    at_tpose = tpose_height(whole, 0)
    assert (at_tpose is not None) == tpose  # each case takes its own branch
    ms = measures(motion, cfg, h1)
    assert ms.human_height == human_height(whole) == (at_tpose if tpose else chain_height(whole) + HEAD_TOP)
    tracks = SmoothedTracks(motion, sigma)
    assert human_leg_length(tracks) == human_leg_length(whole)
    assert human_arm_length(tracks) == human_arm_length(whole)
    assert ms.leg_scale == H1_LEG_LENGTH / human_leg_length(whole)


def test_locks_blended_over_a_window_equal_those_frames_of_the_whole_take():
    rng = np.random.default_rng(5)
    t = 120
    stance = np.repeat(rng.random(t // 6) < 0.6, 6)
    stance[:3] = True
    rs = runs(stance)
    locked, free = rng.normal(size=(len(rs), 4)), rng.normal(size=(t, 4))
    for blend in (0, 2, 5):
        for align in (False, True):
            whole = blend_locked(rs, locked, free, blend, align)
            arr = np.array(rs).reshape(-1, 2)
            for a, b in ((0, 1), (0, 17), (5, 40), (59, 61), (100, t)):
                part = blend_locked(arr, locked, free[a:b], blend, align, start=a, t=t)
                assert np.array_equal(part, whole[a:b]), (blend, align, a, b)


def test_a_windows_swing_ramp_equals_those_frames_of_the_whole_takes():
    stance = np.zeros(60, bool)
    stance[[3, 4, 20, 21, 22, 50]] = True
    for ramp in (0, 1, 3, 8):
        whole = stance_ramp(stance, ramp)
        assert whole[3] == 0.0 and whole[35] == 1.0
        for a, b in ((0, 10), (10, 19), (23, 49), (55, 60), (30, 40)):
            assert np.array_equal(stance_ramp(stance, ramp, a, b), whole[a:b]), (ramp, a, b)
    assert np.array_equal(stance_ramp(np.zeros(9, bool), 3, 2, 5), np.ones(3))  # no stance: clear all along
