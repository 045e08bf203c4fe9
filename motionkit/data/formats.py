"""Readers and writers of robot motion files. The only place that knows other layouts.

- ``npz``: motionkit's own (all fields, contacts, meta as JSON).
- ``unitree-csv``: Unitree's LAFAN1 retarget layout, no header, 26 columns:
  root xyz, root quaternion **xyzw**, 19 joints (MJCF order), always 30 Hz.
- ``gmr-pkl``: GMR's pickle: fps, root_pos, root_rot (xyzw), dof_pos, local_body_pos, link_body_list
  (plus ``motionkit_meta``, a JSON string GMR ignores).
- ``mjlab-npz``: mjlab's motion npz, as its ``MotionLoader`` indexes it: fps, joint_pos, joint_vel
  (MJCF joint order), body_pos_w, body_quat_w (wxyz), body_lin_vel_w, body_ang_vel_w over the
  robot's 20 bodies in MJCF order, pelvis first (no world body), resampled to ``fps`` (default 50).

Every format keeps its alignment with the source: the first source frame, the fps and the config
hash travel inside the file (npz meta, ``motionkit_meta``) or, for the CSV, in a sidecar
``<file>.json``. Pickles are never loaded unless asked (``allow_pickle=True``), and then only
numpy arrays and plain containers are accepted.
"""

from __future__ import annotations

import io
import json
import pickle
import warnings
from pathlib import Path

import numpy as np

from motionkit.data.features import resample
from motionkit.errors import MotionFormatError
from motionkit.io_utils import atomic_write_bytes, atomic_write_text, npz_bytes
from motionkit.robot.h1 import H1_JOINTS, h1_tree
from motionkit.robot.kinematics import body_velocities, forward_kinematics
from motionkit.robot.motion import RobotMotion
from motionkit.rotations import angular_velocity_w, quat_rotate_inv, wxyz_to_xyzw, xyzw_to_wxyz

FORMATS = ("npz", "unitree-csv", "gmr-pkl", "mjlab-npz")
SUFFIX = {"npz": ".npz", "unitree-csv": ".csv", "gmr-pkl": ".pkl", "mjlab-npz": ".mjlab.npz"}
CSV_COLUMNS = 7 + len(H1_JOINTS)
UNITREE_CSV_FPS = 30.0
"""Unitree's LAFAN1 retargets (and their viewer) are 30 Hz."""
ALIGNMENT_KEYS = ("source", "source_sha256", "source_start_frame", "source_fps", "config_sha256", "fps")
"""What a sidecar / embedded meta records so the file can be lined up with its source."""


def alignment_meta(motion: RobotMotion) -> dict:
    """The alignment facts of ``motion`` (see :data:`ALIGNMENT_KEYS`)."""
    out = {k: motion.meta[k] for k in ALIGNMENT_KEYS if k in motion.meta}
    out["fps"] = motion.fps
    return out


def sidecar_path(path: str | Path) -> Path:
    p = Path(path)
    return p.with_name(p.name + ".json")


def write_motion(motion: RobotMotion, path: str | Path, fmt: str = "npz", log=None) -> Path:
    """Write ``motion`` atomically in ``fmt`` (one of :data:`FORMATS`).

    ``log(message)`` receives notes such as a resampling to the format's fixed rate.
    """
    path = Path(path)
    if fmt == "npz":
        return atomic_write_bytes(path, motion_npz_bytes(motion))
    if fmt == "unitree-csv":
        m = motion
        if abs(motion.fps - UNITREE_CSV_FPS) > 1e-6:
            m = resample(motion, UNITREE_CSV_FPS)
            if log is not None:
                log(f"{path.name}: resampled {motion.fps:g} Hz -> {UNITREE_CSV_FPS:g} Hz (Unitree CSV is 30 Hz)")
        side = {**alignment_meta(m), "format": "unitree-csv", "columns": "root xyz, root quat xyzw, 19 joints (MJCF order)"}
        atomic_write_text(sidecar_path(path), json.dumps(side, indent=1, sort_keys=True, default=str) + "\n")
        return atomic_write_text(path, unitree_csv_text(m))
    if fmt == "gmr-pkl":
        return atomic_write_bytes(path, pickle.dumps(_gmr_dict(motion), protocol=4))
    if fmt == "mjlab-npz":
        return atomic_write_bytes(path, npz_bytes(_mjlab_dict(motion)))
    raise MotionFormatError(f"unknown format {fmt!r}; expected one of {FORMATS}")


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
    return npz_bytes(arrays)


