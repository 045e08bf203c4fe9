"""Synthetic BVH: a LaFAN1-style skeleton walking at a chosen speed, in a chosen gait style.

Nothing in the repository needs licensed mocap: tests and the demo make their
own clips here. The gait is parametric (sinusoidal hips, knees, ankles and arm
swing); the pelvis height is set per frame so the lower foot touches the floor,
and the hip amplitude is chosen so that the stance foot moves backwards at the
walking speed (little sliding).

Gait styles (:data:`GAIT_STYLES`): ``normal``; ``limp``, a stiff right knee (a quarter of the
normal swing flexion, the leg swung out sideways to clear the floor) and a shorter stance on that
side (the stride's phase runs faster while the right foot is down); ``arms_high``, elbows bent
about 90 degrees with the upper arms raised forward and out, swinging less.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from motionkit.io_utils import atomic_write_text
from motionkit.source.fk import euler_quats_soa, skeleton_transforms

# (name, parent, offset in cm, Y-up rest pose = T-pose, forward +Z, left +X)
LAFAN_LIKE: tuple[tuple[str, str | None, tuple[float, float, float]], ...] = (
    ("Hips", None, (0.0, 0.0, 0.0)),
    ("LeftUpLeg", "Hips", (9.0, -5.0, 0.0)),
    ("LeftLeg", "LeftUpLeg", (0.0, -43.5, 0.0)),
    ("LeftFoot", "LeftLeg", (0.0, -42.4, 0.0)),
    ("LeftToe", "LeftFoot", (0.0, -6.0, 14.0)),
    ("RightUpLeg", "Hips", (-9.0, -5.0, 0.0)),
    ("RightLeg", "RightUpLeg", (0.0, -43.5, 0.0)),
    ("RightFoot", "RightLeg", (0.0, -42.4, 0.0)),
    ("RightToe", "RightFoot", (0.0, -6.0, 14.0)),
    ("Spine", "Hips", (0.0, 10.0, 0.0)),
    ("Spine1", "Spine", (0.0, 12.0, 0.0)),
    ("Spine2", "Spine1", (0.0, 12.0, 0.0)),
    ("Neck", "Spine2", (0.0, 16.0, 0.0)),
    ("Head", "Neck", (0.0, 9.0, 0.0)),
    ("LeftShoulder", "Spine2", (4.0, 12.0, 0.0)),
    ("LeftArm", "LeftShoulder", (13.0, 0.0, 0.0)),
    ("LeftForeArm", "LeftArm", (28.0, 0.0, 0.0)),
    ("LeftHand", "LeftForeArm", (25.0, 0.0, 0.0)),
    ("RightShoulder", "Spine2", (-4.0, 12.0, 0.0)),
    ("RightArm", "RightShoulder", (-13.0, 0.0, 0.0)),
    ("RightForeArm", "RightArm", (-28.0, 0.0, 0.0)),
    ("RightHand", "RightForeArm", (-25.0, 0.0, 0.0)),
)


@dataclass(frozen=True)
class GaitConfig:
    """Parameters of the synthetic walk. Defaults make 4 s of 1 m/s forward walking."""

    speed: float = 1.0
    """Forward speed along the heading in m/s; negative walks backwards."""
    duration: float = 4.0
    """Length of the clip in seconds (T-pose frame excluded)."""
    fps: float = 30.0
    """Frame rate of the file."""
    yaw_rate: float = 0.0
    """Turning rate in rad/s (heading changes linearly)."""
    tpose: bool = True
    """Start with one T-pose frame, as full LaFAN1 takes do."""
    seed: int = 0
    """Seed of the small per-joint noise (0.3 degrees) that keeps the data non-trivial."""
    style: str = "normal"
    """Gait style, one of :data:`GAIT_STYLES` (see the module doc)."""

    def __post_init__(self) -> None:
        if self.style not in GAIT_STYLES:
            raise ValueError(f"gait style {self.style!r} is not one of {GAIT_STYLES}")
        if not (self.fps > 0 and self.duration * self.fps >= 2):
            raise ValueError(f"a synthetic walk needs at least 2 frames: duration {self.duration} s at {self.fps} fps")


GAIT_STYLES = ("normal", "limp", "arms_high")
LIMP_KNEE = 0.25
"""Share of the normal swing knee flexion that the limp's stiff (right) knee keeps."""
LIMP_WARP = 0.6
"""Phase warp of the limp, phase + w sin(phase): the right stance half of the stride runs faster."""


def _step_frequency(speed: float) -> float:
    return 0.8 + 0.35 * min(abs(speed), 3.0)  # Hz, one stride = two steps


