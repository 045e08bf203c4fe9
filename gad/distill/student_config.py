"""Configuration of a student run: the recommended recipe as defaults, the paper's form as :meth:`StudentConfig.paper`."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from gad.distill.discriminator import DiscConfig
from gad.distill.methods import METHODS
from gad.distill.posture import UPPER_BODY
from gad.distill.teacher_data import TeacherDataConfig
from gad.env import EnvConfig
from gad.env.commands import CommandCurriculum
from gad.rl.ppo import PPOConfig
from gad.rl.run_config import RunConfig
from motionkit.robot.h1 import H1_JOINTS


@dataclass(frozen=True)
class StudentConfig:
    """A student run. The defaults are the recommended recipe (docs/results.md, "Style transfer"): a DAgger
    warm start, then GAD with the upper body's posture from the clips, a teacher discriminator that judges the legs
    by their velocities, a bounded style critic, reference state initialisation and a fixed actor rate. :meth:`paper`
    is the paper's exact form."""

    method: str = "gad"
    """One of :data:`METHODS`."""
    env: EnvConfig = field(default_factory=lambda: EnvConfig(curriculum=replace(CommandCurriculum(), enabled=False)))
    """The student's env (distillation command ranges, no command curriculum: the teacher covers them)."""
    ppo: PPOConfig = field(default_factory=lambda: PPOConfig(lr=1e-4, lr_bounds=(1e-5, 1e-2)))
    """PPO of the RL methods. A lower rate floor than the teacher's: a student's small action std makes a
    step of the teacher's floor rate several times the target KL (measured: 0.06-0.07 at 1e-4, std 0.2)."""
    run: RunConfig = field(default_factory=lambda: RunConfig(log_dir="runs/gad", stage2="never"))
    """Length, logging and checkpoints of the run (no reward-stage switch)."""
    disc: DiscConfig = field(default_factory=DiscConfig)
    """The teacher discriminator (and SD-Full's single one): the paper's least-squares form."""
    dataset_disc: DiscConfig = field(default_factory=lambda: DiscConfig(form="wasserstein", grad_penalty=10.0, lr=1e-4, eta=0.1))
    """The dataset (style) discriminator: a bounded Wasserstein critic with a soft boundary, whose reward still
    ranks a student far from the mocap (``form="lsq"``, ``grad_penalty=5``, ``lr=3e-4`` is the paper's)."""
    style_posture: tuple[str, ...] = UPPER_BODY
    """Joints whose pose the student takes around each style's mean clip pose (:mod:`gad.distill.posture`); () = the
    H1 default pose for every joint (the paper's form)."""
    style_swing: bool = False
    """The ``style_posture`` joints also swing with the robot's legs at each style's clip amplitude (arm swing
    by construction, :mod:`gad.distill.posture`); off: measured to cost tracking (docs/results.md)."""
    teacher_d_sees_posture: bool = False
    """The teacher discriminator also sees the ``style_posture`` joints (positions and velocities); off, it
    judges legs, torso and root only and the upper body is left to the dataset discriminator."""
    teacher_d_sees_leg_pose: bool = False
    """The teacher discriminator also sees the legs' joint positions and the root's height, roll and pitch; off, it
    judges the legs by their velocities and the dataset discriminator alone pays for the clips' leg posture and lean."""
    clock_obs: bool = False
    """The student also reads the gait clock (sin, cos of its phase; a robot runs it on board from the command), as
    humanoid-gym's deployed policies do; off: the paper's student observations (Table available_obs)."""
    reference_init: float = 0.2
    """Share of student episodes that start from a random frame of the commanded style's clips (RSI)."""
    imitate_posture_joints: bool = False
    """After the warm start the fading imitation loss also covers the ``style_posture`` joints; off, it covers
    the other joints only, so the upper body is free to follow the dataset discriminator."""
    hold_joints: tuple[str, ...] = ("left_shoulder_yaw", "right_shoulder_yaw")
    """``style_posture`` joints that the warm start and its fade teach to hold the style's mean pose (imitation
    target 0) instead of copying the teacher, whose shoulder yaw chatters; RL methods only (not DAgger's)."""
    posture_anchor: float = 1.0
    """Weight of the loss holding each style's mean ``style_posture`` action at 0 after imitation (0 = off;
    inactive without a style posture and a dataset's styles)."""
    handover_std_posture: float = 0.3
    """Action std of the ``style_posture`` joints at the handover (the others take ``handover_std``)."""
    rl_lr: float = 1e-4
    """Fixed actor learning rate once the RL objective runs (0 = PPO's adaptive rate of ``ppo``)."""
    teacher_data: TeacherDataConfig = field(default_factory=TeacherDataConfig)
    """The online teacher stream of D_teacher (and of SD-Full)."""
    clips: tuple[str, ...] = ("slow", "medium", "fast", "back")
    """Dataset styles used by the dataset discriminator."""
    w_task: float = 1.0
    """Weight of r_task."""
    multi_critic: bool = False
    """One value head per reward source (the task, each discriminator): each source's advantage is standardised,
    then weighted by ``w_task``, ``w_teacher``, ``w_dataset`` (RL methods; not with ``run.overlap``); off, the
    weighted rewards are summed into one value."""
    w_gait: float = 0.0
    """Weight of the stance-match reward, w_gait * match * r_task (match: the teacher's ``feet_contact_number`` reading
    against the gait clock, +1 .. -1; RL phase only): a clocked student (``clock_obs``) paid to step on its clock as
    far as it tracks the command; 0 = off."""
    w_teacher: float = 0.25
    """Weight of the teacher-discriminator reward (and of SD-Full's single one)."""
    w_dataset: float = 1.5
    """Weight of the dataset-discriminator reward."""
    bc_coef: float = 1.0
    """Weight of the action-imitation loss (DAgger variants, and the warm start of the others)."""
    warmstart_iters: int = 300
    """DAgger warm start of a non-DAgger method (0 = none, the paper's plain adversarial distillation): for
    this many iterations the student only imitates the teacher's actions (no surrogate, no entropy bonus,
    fixed rate ``warmstart_lr``, action std ``dagger_std``) while the critic and the discriminators already
    learn on its rollouts; then the RL objective starts with action std ``handover_std`` and the imitation
    loss fades linearly to 0 over ``warmstart_fade`` iterations."""
    warmstart_fade: int = 300
    """Iterations over which the imitation loss fades to 0 after the warm start."""
    warmstart_lr: float = 1e-3
    """Fixed actor learning rate of the warm start."""
    handover_std: float = 0.15
    """Action std (every joint) when the RL objective takes over from the warm start."""
    match_teacher_noise: bool = True
    """Teacher rollouts for D_teacher carry the student's current action noise."""
    style_command_prob: float = 0.5
    """Fraction of commands drawn inside a style's measured velocity ranges (when a dataset is given)."""
    init_std: dict[str, float] = field(
        default_factory=lambda: {"hip": 0.5, "knee": 0.5, "ankle": 0.4, "torso": 0.2, "shoulder": 0.3, "elbow": 0.3}
    )
    """Initial action std per joint kind (RL methods)."""
    dagger_std: float = 0.05
    """Exploration std of the DAgger student (fixed)."""

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, not {self.method!r}")
        for name in ("style_posture", "hold_joints"):
            unknown = [j for j in getattr(self, name) if j not in H1_JOINTS]
            if unknown:
                raise ValueError(f"{name}: unknown H1 joint(s) {unknown}; the joints are {H1_JOINTS}")

    def paper(self) -> StudentConfig:
        """This config in the paper's exact form: no warm start, w_teacher 1, w_dataset 0.5, the H1 default pose,
        least-squares discriminators that see every feature, no reference starts, PPO's adaptive rate, no anchor."""
        return replace(
            self,
            warmstart_iters=0,
            w_teacher=1.0,
            w_dataset=0.5,
            style_posture=(),
            teacher_d_sees_posture=True,
            teacher_d_sees_leg_pose=True,
            imitate_posture_joints=True,
            hold_joints=(),
            dataset_disc=DiscConfig(),
            reference_init=0.0,
            rl_lr=0.0,
            posture_anchor=0.0,
        )
