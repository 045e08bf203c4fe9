"""The deployable student: GAD (two discriminators) and the paper's baselines, one code path.

Methods (``StudentConfig.method``):

- ``gad``: r = r_task + w_teacher r_teacher + w_dataset r_dataset, D_teacher on online teacher
  rollouts, D_dataset on the motionkit dataset's style clips (conditioned on the commanded style).
- ``gad-sd``: teacher discriminator only.
- ``sd-motion``: one discriminator, mocap only.
- ``sd-full``: one discriminator whose real samples are half teacher rollouts, half mocap.
- ``dagger``: the student imitates the teacher's actions on its own states (no RL objective).
- ``dagger-style``: DAgger loss + PPO on r_task + w_dataset r_dataset.

r_task = (exp(-|e_v|^2/s) + exp(-e_w^2/s)) / 2 with the env's training sigma s.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import torch

from gad.checkpoint import checkpoint_kind, load_checkpoint
from gad.discriminator import DiscConfig, Discriminator, ExpertSet, ReplayBuffer
from gad.env import EnvConfig, H1Env
from gad.env.commands import CommandCurriculum, CurriculumSampler
from gad.env.h1_env import StepResult
from gad.env.observations import PRIVILEGED_DIM, STUDENT_DIM, Observation
from gad.env.rewards import track_exp, velocity_errors
from gad.errors import CheckpointError, GadError
from gad.methods import METHODS
from gad.networks import ActorCritic, StudentActor
from gad.policy import load_policy
from gad.ppo import PPOConfig
from gad.runner import Method, OnPolicyRunner, RunConfig
from gad.styles import StyleSampler, StyleTable, check_dataset, mocap_set
from gad.teacher_data import TeacherDataConfig, TeacherStream
from motionkit.robot import NUM_JOINTS, per_joint

USES_TEACHER_D = {"gad", "gad-sd"}
USES_DATASET_D = {"gad", "sd-motion", "dagger-style"}
USES_TEACHER_DATA = USES_TEACHER_D | {"sd-full"}
USES_MOCAP = USES_DATASET_D | {"sd-full"}
USES_BC = {"dagger", "dagger-style"}
DISC_LOGS = ("total", "lsq", "gp", "d_real", "d_fake")


@dataclass(frozen=True)
class StudentConfig:
    """A student run. Defaults are small enough for CPU."""

    method: str = "gad"
    """One of :data:`METHODS`."""
    env: EnvConfig = field(default_factory=lambda: EnvConfig(curriculum=replace(CommandCurriculum(), enabled=False)))
    """The student's env (distillation command ranges, no command curriculum: the teacher covers them)."""
    ppo: PPOConfig = field(default_factory=lambda: PPOConfig(lr=1e-4, lr_bounds=(1e-5, 1e-2)))
    """PPO of the RL methods. A lower rate floor than the teacher's: a student's small action std makes a
    step of the teacher's floor rate several times the target KL (measured: 0.06-0.07 at 1e-4, std 0.2)."""
    run: RunConfig = field(default_factory=lambda: RunConfig(log_dir="runs/gad", stage2="never"))
    disc: DiscConfig = field(default_factory=DiscConfig)
    teacher_data: TeacherDataConfig = field(default_factory=TeacherDataConfig)
    """The online teacher stream of D_teacher (and of SD-Full)."""
    clips: tuple[str, ...] = ("slow", "medium", "fast", "back")
    """Dataset styles used by the dataset discriminator."""
    w_task: float = 1.0
    """Weight of r_task."""
    w_teacher: float = 1.0
    """Weight of the teacher-discriminator reward (and of SD-Full's single one)."""
    w_dataset: float = 0.5
    """Weight of the dataset-discriminator reward."""
    bc_coef: float = 1.0
    """Weight of the action-imitation loss (DAgger variants, and the warm start of the others)."""
    warmstart_iters: int = 0
    """DAgger warm start of a non-DAgger method (0 = none, the paper's plain adversarial distillation): for
    this many iterations the student only imitates the teacher's actions (no surrogate, no entropy bonus,
    fixed rate ``warmstart_lr``, action std ``dagger_std``) while the critic and the discriminators already
    learn on its rollouts; then the RL objective starts with action std ``handover_std`` and the imitation
    loss fades linearly to 0 over ``warmstart_fade`` iterations."""
    warmstart_fade: int = 200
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