def _joint_angles(cfg: GaitConfig, t: np.ndarray, amp: float) -> np.ndarray:
    """Euler (Z, Y, X) radians (T, J, 3) of the gait at hip-pitch amplitude ``amp`` (heading excluded)."""
    w = 2 * np.pi * _step_frequency(cfg.speed)
    ph = w * t
    if cfg.style == "limp":  # faster through phase 0, the right leg's stance: a shorter stance on the stiff side
        ph = ph + LIMP_WARP * np.sin(ph)
    idx = {name: k for k, (name, _, _) in enumerate(LAFAN_LIKE)}
    eul = np.zeros((len(t), len(LAFAN_LIKE), 3))
    for side, sgn in (("Left", 1.0), ("Right", -1.0)):
        p = ph + (0.0 if sgn > 0 else np.pi)
        hip = -amp * np.sin(p)  # negative X rotation swings the leg forward
        swing = np.clip(np.cos(p), 0, None) if cfg.speed >= 0 else np.clip(-np.cos(p), 0, None)
        stiff = cfg.style == "limp" and sgn < 0
        flex = (1.6 * abs(amp) + 0.55) * (LIMP_KNEE if stiff else 1.0)
        knee = 0.08 + flex * swing**2  # about 55 deg of swing knee flexion at 1.2 m/s
        eul[:, idx[f"{side}UpLeg"], 2] = hip - 0.5 * knee * 0.4
        if stiff:  # circumduction: the stiff leg swings out sideways (about Z) to clear the floor
            eul[:, idx[f"{side}UpLeg"], 0] = -sgn * 0.25 * swing
        eul[:, idx[f"{side}Leg"], 2] = knee
        eul[:, idx[f"{side}Foot"], 2] = -hip * 0.3 - 0.5 * knee * 0.3
        # arms hang down (about Z) and swing opposite to the leg (about X)
        high = cfg.style == "arms_high"
        eul[:, idx[f"{side}Arm"], 0] = -sgn * np.deg2rad(45.0 if high else 80.0)
        eul[:, idx[f"{side}Arm"], 2] = (0.3 if high else 0.6) * amp * np.sin(p) - (0.5 if high else 0.0)
        eul[:, idx[f"{side}ForeArm"], 1] = sgn * np.deg2rad(-20.0 if high else 20.0)
    eul[:, idx["Spine"], 0] = 0.02 * np.sin(2 * ph)
    return eul


def _feet_lows(pos: np.ndarray) -> np.ndarray:
    """(T, 2) lowest foot point height (cm) per foot: heel (ankle - 8 cm) or toe (- 3 cm)."""
    idx = {name: k for k, (name, _, _) in enumerate(LAFAN_LIKE)}
    return np.stack(
        [np.minimum(pos[:, idx[f"{s}Foot"], 1] - 8.0, pos[:, idx[f"{s}Toe"], 1] - 3.0) for s in ("Left", "Right")], -1
    )


def _planted_root(eul: np.ndarray, yaw: np.ndarray, fps: float) -> np.ndarray:
    """Root path (T, 3) cm that keeps the lower (stance) foot still on the floor: the pelvis moves by
    the stance foot's motion relative to it, as in real walking."""
    idx = {name: k for k, (name, _, _) in enumerate(LAFAN_LIKE)}
    local = _fk_cm(np.zeros((eul.shape[0], 3)), eul)  # root at the origin, heading applied by the Hips yaw channel
    lows = _feet_lows(local)
    stance = np.argmin(lows, axis=1)  # 0 left, 1 right
    feet = np.stack([local[:, idx["LeftFoot"]], local[:, idx["RightFoot"]]], 1)  # (T, 2, 3)
    rel = feet[np.arange(len(stance)), stance]  # stance ankle relative to the root (world axes, Y-up)
    d = np.diff(rel, axis=0)
    same = stance[1:] == stance[:-1]
    d[~same] = np.where(same.any(), d[same].mean(0) if same.any() else 0.0, 0.0)  # a foot switch: keep the mean step
    root = np.zeros((eul.shape[0], 3))
    root[1:, 0] = -np.cumsum(d[:, 0])
    root[1:, 2] = -np.cumsum(d[:, 2])
    root[:, 1] = -lows.min(axis=1)  # the lower foot touches the floor
    return root


