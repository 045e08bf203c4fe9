"""Quality metrics of an H1 motion, ours or made elsewhere (e.g. Unitree's CSV).

Every metric is a pure function of the motion (and optionally the source motion
and stance labels); :func:`evaluate` collects them into one flat dict.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from motionkit.retarget.config import RetargetConfig, preset_for
from motionkit.retarget.targets import Targets, build_targets
from motionkit.robot import H1Model, load_h1
from motionkit.robot_motion import RobotMotion
from motionkit.rotations import quat_rotate_inv, yaw_of, yaw_quat
from motionkit.skeleton import Motion

Array = NDArray[np.float64]

PENETRATION_TOL = 0.01
FLOAT_TOL = 0.02


@dataclass(frozen=True)
class Kinematics:
    """FK of a robot motion: body/site positions and lowest foot points."""

    frames: dict[str, Array]  # name -> (T, 3) world position
    pelvis_quat: Array  # (T, 4)
    soles: Array  # (T, 2) lowest foot collision point z
    feet_xy: Array  # (T, 2, 2) ankle-body horizontal positions


def robot_kinematics(motion: RobotMotion, h1: H1Model, names: tuple[str, ...]) -> Kinematics:
    """Run FK over every frame and record the named bodies/sites."""
    import mujoco

    from motionkit.retarget.pipeline import sole_heights

    m = h1.model
    d = mujoco.MjData(m)
    qpos = motion.qpos()
    out = {n: np.zeros((motion.num_frames, 3)) for n in names}
    is_site = {n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, n) >= 0 for n in names}
    feet = np.zeros((motion.num_frames, 2, 2))
    lid, rid = m.body("left_ankle_link").id, m.body("right_ankle_link").id
    for i, q in enumerate(qpos):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        for n in names:
            out[n][i] = d.site(n).xpos if is_site[n] else d.body(n).xpos
        feet[i, 0], feet[i, 1] = d.xpos[lid][:2], d.xpos[rid][:2]
    return Kinematics(out, motion.root_quat_w, sole_heights(h1, qpos), feet)


def detect_robot_stance(kin: Kinematics, fps: float) -> NDArray[np.bool_]:
    """Stance from the robot's own feet (used only when neither labels nor a source are given)."""
    from motionkit.retarget.contacts import clean_mask

    speed = np.linalg.norm(np.gradient(kin.feet_xy, 1.0 / fps, axis=0), axis=-1)
    st = (kin.soles < 0.04) & (speed < 0.3)
    return np.stack([clean_mask(st[:, k], 3, 2) for k in range(2)], -1)


def limit_violations(motion: RobotMotion, h1: H1Model, tol: float = 1e-6) -> tuple[int, float]:
    """(count of joint samples outside limits, max excess in rad)."""
    lo, hi = h1.joint_limits[:, 0], h1.joint_limits[:, 1]
    excess = np.maximum(lo - motion.joint_pos, 0) + np.maximum(motion.joint_pos - hi, 0)
    return int((excess > tol).sum()), float(excess.max(initial=0.0))


def smoothness(motion: RobotMotion) -> tuple[float, float]:
    """95th percentiles of |joint acceleration| (rad/s^2) and |joint jerk| (rad/s^3)."""
    q = motion.joint_pos
    dt = 1.0 / motion.fps
    if q.shape[0] < 4:
        return 0.0, 0.0
    acc = np.diff(q, 2, axis=0) / dt**2
    jerk = np.diff(q, 3, axis=0) / dt**3
    return float(np.percentile(np.abs(acc), 95)), float(np.percentile(np.abs(jerk), 95))