def actor_input(obs: Observation) -> torch.Tensor:
    """The student's actor input: history, current observation, command."""
    return torch.cat([obs.student_history, obs.student, obs.command], dim=-1)


def build_student(history: int, init_std: float | tuple[float, ...] = 1.0) -> ActorCritic:
    actor = StudentActor(STUDENT_DIM, history, NUM_JOINTS)
    return ActorCritic(actor, STUDENT_DIM * (history + 1) + 3, PRIVILEGED_DIM, NUM_JOINTS, init_std=init_std)


def r_task(res: StepResult, sigma: float) -> torch.Tensor:
    """(exp(-|e_v|^2/s) + exp(-e_w^2/s)) / 2 of a step (N,)."""
    ev2, ew2 = velocity_errors(res.info.command, res.info.lin_vel_h, res.info.ang_vel_w)
    return torch.as_tensor(0.5 * (track_exp(ev2, sigma) + track_exp(ew2, sigma)), dtype=torch.float32)


@dataclass
class DiscSlot:
    """One discriminator with its real source, its replay of student transitions and its reward weight."""

    name: str
    disc: Discriminator
    real: list  # sources with .sample(k, gen) -> (s, s', cond); samples are split equally between them
    fake: ReplayBuffer
    weight: float
    conditioned: bool


