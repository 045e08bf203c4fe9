"""Exporters read by their consumers' own loading logic (reimplemented from each format's documented
layout), body positions compared with MuJoCo FK of the same qpos; alignment metadata; safe pickles."""

from __future__ import annotations

import json
import os
import pickle

import mujoco
import numpy as np
import pytest

from motionkit.data.formats import read_motion, sidecar_path, write_motion
from motionkit.errors import MotionFormatError
from motionkit.robot.h1 import load_h1
from motionkit.robot.motion import RobotMotion
from motionkit.rotations import quat_from_axis_angle, quat_mul, yaw_quat


def _motion(n: int = 40, fps: float = 30.0) -> RobotMotion:
    t = np.arange(n) / fps
    rng = np.random.default_rng(0)
    root = np.stack([0.8 * t, 0.1 * np.sin(t), 1.0 + 0.02 * np.sin(5 * t)], -1)
    tilt = quat_from_axis_angle(np.array([0.0, 1.0, 0.0]), 0.1 * np.sin(3 * t))
    quat = quat_mul(yaw_quat(0.4 * t), tilt)
    lim = load_h1().joint_limits
    joints = np.clip(0.3 * np.sin(t[:, None] * rng.uniform(1, 4, 19) + rng.uniform(0, 6, 19)), lim[:, 0], lim[:, 1])
    meta = {"source": "walk.bvh", "source_sha256": "ab" * 32, "source_start_frame": 31, "config_sha256": "cd" * 32}
    return RobotMotion(fps, root, quat, joints, meta=meta)


def _mujoco_bodies(qpos: np.ndarray) -> np.ndarray:
    """(T, nbody, 3) body positions by MuJoCo's own FK (world body included at 0)."""
    m = load_h1().model
    d = mujoco.MjData(m)
    out = np.zeros((len(qpos), m.nbody, 3))
    for i, q in enumerate(qpos):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        out[i] = d.xpos
    return out


def test_mjlab_npz_as_mjlab_motion_loader_reads_it(tmp_path):
    """mjlab's MotionLoader: np.load, then body arrays indexed by robot.find_bodies(body_names) over the robot's
    bodies (no world), anchor = the pelvis; joint arrays in the robot's joint order."""
    m = _motion()
    path = write_motion(m, tmp_path / "clip.mjlab.npz", "mjlab-npz")
    data = np.load(path)
    model = load_h1().model
    robot_bodies = [model.body(i).name for i in range(1, model.nbody)]  # what mjlab's entity exposes
    tracked = ["pelvis", "left_ankle_link", "right_elbow_link", "torso_link"]
    idx = [robot_bodies.index(b) for b in tracked]
    assert data["body_pos_w"].shape[1] == len(robot_bodies) == 20
    fps = float(data["fps"][0])
    assert fps == 50.0 and data["joint_pos"].shape[1] == 19
    # the same frames through MuJoCo: resample the source motion to 50 Hz, FK of its qpos
    from motionkit.data.features import resample

    ref = _mujoco_bodies(resample(m, fps).qpos())
    for b, k in zip(tracked, idx, strict=True):
        np.testing.assert_allclose(data["body_pos_w"][:, k], ref[:, model.body(b).id], atol=1e-9)
    np.testing.assert_allclose(data["body_pos_w"][:, robot_bodies.index("pelvis")], resample(m, fps).root_pos_w, atol=1e-12)
    # velocities consistent with positions (central differences inside the clip)
    fd = np.gradient(data["body_pos_w"], 1 / fps, axis=0)[2:-2]
    assert np.abs(fd - data["body_lin_vel_w"][2:-2]).max() < 0.05
    back = read_motion(path)
    np.testing.assert_allclose(back.root_pos_w, resample(m, fps).root_pos_w, atol=1e-12)
    assert back.meta["source_start_frame"] == 31


