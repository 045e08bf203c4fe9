"""Segmentation, AMP features and versioned datasets."""

from __future__ import annotations

import json

import numpy as np
import pytest

from motionkit.data.dataset import build_dataset, load_dataset, plan_dataset
from motionkit.data.features import AMP_DIM, layout_slices, motion_features, resample, transitions
from motionkit.data.formats import write_motion
from motionkit.data.segment import SegmentConfig, segment_motion, velocity_profile
from motionkit.errors import DatasetError, MotionFormatError
from motionkit.robot.motion import RobotMotion
from motionkit.rotations import quat_mul, yaw_quat

FPS = 30.0


def straight_motion(v_of_t, seconds: float, fps: float = FPS, yaw0: float = 0.0, yaw_rate: float = 0.0) -> RobotMotion:
    """A base moving along its heading with speed v(t); joints swing sinusoidally."""
    n = int(round(seconds * fps))
    t = np.arange(n) / fps
    v = v_of_t(t)
    yaw = yaw0 + yaw_rate * t
    x = np.concatenate([[0.0], np.cumsum(v[:-1] * np.cos(yaw[:-1])) / fps])
    y = np.concatenate([[0.0], np.cumsum(v[:-1] * np.sin(yaw[:-1])) / fps])
    pos = np.stack([x, y, np.full(n, 1.0)], -1)
    q = yaw_quat(yaw)
    joints = 0.3 * np.sin(2 * np.pi * 1.2 * t)[:, None] * np.linspace(0.2, 1.0, 19)
    contacts = np.ones((n, 2), bool)
    return RobotMotion(fps, pos, q, joints, contacts=contacts, valid=np.ones(n, bool))


@pytest.mark.parametrize("speed,style", [(0.6, "slow"), (1.5, "medium"), (3.0, "fast"), (-0.7, "back")])
def test_constant_speed_lands_in_its_bin_with_exact_range(speed, style):
    m = straight_motion(lambda t: np.full_like(t, speed), 6.0)
    segs = segment_motion(m, SegmentConfig(), "m")
    assert len(segs) == 1
    s = segs[0]
    assert s.style == style and s.start == 0 and s.end == m.num_frames
    assert s.ranges["vx"][0] == pytest.approx(speed, abs=1e-9) and s.ranges["vx"][1] == pytest.approx(speed, abs=1e-9)
    assert abs(s.ranges["vy"][0]) < 1e-9


def test_acceleration_is_cut_at_the_bin_edges():
    # v(t) = 0.4 + 0.25 t : slow until 1.0 m/s (t=2.4 s), gap, medium from 1.15 (t=3.0 s) to 2.1 (t=6.8 s), gap, fast from 2.3 (t=7.6 s)
    cfg = SegmentConfig(min_duration_s=0.5, trim_s=0.2, window_s=0.5)
    m = straight_motion(lambda t: 0.4 + 0.25 * t, 12.0)
    segs = segment_motion(m, cfg, "m")
    prof = velocity_profile(m, cfg.window_s)
    assert [s.style for s in segs] == ["slow", "medium", "fast"]
    trim = int(round(cfg.trim_s * FPS))
    vx = prof[:, 0]
    for s, (lo, hi) in zip(segs, [(0.25, 1.0), (1.15, 2.1), (2.3, 4.5)], strict=True):
        inside = np.flatnonzero((vx >= lo) & (vx <= hi))
        first, last = inside[0], inside[-1] + 1
        exp_start = first + (trim if first > 0 else 0)
        exp_end = last - (trim if last < m.num_frames else 0)
        assert (s.start, s.end) == (exp_start, exp_end)
    # the centred window leaves a linear ramp unchanged; central differences of the integrated path
    # sample v half a frame early, so the crossings are at frame t*fps + 0.5
    assert segs[0].end == int(np.floor(2.4 * FPS + 0.5)) + 1 - trim
    assert segs[1].start == int(np.ceil(3.0 * FPS + 0.5)) + trim


def test_invalid_frames_cut_windows():
    m = straight_motion(lambda t: np.full_like(t, 1.5), 8.0)
    valid = m.valid.copy()
    valid[100:103] = False
    m = RobotMotion(m.fps, m.root_pos_w, m.root_quat_w, m.joint_pos, contacts=m.contacts, valid=valid)
    segs = segment_motion(m, SegmentConfig(), "m")
    assert len(segs) == 2 and segs[0].end <= 100 and segs[1].start >= 103


def test_joint_velocity_features_match_finite_differences():
    m = straight_motion(lambda t: np.full_like(t, 1.0), 3.0)
    f = motion_features(m)
    sl = layout_slices()
    assert f.shape == (m.num_frames, AMP_DIM) == (90, 47)
    fd = (m.joint_pos[2:] - m.joint_pos[:-2]) * FPS / 2
    np.testing.assert_allclose(f[1:-1, sl["joint_vel"]], fd, atol=1e-12)
    np.testing.assert_allclose(f[:, sl["root_lin_vel_b"]][:, 0], 1.0, atol=1e-9)
    np.testing.assert_allclose(f[:, sl["root_height"]][:, 0], 1.0)