class StudentMethod(Method):
    """Reward shaping, discriminators and imitation losses of every student method."""

    def __init__(
        self,
        cfg: StudentConfig,
        env: H1Env,
        student: ActorCritic,
        teacher: ActorCritic,
        stream: TeacherStream | None,
        mocap: ExpertSet | None,
        styles: StyleTable | None,
        mocap_stats: tuple[np.ndarray, np.ndarray] | None = None,
        teacher_reference: bool = False,
    ) -> None:
        self.cfg, self.env, self.student, self.teacher, self.styles, self.stream = cfg, env, student, teacher, styles, stream
        self.teacher_reference = teacher_reference
        self.gen = torch.Generator().manual_seed(cfg.run.seed)
        self.it = 0
        dev = torch.device(cfg.run.device)
        self.slots: list[DiscSlot] = []
        m = cfg.method
        ncond = len(styles.names) if styles else 0

        def slot(name: str, real: list, weight: float, cond: int) -> DiscSlot:
            return DiscSlot(
                name, Discriminator(cfg.disc, cond).to(dev), real, ReplayBuffer(cfg.disc.replay_size, cond, dev), weight, cond > 0
            )

        if m in USES_TEACHER_D:
            self.slots.append(slot("teacher", [stream], cfg.w_teacher, 0))
        if m in USES_DATASET_D:
            self.slots.append(slot("dataset", [mocap], cfg.w_dataset, ncond))
            if mocap_stats is not None and mocap is not None:
                self.slots[-1].disc.init_normaliser(*mocap_stats, count=len(mocap))
        if m == "sd-full":
            self.slots.append(slot("full", [stream, _Unconditioned(mocap)], cfg.w_teacher, 0))

    def actor_obs(self, obs):
        return actor_input(obs)

    def critic_obs(self, obs):
        return obs.privileged

    def reward(self, res):
        rt = r_task(res, self.env.cfg.rewards.tracking_sigma).to(res.amp_s.device)
        r = self.cfg.w_task * rt
        logs = {"r_task": float(rt.mean())}
        for sl in self.slots:
            cond = self.styles.one_hot(res.info.command).to(res.amp_s.device) if sl.conditioned and self.styles else None
            rd = sl.disc.reward(res.amp_s, res.amp_s_next, cond)
            sl.fake.add(res.amp_s, res.amp_s_next, cond)
            r = r + sl.weight * rd
            logs[f"r_{sl.name}"] = float(rd.mean())
        if self.cfg.method == "dagger":
            r = torch.zeros_like(r)  # no RL signal: pure imitation (the critic is unused)
        return r, logs

    def imitating(self, it: int) -> bool:
        """Inside the DAgger warm start of a non-DAgger method."""
        return self.cfg.method not in USES_BC and it < self.cfg.warmstart_iters

    def _bc_weight(self) -> float:
        c = self.cfg
        if c.method in USES_BC or self.imitating(self.it):
            return c.bc_coef
        since = self.it - c.warmstart_iters
        if c.warmstart_iters > 0 and since < c.warmstart_fade:
            return c.bc_coef * (1.0 - since / c.warmstart_fade)
        return 0.0

    def ppo_config(self, it: int, base: PPOConfig) -> PPOConfig:
        if self.imitating(it):
            return replace(base, policy_coef=0.0, entropy_coef=0.0, adaptive_lr=False, lr=self.cfg.warmstart_lr)
        return base

    def aux_target(self, obs):
        """The teacher's action in the student's convention (around the default pose)."""
        if self._bc_weight() == 0.0:
            return None
        with torch.no_grad():
            a = self.teacher.act_mean(obs.privileged)
        if self.teacher_reference:
            a = a + torch.as_tensor(self.env.reference_offset(), dtype=a.dtype, device=a.device)
        return a

    def extra_loss(self):
        coef = self._bc_weight()
        if coef == 0.0:
            return None
        return lambda dist, aux: coef * ((dist.mean - aux) ** 2).mean()

    def before_collect(self, it):
        self.it = it
        c = self.cfg
        if self.imitating(it):
            self.student.log_std.data.fill_(float(np.log(c.dagger_std)))
        elif c.warmstart_iters > 0 and it == c.warmstart_iters and c.method not in USES_BC:
            self.student.log_std.data.fill_(float(np.log(c.handover_std)))  # the handover to the RL objective
        if self.stream is not None:
            if self.cfg.match_teacher_noise and self.cfg.method != "dagger":
                self.stream.noise_std = self.student.log_std.detach().exp().cpu()
            self.stream.steps(self.cfg.teacher_data.steps_per_iter)

    def after_update(self, it):
        logs = {}
        b = self.cfg.disc.batch_size
        for sl in self.slots:
            if sl.fake.n < b:
                continue
            for _ in range(self.cfg.disc.steps_per_iter):
                parts = [src.sample(b // len(sl.real), self.gen) for src in sl.real]
                real = tuple(torch.cat([p[j] for p in parts]) for j in range(3))
                fs, fs2, fc = sl.fake.sample(len(real[0]), self.gen)
                out = sl.disc.update(
                    (real[0], real[1], real[2] if sl.conditioned else None), (fs, fs2, fc if sl.conditioned else None)
                )
            logs.update({f"d_{sl.name}_{k}": v for k, v in out.items()})
        logs["bc_coef"] = self._bc_weight()
        return logs

    def log_columns(self):
        cols = ["shape_r_task", "bc_coef"]
        for sl in self.slots:
            cols += [f"shape_r_{sl.name}"] + [f"d_{sl.name}_{k}" for k in DISC_LOGS]
        return tuple(cols)

    def state_dict(self):
        return {sl.name: {"model": sl.disc.state_dict(), "opt": sl.disc.opt.state_dict()} for sl in self.slots}

    def load_state_dict(self, sd):
        for sl in self.slots:
            if sl.name in sd:
                sl.disc.load_state_dict(sd[sl.name]["model"])
                sl.disc.opt.load_state_dict(sd[sl.name]["opt"])


class _Unconditioned:
    """A conditioned expert set sampled without its condition (SD-Full's single discriminator)."""

    def __init__(self, inner: ExpertSet | None) -> None:
        if inner is None:
            raise GadError("sd-full needs a dataset (--dataset)")
        self.inner = inner

    def sample(self, k, gen=None):
        s, s2, c = self.inner.sample(k, gen)
        return s, s2, c[:, :0]


def train_student(cfg: StudentConfig, teacher: str, dataset: str | None = None, resume: str | None = None) -> OnPolicyRunner:
    """Train a student of ``cfg.method`` from a teacher checkpoint (and a motionkit dataset)."""
    if cfg.method not in METHODS:
        raise GadError(f"unknown method {cfg.method!r}; choose from {', '.join(METHODS)}")
    if cfg.method in USES_MOCAP and dataset is None:
        raise GadError(f"method {cfg.method} needs a motionkit dataset (--dataset ID or folder)")
    torch.manual_seed(cfg.run.seed)
    teacher_policy = load_policy(teacher)
    if teacher_policy.kind != "teacher":
        raise GadError(f"{teacher}: a {teacher_policy.kind} checkpoint, not a teacher")
    teacher_ac = teacher_policy.ac.to(cfg.run.device)
    styles = mocap = stats = None
    ds_id = None
    if dataset is not None:
        from motionkit.dataset import load_dataset

        ds = load_dataset(dataset)
        info = ds.info
        clips = tuple(ds.select(list(cfg.clips)))
        check_dataset(info, cfg.env.dt, clips)
        ds_id = info.dataset_id
        styles = StyleTable.from_info(info, clips)
        mocap = mocap_set(ds.amp, styles).to(cfg.run.device)
        stats = (ds.amp["mean"], ds.amp["std"])
    commands = (
        StyleSampler(styles, cfg.env.commands, cfg.style_command_prob)
        if styles
        else CurriculumSampler(cfg.env.commands, cfg.env.curriculum, cfg.env.standing_fraction)
    )
    env = H1Env(cfg.env, commands)
    stream = (
        TeacherStream(teacher_ac, cfg.env, commands, cfg.teacher_data, cfg.run.device)
        if cfg.method in USES_TEACHER_DATA
        else None
    )
    ac = build_student(cfg.env.history, cfg.dagger_std if cfg.method == "dagger" else per_joint(cfg.init_std))
    ppo = cfg.ppo
    if cfg.method == "dagger":
        ac.log_std.requires_grad_(False)
        ppo = replace(ppo, policy_coef=0.0, entropy_coef=0.0, value_coef=0.0, adaptive_lr=False, lr=1e-3)
    method = StudentMethod(cfg, env, ac, teacher_ac, stream, mocap, styles, stats, teacher_policy.action_reference)
    meta = {
        "kind": "student",
        "method": cfg.method,
        "teacher": str(teacher),
        "dataset": ds_id or "",
        "clips": list(styles.names) if styles else [],
        "history": cfg.env.history,
        "w_teacher": cfg.w_teacher,
        "w_dataset": cfg.w_dataset,
        "warmstart_iters": cfg.warmstart_iters,
        "warmstart_fade": cfg.warmstart_fade,
    }
    runner = OnPolicyRunner(env, ac, method, cfg.run, ppo, meta=meta)
    if resume:
        runner.load(resume)
    runner.learn()
    return runner


def load_student(path: str) -> tuple[ActorCritic, dict]:
    ck = load_checkpoint(path)
    if checkpoint_kind(ck) != "student":
        raise CheckpointError(f"{path}: a {ck['meta'].get('kind')} checkpoint, not a student")
    meta = ck["meta"]
    ac = build_student(int(meta.get("history", 5)))
    try:
        ac.load_state_dict(ck["model"])
    except RuntimeError as e:
        raise CheckpointError(f"{path}: weights do not fit the student network ({str(e).splitlines()[0]})") from None
    ac.eval()
    return ac, meta