def unitree_csv_text(motion: RobotMotion) -> str:
    rows = np.concatenate([motion.root_pos_w, wxyz_to_xyzw(motion.root_quat_w), motion.joint_pos], axis=1)
    return "\n".join(",".join(f"{v:.6f}" for v in r) for r in rows) + "\n"


MAX_POSITION_M = 1e4
"""Root positions beyond this (m) are refused as corrupt."""


def check_motion_values(rows: np.ndarray, path: Path) -> None:
    """Refuse CSV rows (xyz, quat xyzw, 19 joints) that no motion has: non-finite values, positions beyond
    :data:`MAX_POSITION_M`, zero-norm root quaternions."""
    if not np.isfinite(rows).all():
        raise MotionFormatError(f"{path}: non-finite values (row {int(np.argmax(~np.isfinite(rows).all(1))) + 1})")
    far = np.abs(rows[:, :3]).max(axis=1) > MAX_POSITION_M
    if far.any():
        raise MotionFormatError(f"{path}:{int(np.argmax(far)) + 1}: root position beyond {MAX_POSITION_M:g} m")
    norm = np.linalg.norm(rows[:, 3:7], axis=1)
    if (norm < 1e-6).any():
        raise MotionFormatError(f"{path}:{int(np.argmax(norm < 1e-6)) + 1}: zero root quaternion")


def read_unitree_csv(path: str | Path, fps: float | None = None) -> RobotMotion:
    """Read Unitree's CSV layout (see module doc); a motionkit sidecar supplies fps and alignment."""
    path = Path(path)
    try:
        lines = [ln for ln in path.read_text().splitlines() if ln.strip()]
    except UnicodeDecodeError:
        raise MotionFormatError(f"{path}: not a text CSV (binary content)") from None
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
    check_motion_values(a, path)
    q = xyzw_to_wxyz(a[:, 3:7])  # kept as written (Unitree's are unit to 1e-6), so read -> write is identical
    meta: dict = {"source_file": str(path), "format": "unitree-csv"}
    side = sidecar_path(path)
    if side.is_file():
        try:
            meta.update(json.loads(side.read_text()))
        except json.JSONDecodeError as exc:
            raise MotionFormatError(f"{side}: unreadable sidecar ({exc})") from None
    rate = fps if fps is not None else float(meta.get("fps", UNITREE_CSV_FPS))
    return RobotMotion(rate, a[:, :3], q, a[:, 7:], meta=meta)


def _gmr_dict(motion: RobotMotion) -> dict:

    tree = h1_tree()
    poses = forward_kinematics(tree, motion.qpos())
    bodies = list(tree.body_names[1:])
    local = quat_rotate_inv(motion.root_quat_w[:, None], poses.pos_w[:, 1:] - motion.root_pos_w[:, None])
    return {
        "fps": float(motion.fps),
        "root_pos": motion.root_pos_w.astype(np.float64),
        "root_rot": wxyz_to_xyzw(motion.root_quat_w),
        "dof_pos": motion.joint_pos,
        "local_body_pos": local,
        "link_body_list": bodies,
        "motionkit_meta": json.dumps(alignment_meta(motion), sort_keys=True, default=str),
    }


def mjlab_bodies() -> tuple[str, ...]:
    """The body order of mjlab's arrays: the robot's bodies in MJCF order, pelvis first (no world)."""

    return h1_tree().body_names[1:]


def _mjlab_dict(motion: RobotMotion, fps: float = 50.0) -> dict:

    m = resample(motion, fps)
    dt = 1.0 / fps
    tree = h1_tree()
    qpos = m.qpos()
    qvel = np.concatenate(
        [
            np.gradient(m.root_pos_w, dt, axis=0),
            quat_rotate_inv(m.root_quat_w, angular_velocity_w(m.root_quat_w, dt)),  # free joint: body-frame angular
            np.gradient(m.joint_pos, dt, axis=0),
        ],
        axis=1,
    )
    poses = forward_kinematics(tree, qpos)
    tw = body_velocities(tree, poses, qvel)
    return {
        "fps": np.array([fps]),
        "joint_pos": m.joint_pos,
        "joint_vel": qvel[:, 6:],
        "body_pos_w": poses.pos_w[:, 1:],
        "body_quat_w": poses.quat_w[:, 1:],
        "body_lin_vel_w": tw.lin_w[:, 1:],
        "body_ang_vel_w": tw.ang_w[:, 1:],
        "motionkit_meta": np.array(json.dumps(alignment_meta(m), sort_keys=True, default=str)),
    }