def test_local_root_velocity_invariant_to_global_yaw():
    a = straight_motion(lambda t: 0.8 + 0.2 * np.sin(t), 4.0, yaw_rate=0.4)
    rot = yaw_quat(np.array(1.1))
    pos_b = a.root_pos_w @ np.array([[np.cos(1.1), -np.sin(1.1), 0], [np.sin(1.1), np.cos(1.1), 0], [0, 0, 1]]).T
    b = RobotMotion(a.fps, pos_b, quat_mul(np.broadcast_to(rot, a.root_quat_w.shape), a.root_quat_w), a.joint_pos)
    np.testing.assert_allclose(motion_features(a), motion_features(b), atol=1e-9)


def test_resample_uses_slerp_and_keeps_duration():
    a = straight_motion(lambda t: np.full_like(t, 1.0), 3.0, yaw_rate=0.5)
    r = resample(a, 50.0)
    assert r.fps == 50.0 and r.num_frames == int(np.floor((a.num_frames - 1) / FPS * 50)) + 1
    np.testing.assert_allclose(np.linalg.norm(r.root_quat_w, axis=1), 1.0, atol=1e-12)
    yaw = 2 * np.arctan2(r.root_quat_w[:, 3], r.root_quat_w[:, 0])
    np.testing.assert_allclose(yaw, 0.5 * np.arange(r.num_frames) / 50.0, atol=1e-9)


def test_no_transition_crosses_a_clip_boundary():
    a = straight_motion(lambda t: np.full_like(t, 1.0), 2.0)
    b = straight_motion(lambda t: np.full_like(t, -0.6), 2.0)
    buf = transitions([a, b], 50.0)
    assert buf.size == 2 * (int(np.floor((a.num_frames - 1) / FPS * 50)) + 1 - 1)
    boundary = np.flatnonzero(np.diff(buf.clip))[0]
    # the last pair of clip 0 and the first of clip 1 are not linked
    assert not np.allclose(buf.s_next[boundary], buf.s[boundary + 1])


def _inputs(tmp_path):
    out = []
    for name, v in (("slow.npz", 0.6), ("medium.npz", 1.5), ("fast.npz", 3.0), ("back.npz", -0.7)):
        m = straight_motion(lambda t, v=v: np.full_like(t, v), 5.0)
        p = write_motion(m, tmp_path / "in" / name)
        from motionkit.data.dataset import input_entry

        out.append(input_entry(p))
    return out


def test_dataset_is_reproducible_and_verified(tmp_path):
    inputs = _inputs(tmp_path)
    r1 = build_dataset(inputs, SegmentConfig(), root=tmp_path / "a")
    r2 = build_dataset(_inputs(tmp_path), SegmentConfig(), root=tmp_path / "b")
    assert r1.dataset_id == r2.dataset_id and r1.created and r2.created
    for f in r1.manifest["files"]:
        assert (r1.path / f).read_bytes() == (r2.path / f).read_bytes()
    assert (r1.path / "manifest.json").read_bytes() == (r2.path / "manifest.json").read_bytes()
    ds = load_dataset(r1.dataset_id, root=tmp_path / "a")
    assert set(ds.styles) == {"slow", "medium", "fast", "back"}
    s, s2 = ds.transitions(["slow", "back"])
    assert s.shape[1] == 47 and s.shape == s2.shape
    clip = ds.manifest["clips"][0]
    assert {"style", "source", "start", "end", "vx_range"} <= set(clip)
    assert ds.manifest["overlaps"] == []
    # changed config => new id; the old one stays readable
    r3 = build_dataset(inputs, SegmentConfig(min_duration_s=1.0), root=tmp_path / "a")
    assert r3.dataset_id != r1.dataset_id
    assert load_dataset(r1.dataset_id, root=tmp_path / "a").dataset_id == r1.dataset_id


def test_dataset_bad_input(tmp_path):
    inputs = _inputs(tmp_path)
    r = build_dataset(inputs, SegmentConfig(), root=tmp_path / "d")
    man = json.loads((r.path / "manifest.json").read_text())
    man["styles"]["slow"]["seconds"] = 99.0
    (r.path / "manifest.json").write_text(json.dumps(man))
    with pytest.raises(DatasetError, match="modified"):
        load_dataset(r.path)
    man["schema_version"] = 99
    (r.path / "manifest.json").write_text(json.dumps(man))
    with pytest.raises(DatasetError, match="schema version 99"):
        load_dataset(r.path)
    with pytest.raises(DatasetError, match="no clip"):
        plan_dataset([inputs[0]], SegmentConfig(min_duration_s=30.0))
    r2 = build_dataset([inputs[0]], SegmentConfig(), root=tmp_path / "e")
    with pytest.raises(DatasetError, match="no clip in style 'fast'"):
        load_dataset(r2.path).select(["fast"])
    with pytest.raises(MotionFormatError, match="NaN"):
        m = straight_motion(lambda t: np.full_like(t, 1.0), 3.0)
        jp = m.joint_pos.copy()
        jp[5, 3] = np.nan
        RobotMotion(m.fps, m.root_pos_w, m.root_quat_w, jp)