def contact_metrics(kin: Kinematics, stance: NDArray[np.bool_], fps: float) -> dict[str, float]:
    """Penetration, sliding and floating of the feet."""
    depth = np.maximum(-kin.soles, 0.0)
    speed = np.linalg.norm(np.gradient(kin.feet_xy, 1.0 / fps, axis=0), axis=-1)  # (T, 2)
    st = stance.astype(bool)
    n_st = int(st.sum())
    return {
        "penetration_max_m": float(depth.max(initial=0.0)),
        "penetration_frac_gt_1cm": float((depth.max(axis=1) > PENETRATION_TOL).mean()),
        "foot_slide_mps": float(speed[st].mean()) if n_st else 0.0,
        "floating_frac_gt_2cm": float((kin.soles[st] > FLOAT_TOL).mean()) if n_st else 0.0,
        "stance_frac": float(st.mean()),
    }


def keypoint_errors(kin: Kinematics, tg: Targets, cfg: RetargetConfig) -> dict[str, float]:
    """Mean distance (m) of robot keypoints to the scaled human keypoints ``tg``, pelvis-relative.

    Both sides are expressed relative to their pelvis and rotated into their own
    heading frame, so a global shift or turn of either clip does not count.
    Reported per body group and overall.
    """
    n = min(tg.positions_w.shape[0], next(iter(kin.frames.values())).shape[0])
    names = [t.robot_frame for t in cfg.targets]
    k_pel = names.index("pelvis")
    hq_r = yaw_quat(yaw_of(kin.pelvis_quat[:n]))
    hq_h = yaw_quat(yaw_of(tg.quats_w[:n, k_pel]))
    errs: dict[str, list[float]] = {}
    for k, t in enumerate(cfg.targets):
        if t.position_weight <= 0 or t.robot_frame == "pelvis":
            continue
        r = quat_rotate_inv(hq_r, kin.frames[t.robot_frame][:n] - kin.frames["pelvis"][:n])
        h = quat_rotate_inv(hq_h, tg.positions_w[:n, k] - tg.positions_w[:n, k_pel])
        e = np.linalg.norm(r - h, axis=-1)
        errs.setdefault(t.group, []).append(float(e.mean()))
        errs.setdefault("all", []).append(float(e.mean()))
    return {f"keypoint_err_{g}_m": float(np.mean(v)) for g, v in errs.items()}


def evaluate(
    motion: RobotMotion,
    source: Motion | None = None,
    cfg: RetargetConfig | None = None,
    h1: H1Model | None = None,
    stance: NDArray[np.bool_] | None = None,
    source_start: int | None = None,
) -> dict[str, float]:
    """All metrics of ``motion``. Stance comes from ``stance``, else the source, else the motion's labels, else its own feet.

    ``source_start`` is the source frame of the motion's first frame (default: the
    motion's ``meta['source_start_frame']``, 0 for motions made elsewhere).
    """
    h1 = h1 or load_h1()
    if source is not None:
        start = source_start if source_start is not None else int(motion.meta.get("source_start_frame", 0))
        source = source.slice(start, start + motion.num_frames)
    cfg = cfg or preset_for(source.mapping.name if source is not None and source.mapping else None)
    names = tuple(dict.fromkeys(["pelvis", *(t.robot_frame for t in cfg.targets)]))
    kin = robot_kinematics(motion, h1, names)
    targets = build_targets(source, cfg, h1) if source is not None else None  # built once: stance and keypoints
    if stance is None and targets is not None:
        stance = targets.stance
    if stance is None:
        stance = motion.contacts
    if stance is None:
        stance = detect_robot_stance(kin, motion.fps)
    n = min(stance.shape[0], motion.num_frames)
    kin_n = Kinematics({k: v[:n] for k, v in kin.frames.items()}, kin.pelvis_quat[:n], kin.soles[:n], kin.feet_xy[:n])
    count, excess = limit_violations(motion, h1)
    acc, jerk = smoothness(motion)
    out: dict[str, float] = {
        "frames": float(motion.num_frames),
        "limit_violations": float(count),
        "limit_max_excess_rad": excess,
        **contact_metrics(kin_n, stance[:n], motion.fps),
        "acc_p95": acc,
        "jerk_p95": jerk,
    }
    if targets is not None:
        out.update(keypoint_errors(kin_n, targets, cfg))
    return out
