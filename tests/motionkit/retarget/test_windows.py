"""A take retargeted a window at a time: the same result as in one window, memory that grows by its output only."""

from __future__ import annotations

import dataclasses
import tracemalloc

import numpy as np
import pytest

from motionkit.retarget import pipeline, preset_for, retarget
from motionkit.retarget.take import take_stats
from motionkit.retarget.targets import build_targets, window_targets
from motionkit.robot.h1 import load_h1
from motionkit.source.ingest import load_bvh
from motionkit.source.synthetic import GaitConfig, write_gait_bvh

ARRAYS = ("root_pos_w", "root_quat_w", "joint_pos", "contacts", "valid")


@pytest.fixture(scope="module")
def turning_walk(tmp_path_factory):
    path = tmp_path_factory.mktemp("w") / "walk.bvh"
    return load_bvh(write_gait_bvh(path, GaitConfig(speed=1.4, duration=4.0, yaw_rate=0.8)))


@pytest.mark.parametrize("backend", ["mink", "placo"])
def test_a_take_solved_in_windows_equals_the_take_in_one(turning_walk, backend):
    h1, cfg = load_h1(), dataclasses.replace(preset_for("lafan1"), backend=backend)
    whole = retarget(turning_walk, cfg, h1, window_frames=10**6)
    assert whole.num_frames > 60 and whole.contacts.any() and (~whole.contacts).any()
    for frames in (3, 29):  # the smallest window the smoothing allows, and one with seams inside steps
        parts = retarget(turning_walk, cfg, h1, window_frames=frames)
        for name in ARRAYS:
            assert np.array_equal(getattr(parts, name), getattr(whole, name)), (frames, name)


@pytest.mark.parametrize("arm_root_blend", [0.0, 0.5])
def test_window_targets_are_the_whole_takes_targets_of_those_frames(turning_walk, arm_root_blend):
    h1, cfg = load_h1(), dataclasses.replace(preset_for("lafan1"), arm_root_blend=arm_root_blend)
    whole = build_targets(turning_walk, cfg, h1)
    stats = take_stats(turning_walk, cfg, h1)
    t = turning_walk.num_frames
    for a, b in ((0, 5), (7, 40), (t - 9, t)):
        w = window_targets(turning_walk, cfg, h1, stats, a, b)
        assert np.array_equal(w.positions_w, whole.positions_w[a:b])
        assert np.array_equal(w.quats_w, whole.quats_w[a:b])
        assert np.array_equal(w.stance, whole.stance[a:b])
        assert all(np.array_equal(w.keypoints_w[n], v[a:b]) for n, v in whole.keypoints_w.items())


def _peak_bytes(motion, h1) -> int:
    tracemalloc.start()
    retarget(motion, None, h1, window_frames=100)  # windows far shorter than the takes: the slope is the take's
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak


def test_a_retargets_memory_grows_with_the_take_by_little_more_than_its_output(tmp_path, monkeypatch):
    """Peak allocations per extra frame: the output's 208 B, its masks and the feet's two headings (about 240 B
    in all); whole-take foot targets would add 112 B, whole-take source tracks 500 B, a copy of the output 208 B."""
    h1 = load_h1()
    src = load_bvh(write_gait_bvh(tmp_path / "w.bvh", GaitConfig(speed=1.2, duration=270.0)))
    short, long = src.slice(0, 4000), src.slice(0, 8000)
    solver = pipeline.make_solver(h1, preset_for(src.mapping.name, src.fps))
    monkeypatch.setattr(pipeline, "make_solver", lambda *_: solver)  # built once: its one-off allocations are not the take's
    out = retarget(short.slice(0, 300), None, h1)  # one-off caches
    out_per_frame = sum(a.nbytes for a in (out.root_pos_w, out.root_quat_w, out.joint_pos)) / out.num_frames
    per_frame = (_peak_bytes(long, h1) - _peak_bytes(short, h1)) / (long.num_frames - short.num_frames)
    assert per_frame < 1.35 * out_per_frame


def test_the_progress_hook_counts_every_frame_once_across_windows(turning_walk):
    calls: list[tuple[int, int]] = []
    m = retarget(turning_walk, None, load_h1(), on_frame=lambda i, n: calls.append((i, n)), window_frames=7)
    assert calls == [(i, m.num_frames - 1) for i in range(1, m.num_frames)]


def test_windows_hold_for_targets_oriented_by_another_bodys_frame(turning_walk):
    """A knee target that follows a foot frame and an ankle target oriented by the pelvis (no preset does)."""
    h1, cfg = load_h1(), preset_for("lafan1")
    swap = {"left_knee_link": ("left_foot", 0.2), "right_ankle_link": ("pelvis", 0.5)}
    targets = tuple(
        dataclasses.replace(t, orientation=swap[t.robot_frame][0], orientation_weight=swap[t.robot_frame][1])
        if t.robot_frame in swap
        else t
        for t in cfg.targets
    )
    cfg = dataclasses.replace(cfg, targets=targets)
    whole = retarget(turning_walk, cfg, h1, window_frames=10**6)
    parts = retarget(turning_walk, cfg, h1, window_frames=29)
    assert all(np.array_equal(getattr(parts, n), getattr(whole, n)) for n in ARRAYS)
    assert not np.array_equal(whole.joint_pos, retarget(turning_walk, None, h1).joint_pos)  # the swap acts
