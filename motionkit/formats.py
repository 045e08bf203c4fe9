"""Readers and writers of robot motion files. The only place that knows other layouts.

- ``npz``: motionkit's own (all fields, contacts, meta as JSON).
- ``unitree-csv``: Unitree's LAFAN1 retarget layout, no header, 26 columns:
  root xyz, root quaternion **xyzw**, 19 joints (MJCF order).
- ``gmr-pkl``: GMR's pickle: fps, root_pos, root_rot (xyzw), dof_pos, local_body_pos, link_body_list.
- ``mjlab-npz``: mjlab's motion npz: fps, joint_pos, joint_vel, body_pos_w, body_quat_w (wxyz),
  body_lin_vel_w, body_ang_vel_w, resampled to ``fps`` (default 50).
"""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np

from motionkit.errors import MotionFormatError
from motionkit.io_utils import atomic_write, atomic_write_bytes, atomic_write_text, npz_bytes
from motionkit.robot import H1_JOINTS
from motionkit.robot_motion import RobotMotion

FORMATS = ("npz", "unitree-csv", "gmr-pkl", "mjlab-npz")
SUFFIX = {"npz": ".npz", "unitree-csv": ".csv", "gmr-pkl": ".pkl", "mjlab-npz": ".mjlab.npz"}
CSV_COLUMNS = 7 + len(H1_JOINTS)


def _wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    return q[..., [1, 2, 3, 0]]


def _xyzw_to_wxyz(q: np.ndarray) -> np.ndarray:
    return q[..., [3, 0, 1, 2]]


def write_motion(motion: RobotMotion, path: str | Path, fmt: str = "npz") -> Path:
    """Write ``motion`` atomically in ``fmt`` (one of :data:`FORMATS`)."""
    path = Path(path)
    if fmt == "npz":
        return atomic_write_bytes(path, motion_npz_bytes(motion))
    if fmt == "unitree-csv":
        return atomic_write_text(path, unitree_csv_text(motion))
    if fmt == "gmr-pkl":
        return atomic_write(path, lambda p: p.write_bytes(pickle.dumps(_gmr_dict(motion), protocol=4)))
    if fmt == "mjlab-npz":
        return atomic_write_bytes(path, _npz_bytes(_mjlab_dict(motion)))
    raise MotionFormatError(f"unknown format {fmt!r}; expected one of {FORMATS}")


def _npz_bytes(arrays: dict) -> bytes:
    return npz_bytes(arrays)


def motion_npz_bytes(motion: RobotMotion) -> bytes:
    """motionkit npz content (deterministic: same motion, same bytes)."""
    arrays = {
        "fps": np.array(motion.fps),
        "root_pos_w": motion.root_pos_w,
        "root_quat_w": motion.root_quat_w,
        "joint_pos": motion.joint_pos,
        "joint_names": np.array(motion.joint_names),
        "meta": np.array(json.dumps(motion.meta, sort_keys=True, default=str)),
    }
    if motion.contacts is not None:
        arrays["contacts"] = motion.contacts
    if motion.valid is not None:
        arrays["valid"] = motion.valid
    return _npz_bytes(arrays)


def unitree_csv_text(motion: RobotMotion) -> str:
    rows = np.concatenate([motion.root_pos_w, _wxyz_to_xyzw(motion.root_quat_w), motion.joint_pos], axis=1)
    return "\n".join(",".join(f"{v:.6f}" for v in r) for r in rows) + "\n"


def read_unitree_csv(path: str | Path, fps: float = 30.0) -> RobotMotion:
    """Read Unitree's CSV layout (see module doc)."""
    path = Path(path)
    lines = [ln for ln in path.read_text().splitlines() if ln.strip()]
    if not lines:
        raise MotionFormatError(f"{path}: empty CSV")
    rows = []
    for i, ln in enumerate(lines, start=1):
        parts = ln.split(",")
        if len(parts) != CSV_COLUMNS:
            raise MotionFormatError(f"{path}:{i}: {len(parts)} columns, expected {CSV_COLUMNS} (xyz, quat xyzw, 19 joints)")
        try:
            rows.append([float(p) for p in parts])
        except ValueError:
            raise MotionFormatError(f"{path}:{i}: non-numeric value") from None
    a = np.array(rows)
    q = _xyzw_to_wxyz(a[:, 3:7])  # kept as written (Unitree's are unit to 1e-6), so read -> write is identical
    return RobotMotion(fps, a[:, :3], q, a[:, 7:], meta={"source": str(path), "format": "unitree-csv"})