class _ArraysOnly(pickle.Unpickler):
    """Unpickles numpy arrays, dtypes and builtin containers; refuses every other global."""

    ALLOWED = {
        ("numpy", "ndarray"),
        ("numpy", "dtype"),
        ("numpy.core.multiarray", "_reconstruct"),
        ("numpy._core.multiarray", "_reconstruct"),
        ("numpy.core.multiarray", "scalar"),
        ("numpy._core.multiarray", "scalar"),
        ("builtins", "list"),
        ("builtins", "dict"),
        ("builtins", "tuple"),
        ("collections", "OrderedDict"),
    }

    def find_class(self, module: str, name: str):
        if (module, name) not in self.ALLOWED:
            raise pickle.UnpicklingError(f"refusing to load {module}.{name}")
        return super().find_class(module, name)


def _read_gmr_pkl(path: Path, allow_pickle: bool) -> RobotMotion:
    if not allow_pickle:
        raise MotionFormatError(
            f"{path}: pickle files can run code when loaded; pass --allow-pickle (allow_pickle=True) for files you trust"
        )
    warnings.warn(f"{path}: loading a pickle (numpy arrays and plain containers only)", stacklevel=3)
    try:
        g = _ArraysOnly(io.BytesIO(path.read_bytes())).load()
    except Exception as exc:  # truncated, foreign or refused content
        raise MotionFormatError(f"{path}: not a readable GMR pickle ({type(exc).__name__}: {exc})") from None
    if not isinstance(g, dict):
        raise MotionFormatError(f"{path}: GMR pickle is not a dict")
    try:
        meta = json.loads(g["motionkit_meta"]) if isinstance(g.get("motionkit_meta"), str) else {}
        return RobotMotion(
            float(g["fps"]), np.asarray(g["root_pos"], float), xyzw_to_wxyz(np.asarray(g["root_rot"], float)),
            np.asarray(g["dof_pos"], float), meta=meta,
        )  # fmt: skip
    except KeyError as exc:
        raise MotionFormatError(f"{path}: GMR pickle without {exc}") from None
    except (TypeError, ValueError) as exc:
        raise MotionFormatError(f"{path}: GMR pickle with bad arrays ({exc})") from None


def _read_npz(path: Path) -> dict[str, np.ndarray]:
    try:
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except Exception as exc:  # zipfile, ValueError (pickled object arrays), OSError, EOFError
        raise MotionFormatError(f"{path}: not a readable npz ({type(exc).__name__}: {exc})") from None


def _read_mjlab(z: dict[str, np.ndarray], path: Path) -> RobotMotion:
    for k in ("fps", "joint_pos", "body_pos_w", "body_quat_w"):
        if k not in z:
            raise MotionFormatError(f"{path}: mjlab motion npz without {k!r}")
    rate = float(np.asarray(z["fps"]).ravel()[0])
    meta = json.loads(str(z["motionkit_meta"])) if "motionkit_meta" in z else {}
    return RobotMotion(rate, z["body_pos_w"][:, 0], z["body_quat_w"][:, 0], z["joint_pos"], meta=meta)


def read_motion(path: str | Path, fps: float | None = None, allow_pickle: bool = False) -> RobotMotion:
    """Read any motion this module writes (by suffix), or Unitree's CSV. Bad files raise MotionFormatError."""
    path = Path(path)
    if not path.is_file():
        raise MotionFormatError(f"{path}: no such file")
    name = path.name
    if name.endswith(".csv"):
        return read_unitree_csv(path, fps)
    if name.endswith(".pkl"):
        return _read_gmr_pkl(path, allow_pickle)
    if name.endswith(".npz"):
        z = _read_npz(path)
        if name.endswith(".mjlab.npz") or ("body_pos_w" in z and "root_pos_w" not in z):
            return _read_mjlab(z, path)
        if "root_pos_w" not in z:
            raise MotionFormatError(f"{path}: not a motionkit motion npz (no root_pos_w)")
        try:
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
        except (KeyError, TypeError, ValueError) as exc:
            raise MotionFormatError(f"{path}: malformed motionkit npz ({type(exc).__name__}: {exc})") from None
    raise MotionFormatError(f"{path}: unknown motion file type (expected {', '.join(SUFFIX.values())})")