def gait_channels(cfg: GaitConfig) -> tuple[np.ndarray, np.ndarray]:
    """Root positions (T, 3) cm and Euler ZYX degrees (T, J, 3), Y-up, for the gait.

    The stance foot is planted: the pelvis path is driven by the legs, and the hip amplitude is
    tuned (three fixed-point steps) so that the mean speed is ``cfg.speed``.
    """
    n = int(round(cfg.duration * cfg.fps))
    t = np.arange(n) / cfg.fps
    w = 2 * np.pi * _step_frequency(cfg.speed)
    leg = 0.859  # m, hip to ankle
    amp = float(np.clip(cfg.speed / (leg * w), -0.6, 0.6))  # hip pitch amplitude (rad), first guess
    yaw = cfg.yaw_rate * t
    idx = {name: k for k, (name, _, _) in enumerate(LAFAN_LIKE)}
    rng = np.random.default_rng(cfg.seed)
    for _ in range(3):
        eul = _joint_angles(cfg, t, amp)
        eul[:, idx["Hips"], 1] = yaw  # rotation about Y = heading in Y-up
        root_cm = _planted_root(eul, yaw, cfg.fps)
        dist = root_cm[-1, [0, 2]] - root_cm[0, [0, 2]]
        heading = np.array([np.sin(yaw).mean(), np.cos(yaw).mean()])
        if cfg.yaw_rate == 0:
            along = float(dist @ heading)
        else:  # each frame's step along that frame's heading: the sign says forwards or backwards
            steps = np.diff(root_cm[:, [0, 2]], axis=0)
            along = float(np.sum(steps[:, 0] * np.sin(yaw[:-1]) + steps[:, 1] * np.cos(yaw[:-1])))
        achieved = along / 100.0 / max(t[-1], 1e-9)
        if abs(achieved) < 1e-6 or cfg.speed == 0:
            break
        amp = float(np.clip(amp * cfg.speed / achieved, -0.8, 0.8))
    eul = _joint_angles(cfg, t, amp)
    eul += np.deg2rad(0.3) * rng.standard_normal(eul.shape) * (eul != 0)
    eul[:, idx["Hips"], 1] = yaw
    root_cm = _planted_root(eul, yaw, cfg.fps)
    nj = len(LAFAN_LIKE)
    if cfg.tpose:
        tpose_root = np.array([[0.0, 0.0, 0.0]])
        tpose_eul = np.zeros((1, nj, 3))
        tpose_root[0, 1] = -_fk_cm(np.zeros((1, 3)), tpose_eul)[0, :, 1].min() + 8.0
        root_cm = np.concatenate([tpose_root, root_cm])
        eul = np.concatenate([tpose_eul, eul])
    return root_cm, np.rad2deg(eul)


def _fk_cm(root_cm: np.ndarray, eul_rad: np.ndarray) -> np.ndarray:
    parents = np.array([-1 if p is None else [n for n, _, _ in LAFAN_LIKE].index(p) for _, p, _ in LAFAN_LIKE])
    offsets = np.array([o for _, _, o in LAFAN_LIKE], dtype=float)
    q = euler_quats_soa("ZYX", eul_rad.transpose(2, 1, 0)).transpose(2, 1, 0)
    lp = np.broadcast_to(offsets, root_cm.shape[:1] + offsets.shape).copy()
    lp[:, 0] = root_cm
    pos, _ = skeleton_transforms(parents, q, lp)
    return pos


def gait_bvh_text(cfg: GaitConfig = GaitConfig()) -> str:
    """The synthetic walk as BVH text (centimetres, Y-up, ZYX, LaFAN1 joint names)."""
    root_cm, eul_deg = gait_channels(cfg)
    children: dict[str | None, list[int]] = {}
    for k, (_, parent, _) in enumerate(LAFAN_LIKE):
        children.setdefault(parent, []).append(k)
    lines = ["HIERARCHY"]

    def emit(k: int, depth: int) -> None:
        name, parent, off = LAFAN_LIKE[k]
        ind = "\t" * depth
        lines.append(f"{ind}{'ROOT' if parent is None else 'JOINT'} {name}")
        lines.append(f"{ind}{{")
        lines.append(f"{ind}\tOFFSET {off[0]:.6f} {off[1]:.6f} {off[2]:.6f}")
        if parent is None:
            lines.append(f"{ind}\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation")
        else:
            lines.append(f"{ind}\tCHANNELS 3 Zrotation Yrotation Xrotation")
        kids = children.get(name, [])
        for c in kids:
            emit(c, depth + 1)
        if not kids:
            lines.append(f"{ind}\tEnd Site")
            lines.append(f"{ind}\t{{")
            lines.append(f"{ind}\t\tOFFSET 0.000000 0.000000 0.000000")
            lines.append(f"{ind}\t}}")
        lines.append(f"{ind}}}")

    emit(0, 0)
    lines.append("MOTION")
    lines.append(f"Frames: {root_cm.shape[0]}")
    lines.append(f"Frame Time: {1.0 / cfg.fps:.6f}")
    for r, e in zip(root_cm, eul_deg, strict=True):
        vals = list(r) + [v for joint in e for v in joint]
        lines.append(" ".join(f"{v:.6f}" for v in vals))
    return "\n".join(lines) + "\n"


def write_gait_bvh(path: str | Path, cfg: GaitConfig = GaitConfig()) -> Path:
    """Write :func:`gait_bvh_text` to ``path`` atomically and return the path."""

    return atomic_write_text(Path(path), gait_bvh_text(cfg))