def test_gmr_pkl_as_gmr_loads_it(tmp_path):
    """GMR's loader: pickle.load -> dict; world body positions = root_pos + R(root_rot xyzw) local_body_pos."""
    from scipy.spatial.transform import Rotation

    m = _motion()
    path = write_motion(m, tmp_path / "clip.pkl", "gmr-pkl")
    with open(path, "rb") as f:
        g = pickle.load(f)  # the consumer's own (trusting) load
    assert g["fps"] == 30.0 and g["dof_pos"].shape == (40, 19)
    r = Rotation.from_quat(g["root_rot"])  # scipy takes xyzw
    world = g["root_pos"][:, None] + np.einsum("tij,tbj->tbi", r.as_matrix(), g["local_body_pos"])
    ref = _mujoco_bodies(m.qpos())
    model = load_h1().model
    for k, name in enumerate(g["link_body_list"]):
        np.testing.assert_allclose(world[:, k], ref[:, model.body(name).id], atol=1e-9)
    assert json.loads(g["motionkit_meta"])["source_start_frame"] == 31


def test_unitree_csv_as_unitree_viewer_reads_it(tmp_path):
    """Unitree's viewer: rows of xyz, quat xyzw, 19 joints -> MuJoCo qpos (wxyz) at 30 Hz."""
    m = _motion()
    path = write_motion(m, tmp_path / "clip.csv", "unitree-csv")
    rows = np.loadtxt(path, delimiter=",")
    qpos = np.concatenate([rows[:, :3], rows[:, [6, 3, 4, 5]], rows[:, 7:]], axis=1)
    np.testing.assert_allclose(_mujoco_bodies(qpos), _mujoco_bodies(m.qpos()), atol=2e-5)
    side = json.loads(sidecar_path(path).read_text())
    assert side["fps"] == 30.0 and side["source_start_frame"] == 31 and side["config_sha256"] == "cd" * 32
    assert read_motion(path).meta["source_start_frame"] == 31


def test_unitree_csv_is_always_30_hz(tmp_path):
    m = _motion(120, fps=60.0)
    notes: list[str] = []
    path = write_motion(m, tmp_path / "clip.csv", "unitree-csv", log=notes.append)
    rows = np.loadtxt(path, delimiter=",")
    assert len(rows) == 60 and "resampled" in notes[0]
    np.testing.assert_allclose(rows[10, :3], m.root_pos_w[20], atol=1e-6)
    assert json.loads(sidecar_path(path).read_text())["fps"] == 30.0


def test_outputs_follow_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        p = write_motion(_motion(5), tmp_path / "a.npz")
        assert (p.stat().st_mode & 0o777) == 0o644
        os.umask(0o077)
        q = write_motion(_motion(5), tmp_path / "b.npz")
        assert (q.stat().st_mode & 0o777) == 0o600
    finally:
        os.umask(old)


class _Evil:
    def __reduce__(self):
        return (os.system, ("echo pwned > /dev/null",))


def test_pickles_are_refused_unless_allowed_and_only_arrays_load(tmp_path):
    path = write_motion(_motion(), tmp_path / "clip.pkl", "gmr-pkl")
    with pytest.raises(MotionFormatError, match="allow-pickle"):
        read_motion(path)
    with pytest.warns(UserWarning, match="pickle"):
        back = read_motion(path, allow_pickle=True)
    np.testing.assert_allclose(back.joint_pos, _motion().joint_pos)
    evil = tmp_path / "evil.pkl"
    evil.write_bytes(pickle.dumps({"fps": 30.0, "x": _Evil()}))
    with pytest.warns(UserWarning), pytest.raises(MotionFormatError, match="posix.system|os.system|refusing"):
        read_motion(evil, allow_pickle=True)


@pytest.mark.parametrize("content", [b"", b"PK\x03\x04garbage", b"\x93NUMPY", b"not a zip at all"])
def test_corrupt_npz_is_a_typed_error(tmp_path, content):
    p = tmp_path / "bad.npz"
    p.write_bytes(content)
    with pytest.raises(MotionFormatError):
        read_motion(p)