def _gmr_dict(motion: RobotMotion) -> dict:
    from motionkit.retarget.quality import robot_kinematics
    from motionkit.robot import load_h1

    h1 = load_h1()
    bodies = tuple(h1.body_names[1:])
    kin = robot_kinematics(motion, h1, bodies)
    from motionkit.rotations import quat_rotate_inv

    local = np.stack([quat_rotate_inv(motion.root_quat_w, kin.frames[b] - motion.root_pos_w) for b in bodies], 1)
    return {
        "fps": float(motion.fps),
        "root_pos": motion.root_pos_w.astype(np.float64),
        "root_rot": _wxyz_to_xyzw(motion.root_quat_w),
        "dof_pos": motion.joint_pos,
        "local_body_pos": local,
        "link_body_list": list(bodies),
    }


def _mjlab_dict(motion: RobotMotion, fps: float = 50.0) -> dict:
    import mujoco

    from motionkit.features import resample
    from motionkit.robot import load_h1
    from motionkit.rotations import angular_velocity_w

    h1 = load_h1()
    m = resample(motion, fps)
    mm = h1.model
    d = mujoco.MjData(mm)
    qpos = m.qpos()
    nb = mm.nbody
    pos = np.zeros((m.num_frames, nb, 3))
    quat = np.zeros((m.num_frames, nb, 4))
    for i, q in enumerate(qpos):
        d.qpos[:] = q
        mujoco.mj_kinematics(mm, d)
        pos[i] = d.xpos
        quat[i] = d.xquat
    dt = 1.0 / fps
    return {
        "fps": np.array([fps]),
        "joint_pos": m.joint_pos,
        "joint_vel": np.gradient(m.joint_pos, dt, axis=0),
        "body_pos_w": pos,
        "body_quat_w": quat,
        "body_lin_vel_w": np.gradient(pos, dt, axis=0),
        "body_ang_vel_w": angular_velocity_w(quat, dt),
    }


def read_motion(path: str | Path, fps: float | None = None) -> RobotMotion:
    """Read any motion this module writes (by suffix), or Unitree's CSV."""
    path = Path(path)
    if not path.is_file():
        raise MotionFormatError(f"{path}: no such file")
    name = path.name
    if name.endswith(".csv"):
        return read_unitree_csv(path, fps or 30.0)
    if name.endswith(".pkl"):
        with open(path, "rb") as f:
            g = pickle.load(f)
        try:
            return RobotMotion(
                float(g["fps"]), np.asarray(g["root_pos"]), _xyzw_to_wxyz(np.asarray(g["root_rot"])), np.asarray(g["dof_pos"])
            )
        except KeyError as exc:
            raise MotionFormatError(f"{path}: GMR pickle without {exc}") from None
    if name.endswith(".mjlab.npz"):
        with np.load(path) as z:
            rate = float(np.asarray(z["fps"]).ravel()[0])
            return RobotMotion(rate, z["body_pos_w"][:, 1], z["body_quat_w"][:, 1], z["joint_pos"])
    if name.endswith(".npz"):
        with np.load(path, allow_pickle=False) as z:
            if "root_pos_w" not in z:
                raise MotionFormatError(f"{path}: not a motionkit motion npz (no root_pos_w)")
            return RobotMotion(
                float(z["fps"]),
                z["root_pos_w"],
                z["root_quat_w"],
                z["joint_pos"],
                tuple(str(n) for n in z["joint_names"]),
                z["contacts"] if "contacts" in z else None,
                z["valid"] if "valid" in z else None,
                json.loads(str(z["meta"])) if "meta" in z else {},
            )
    raise MotionFormatError(f"{path}: unknown motion file type (expected {', '.join(SUFFIX.values())})")
