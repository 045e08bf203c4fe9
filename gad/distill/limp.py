"""The paper's limping figure on data the project makes itself: a walking teacher plus limping clips.

:func:`make_dataset` writes synthetic limp walks (:mod:`motionkit.source.synthetic`, style ``limp``: a stiff
right knee, a shorter stance on that side), retargets them and builds their dataset; :func:`train` trains a GAD
student on it from the committed teacher; :func:`measure` rolls a policy at the clips' command (three
push-free 500-step episodes) and reports its left/right asymmetry (stance-time ratio, knee flexion range ratio,
:class:`gad.metrics.style_metric.Asymmetry`) beside the clips' and the teacher's (:class:`LimpReport`;
``moved`` is how far the student went from the teacher's value towards the clips', 1 = all the way);
:func:`figure` draws the three filmstrips. ``python -m gad.limp`` is its command line.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from gad.checkpoint import PRETRAINED_TEACHER, resolve_teacher
from gad.distill.student import StudentConfig, train_student
from gad.metrics.style_metric import Asymmetry, gait_asymmetry
from gad.metrics.style_report import style_commands
from gad.policy import Policy, load_policy
from gad.views.showcase import rollout_motion
from motionkit.data.dataset import build_dataset, input_entry, load_dataset
from motionkit.data.formats import write_motion
from motionkit.data.segment import SegmentConfig
from motionkit.retarget import RetargetConfig, retarget
from motionkit.retarget.config import PRESETS, at_fps
from motionkit.source.ingest import load_bvh
from motionkit.source.synthetic import GaitConfig, write_gait_bvh
from motionkit.views.plots import labelled_filmstrips

SPEEDS = (0.5, 0.7, 0.9)
"""Forward speeds (m/s) of the synthetic limp walks: all in the ``slow`` style bin."""
TEACHER = PRETRAINED_TEACHER
STIFF_JOINTS: tuple[str, ...] = ("right_knee",)
"""The limp's stiff joint: held at the clips' mean pose through the warm start (posture by construction)."""


def limp_retarget_config() -> RetargetConfig:
    """The limp clips' retarget: the LaFAN1 preset with a 2.5 cm swing floor and no swing ceiling. The stiff leg
    swings its foot just above the floor with the knee straight; a higher floor can only be cleared by bending
    that knee, and a ceiling at the human foot's lowest point takes knee flexion from the healthy leg, so either
    takes out the knee asymmetry the clips are made to carry (``python bench/swing_floor.py``; docs/results.md).
    The swing floor's 3-frame ramp, the IK's previous-pose start on every frame and the arms hung from the H1's
    shoulders are pinned: the committed limp student was trained on clips retargeted so."""
    lafan = PRESETS["lafan1"]
    pinned = replace(
        lafan,
        warm_start_velocity=0.0,
        arm_root_blend=0.0,
        contact=replace(lafan.contact, swing_clearance=0.025, swing_ceiling=0.0, swing_ramp_frames=3),
    )
    return at_fps(pinned, GaitConfig().fps)


def make_dataset(out: Path, seconds: float = 8.0) -> Path:
    """Synthetic limp BVH at :data:`SPEEDS` -> retarget (:func:`limp_retarget_config`) -> a one-style (``slow``)
    dataset; returns its folder."""
    inputs = []
    cfg = limp_retarget_config()
    for k, v in enumerate(SPEEDS):
        bvh = write_gait_bvh(out / "bvh" / f"limp_{k}.bvh", GaitConfig(speed=v, duration=seconds, seed=k, style="limp"))
        inputs.append(input_entry(write_motion(retarget(load_bvh(bvh), cfg), out / "retargeted" / f"limp_{k}.npz")))
    return build_dataset(inputs, SegmentConfig(min_duration_s=1.5), root=out / "datasets").path


def student_config(log_dir: Path, minutes: float, envs: int = 64, stiff: tuple[str, ...] = STIFF_JOINTS) -> StudentConfig:
    """The limp student's recipe. Its commands stay inside the clips' velocity ranges (the clips are slow walks),
    the teacher discriminator's weight is small (0.1) and the dataset's large (2.0), and 30 % of its episodes
    start from clip frames. The recipe's style posture covers the arms and the ``stiff`` joints; the warm start
    holds those at the clips' mean (with the shoulder yaws) instead of copying the teacher's, and the teacher
    discriminator does not see them. No posture anchor, and a teacher discriminator that sees the legs' pose: the
    committed limp student was trained so."""
    base = StudentConfig()
    return replace(
        base,
        env=replace(base.env, num_envs=envs),
        clips=("slow",),
        run=replace(base.run, iterations=10**6, time_limit_s=60 * minutes, log_dir=str(log_dir), save_every=25),
        style_posture=(*base.style_posture, *stiff),
        hold_joints=(*base.hold_joints, *stiff),
        warmstart_iters=200,
        warmstart_fade=100,
        style_command_prob=1.0,
        w_teacher=0.1,
        w_dataset=2.0,
        reference_init=0.3,
        posture_anchor=0.0,
        teacher_d_sees_leg_pose=True,
    )


def train(
    dataset: Path,
    log_dir: Path,
    minutes: float,
    envs: int = 64,
    teacher: Path = TEACHER,
    resume: str | None = None,
    stiff: tuple[str, ...] = STIFF_JOINTS,
) -> Path:
    """A GAD student of the limp dataset from ``teacher`` (:func:`student_config`); returns its checkpoint."""
    train_student(student_config(log_dir, minutes, envs, stiff), teacher=str(teacher), dataset=str(dataset), resume=resume)
    return log_dir / "last.pt"


@dataclass(frozen=True)
class LimpReport:
    command_vx: float
    clips: Asymmetry
    teacher: Asymmetry
    student: Asymmetry
    survival: float

    def moved(self, field: str) -> float:
        """Share of the way from the teacher's value to the clips' that the student went (1 = all the way)."""
        c, t, s = (getattr(x, field) for x in (self.clips, self.teacher, self.student))
        return float((s - t) / (c - t)) if abs(c - t) > 1e-9 else float("nan")


def rollout_asymmetry(policy: Policy, vx: float, steps: int = 500, seeds: tuple[int, ...] = (7, 8, 9)) -> tuple[Asymmetry, float]:
    """(asymmetry of ``policy`` over push-free episodes at (vx, 0, 0), one per seed, the first second of each left
    out and the frames pooled; mean survival in steps)."""
    q, c, alive = [], [], []
    for seed in seeds:
        played = rollout_motion(policy, (vx, 0.0, 0.0), steps, seed)
        motion, survival = played.motion, float(played.survived)
        alive.append(survival)
        if motion.contacts is not None and motion.num_frames > 52:
            q.append(motion.joint_pos[50:])
            c.append(motion.contacts[50:])
    if not q:
        return Asymmetry(float("nan"), float("nan")), float(np.mean(alive))
    return gait_asymmetry(np.concatenate(q), np.concatenate(c)), float(np.mean(alive))


def measure(student: str, dataset: str, teacher: str | None = None) -> LimpReport:
    ds = load_dataset(dataset)
    clips = [ds.clip(e) for e in ds.manifest["clips"]]
    q = np.concatenate([c.joint_pos for c in clips])
    contacts = np.concatenate([c.contacts for c in clips if c.contacts is not None]).astype(np.float64)
    vx = style_commands(ds, (ds.manifest["clips"][0]["style"],))[ds.manifest["clips"][0]["style"]]
    s_pol = load_policy(student)
    t_pol = load_policy(resolve_teacher(teacher or s_pol.meta.get("teacher", str(TEACHER))))
    s_asym, survival = rollout_asymmetry(s_pol, vx)
    t_asym, _ = rollout_asymmetry(t_pol, vx)
    return LimpReport(vx, gait_asymmetry(q, contacts), t_asym, s_asym, survival)


def figure(student: str, dataset: str, out: str | Path, teacher: str | None = None, frames: int = 6) -> Path:
    """The paper's limp figure as a PNG: the longest limp clip, the teacher and the student at the clips' command,
    one labelled row each, every row seen from the same side of its walking direction."""

    ds = load_dataset(dataset)
    entry = max(ds.manifest["clips"], key=lambda e: e["frames"])
    vx = style_commands(ds, (entry["style"],))[entry["style"]]
    s_pol = load_policy(student)
    t_pol = load_policy(resolve_teacher(teacher or s_pol.meta.get("teacher", str(TEACHER))))
    rows = [("limping clips (synthetic, retargeted)", ds.clip(entry))]
    rows += [(f"{name} at {vx:+.2f} m/s", rollout_motion(pol, (vx, 0.0, 0.0), 300).motion) for name, pol in (("walking teacher", t_pol), ("limp student", s_pol))]  # fmt: skip
    return labelled_filmstrips(rows, out, frames)