def test_interrupted_build_leaves_no_dataset(tmp_path, monkeypatch):
    """An interrupt after some of the dataset's files are on disk leaves neither the dataset nor a partial folder."""
    from pathlib import Path

    inputs = _inputs(tmp_path)
    real = Path.write_bytes
    written: list[Path] = []

    def interrupted(self, data):
        if written:
            raise KeyboardInterrupt
        written.append(self)
        return real(self, data)

    monkeypatch.setattr(Path, "write_bytes", interrupted)
    with pytest.raises(KeyboardInterrupt):
        build_dataset(inputs, SegmentConfig(), root=tmp_path / "x")
    assert written  # the build had begun writing
    assert not written[0].exists() and not any((tmp_path / "x").iterdir())


def test_segment_cli_and_dataset_cli(tmp_path, capsys):
    from motionkit.cli import main

    _inputs(tmp_path)
    assert main(["segment", "--by", "velocity", str(tmp_path / "in"), "--root", str(tmp_path / "ds")]) == 0
    out = capsys.readouterr().out
    assert "slow" in out and "dataset" in out
    assert main(["dataset", "list", "--root", str(tmp_path / "ds")]) == 0
    did = capsys.readouterr().out.split()[0]
    assert main(["dataset", "show", did, "--root", str(tmp_path / "ds")]) == 0
    assert "hashes verified" in capsys.readouterr().out


def _take_with(event: str, seconds: float = 9.0, fps: float = 30.0):
    """A 1.5 m/s walk (alternating contacts, 0.1 s double support) with a jump or a fall at 4-5 s."""
    import numpy as np

    from motionkit.robot.motion import RobotMotion
    from motionkit.rotations import quat_mul, yaw_quat

    n = int(seconds * fps)
    t = np.arange(n) / fps
    pos = np.stack([1.5 * t, np.zeros(n), np.full(n, 1.0)], -1)
    phase = (t * 1.8) % 1.0
    contacts = np.stack([phase < 0.55, (phase > 0.45) | (phase < 0.05)], -1)
    quat = yaw_quat(np.zeros(n))
    ev = (t >= 4.0) & (t < 5.0)
    if event == "jump":
        u = (t[ev] - 4.0) / 1.0
        pos[ev, 2] += 2.0 * u * (1 - u)  # up to +0.5 m
        contacts[ev] = False
    else:  # a fall forward: pitched over and down
        pitch = np.clip((t - 4.0) * 1.5, 0.0, 1.4)
        half = 0.5 * pitch[:, None]
        quat = quat_mul(quat, np.concatenate([np.cos(half), np.zeros_like(half), np.sin(half), np.zeros_like(half)], 1))
        pos[t >= 4.0, 2] = np.maximum(1.0 - 0.6 * (t[t >= 4.0] - 4.0), 0.3)
        pos[t >= 5.0, 0] = pos[t >= 5.0, 0][0]
    joints = 0.3 * np.sin(2 * np.pi * 1.8 * t)[:, None] * np.ones(19)
    return RobotMotion(fps, pos, quat, joints, contacts=contacts, valid=np.ones(n, bool))


@pytest.mark.parametrize("event", ["jump", "fall"])
def test_non_locomotion_is_kept_out_of_the_style_clips_and_recorded(event, tmp_path):
    import dataclasses

    from motionkit.data.dataset import build_dataset, input_entry
    from motionkit.data.formats import write_motion
    from motionkit.data.segment import SegmentConfig, non_locomotion, segment_motion

    m = _take_with(event)
    cfg = SegmentConfig(min_duration_s=1.0)
    reasons = non_locomotion(m, cfg)
    ev = slice(int(4.2 * 30), int(4.8 * 30))
    assert (reasons["flight"][ev].all() and reasons["height"][ev].any()) if event == "jump" else reasons["tilt"][ev].any()
    assert not any(r[: int(3.5 * 30)].any() for r in reasons.values())  # the walk before is locomotion
    kept = segment_motion(m, cfg, "take")
    assert kept and all(s.end <= 4.0 * 30 or s.start >= 5.0 * 30 for s in kept)  # no clip spans the event
    everything = segment_motion(m, dataclasses.replace(cfg, locomotion_only=False), "take")
    assert any(s.start < 4.5 * 30 < s.end for s in everything)  # without the filter the event is in a clip
    res = build_dataset([input_entry(write_motion(m, tmp_path / "take.npz"))], cfg, root=tmp_path / "ds")
    rec = res.manifest["non_locomotion"]["take.npz"]
    assert rec["dropped_s"] >= 0.6 and (rec["flight"] > 0.5 if event == "jump" else rec["tilt"] > 0.3)
