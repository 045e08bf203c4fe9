"""The deployable student: GAD (two discriminators) and the paper's baselines, one code path.

Methods (``StudentConfig.method``):

- ``gad``: r = r_task + w_teacher r_teacher + w_dataset r_dataset, D_teacher on online teacher
  rollouts, D_dataset on the motionkit dataset's style clips (conditioned on the commanded style).
- ``gad-sd``: teacher discriminator only.
- ``sd-motion``: one discriminator, mocap only.
- ``sd-full``: one discriminator whose real samples are half teacher rollouts, half mocap.
- ``dagger``: the student imitates the teacher's actions on its own states (no RL objective).
- ``dagger-style``: DAgger loss + PPO on r_task + w_dataset r_dataset.

r_task = (exp(-|e_v|^2/s) + exp(-e_w^2/s)) / 2 with the env's training sigma s. A clocked student
(``clock_obs``) may also be paid w_gait * stance_match * r_task per step for stepping on its gait clock.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import torch

from gad.distill.discriminator import LEG_POSE_GROUPS, DiscConfig, Discriminator, ExpertSet, ReplayBuffer, features_without
from gad.distill.methods import SPECS
from gad.distill.posture import StylePosture, joint_indices
from gad.distill.student_config import StudentConfig
from gad.distill.student_data import StyleData, style_data
from gad.distill.styles import StyleSampler, StyleTable
from gad.distill.teacher_data import TeacherStream
from gad.env import H1Env
from gad.env.backend import CPUBackend
from gad.env.commands import CurriculumSampler
from gad.env.h1_env import StepResult, Transition
from gad.env.rewards import track_exp, velocity_errors
from gad.errors import GadError
from gad.policy import actor_input, load_policy, student_network
from gad.rl.method import Method
from gad.rl.networks import ActorCritic
from gad.rl.ppo import PPOConfig, load_optimizer_state
from gad.rl.runner import OnPolicyRunner
from motionkit.robot.h1 import LEG_JOINTS, NUM_JOINTS, per_joint

DISC_LOGS = ("total", "lsq", "gp", "d_real", "d_fake")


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

    concurrent_collection = True
    """With ``RunConfig.overlap`` the discriminators' rewards are the learner's (``learner_reward``), the task
    reward the collector's; with ``RunConfig.collector_updates`` a collector process runs the teacher stream, the
    discriminators' steps (``collector_update``) and their rewards, and the learner's copy (``side`` "learner") none."""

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
        posture: StylePosture | None = None,
    ) -> None:
        self.cfg, self.env, self.student, self.teacher, self.styles, self.stream = cfg, env, student, teacher, styles, stream
        self.teacher_reference = teacher_reference
        self.posture = posture
        self.posture_joints = joint_indices(cfg.style_posture) if posture is not None else np.zeros(0, np.int64)
        bc = np.ones(NUM_JOINTS, np.float32)
        if not cfg.imitate_posture_joints:
            bc[self.posture_joints] = 0.0
        held = tuple(n for n in cfg.hold_joints if n in cfg.style_posture) if posture is not None else ()
        self.hold_joints = joint_indices(held) if not SPECS[cfg.method].imitation else np.zeros(0, np.int64)
        bc[self.hold_joints] = 1.0  # held joints keep their (zero) target through the fade
        self.bc_mask_after = torch.as_tensor(bc, device=cfg.run.device)
        if cfg.posture_anchor > 0 and len(self.posture_joints) > 0 and styles is not None and len(styles.names) > NUM_JOINTS:
            raise GadError(f"posture_anchor carries the style in the {NUM_JOINTS} aux columns: at most {NUM_JOINTS} styles")
        self.gen = torch.Generator().manual_seed(cfg.run.seed)
        self.it = 0
        dev = torch.device(cfg.run.device)
        self.slots: list[DiscSlot] = []
        m = self.spec = SPECS[cfg.method]
        ncond = len(styles.names) if styles else 0

        def slot(name: str, real: list, weight: float, cond: int, dc: DiscConfig, feats=None) -> DiscSlot:
            d = Discriminator(dc, cond, feats).to(dev)
            return DiscSlot(name, d, real, ReplayBuffer(dc.replay_size, cond, dev), weight, cond > 0)

        teacher_feats = teacher_features(cfg, self.posture_joints)
        if m.teacher_d:
            self.slots.append(slot("teacher", [stream], cfg.w_teacher, 0, cfg.disc, teacher_feats))
        if m.dataset_d:
            self.slots.append(slot("dataset", [mocap], cfg.w_dataset, ncond, cfg.dataset_disc))
            if mocap_stats is not None and mocap is not None:
                self.slots[-1].disc.init_normaliser(*mocap_stats, count=len(mocap))
        if m.full_d:
            self.slots.append(slot("full", [stream, _Unconditioned(mocap)], cfg.w_teacher, 0, cfg.disc))

    def actor_obs(self, obs):
        return actor_input(obs, self.cfg.clock_obs)

    def critic_obs(self, obs):
        return obs.privileged

    def reward(self, res):
        r, logs = self.collection_reward(res)
        return self._add_style(r, Transition(res.amp_s, res.amp_s_next, res.info.command), logs)

    def collection_reward(self, res):
        """The task part of the reward (what the collector computes beside the update)."""
        c = self.cfg
        rt = r_task(res, self.env.cfg.rewards.tracking_sigma).to(res.amp_s.device)
        logs = {"r_task": float(rt.mean())}
        if not self.spec.rl:
            return torch.zeros_like(rt), logs
        r = c.w_task * rt
        if c.w_gait > 0:  # paid to step on the gait clock it reads, as far as it tracks: stepping in place earns nothing
            match = torch.as_tensor(res.info.stance_match, dtype=torch.float32, device=rt.device)
            r = r + c.w_gait * match * rt
            logs["r_gait"] = float(match.mean())
        return r, logs

    def learner_reward(self, transitions):
        """The discriminators' part of the reward (T, N) of a collection, step by step as :meth:`reward` adds it."""
        if not transitions:
            return None, {}
        rows, sums = [], {}
        for tr in transitions:
            logs: dict[str, float] = {}
            rows.append(self._add_style(torch.zeros(len(tr.amp_s), device=tr.amp_s.device), tr, logs)[0])
            for k, v in logs.items():
                sums[k] = sums.get(k, 0.0) + v / len(transitions)
        return torch.stack(rows), sums

    def _add_style(self, r: torch.Tensor, tr: Transition, logs: dict[str, float]) -> tuple[torch.Tensor, dict[str, float]]:
        """``r`` plus each discriminator's weighted reward of transition ``tr`` (whose states join its fake replay);
        with several value heads, (N, 1 + slots): ``r`` and each discriminator's own reward, one column each."""
        heads = [r]
        for sl in self.slots:
            cond = self.styles.one_hot(tr.command).to(tr.amp_s.device) if sl.conditioned and self.styles else None
            rd = sl.disc.reward(tr.amp_s, tr.amp_s_next, cond)
            sl.fake.add(tr.amp_s, tr.amp_s_next, cond)
            if self.spec.rl:  # no RL signal otherwise: pure imitation (the critic is unused)
                r = r + sl.weight * rd
                heads.append(rd)
            logs[f"r_{sl.name}"] = float(rd.mean())
        return (torch.stack(heads, -1) if self.student.value_heads > 1 else r), logs

    @property
    def advantage_weights(self) -> tuple[float, ...]:
        """The weight of each value head's advantage: ``w_task``, then each discriminator's weight."""
        return (self.cfg.w_task, *(sl.weight for sl in self.slots))

    def imitating(self, it: int) -> bool:
        """Inside the DAgger warm start of a non-DAgger method."""
        return not self.spec.imitation and it < self.cfg.warmstart_iters

    def _bc_weight(self, it: int | None = None) -> float:
        """The imitation loss's weight at iteration ``it`` (None: the collection's, ``self.it``)."""
        c, it = self.cfg, self.it if it is None else it
        if self.spec.imitation or self.imitating(it):
            return c.bc_coef
        since = it - c.warmstart_iters
        if c.warmstart_iters > 0 and since < c.warmstart_fade:
            return c.bc_coef * (1.0 - since / c.warmstart_fade)
        return 0.0

    def ppo_config(self, it: int, base: PPOConfig) -> PPOConfig:
        if self.imitating(it):
            return replace(base, policy_coef=0.0, entropy_coef=0.0, adaptive_lr=False, lr=self.cfg.warmstart_lr)
        if self.cfg.rl_lr > 0 and self.spec.rl:
            return replace(base, adaptive_lr=False, lr=self.cfg.rl_lr)
        return base

    def _anchoring(self, it: int | None = None) -> bool:
        """The posture anchor runs: imitation over, a posture and its styles known, a weight given."""
        c = self.cfg
        return c.posture_anchor > 0 and self._bc_weight(it) == 0.0 and len(self.posture_joints) > 0 and self.styles is not None

    def aux_target(self, obs):
        """The imitation target: the teacher's action in the student's convention (around the default pose, or
        the style posture), 0 (hold that pose) on ``hold_joints``. Once imitation is over and the posture
        anchor runs, each sample's style instead (one-hot in the first S columns, S <= 19)."""
        if self._bc_weight() == 0.0:
            if not self._anchoring():
                return None
            hot = self.styles.one_hot(obs.command.cpu().numpy())
            aux = torch.zeros(len(hot), NUM_JOINTS)
            aux[:, : hot.shape[1]] = hot
            return aux.to(obs.command.device)
        with torch.no_grad():
            a = self.teacher.act_mean(obs.privileged)
        if self.teacher_reference:
            a = a + torch.as_tensor(self.env.reference_offset(), dtype=a.dtype, device=a.device)
        a[:, torch.as_tensor(self.hold_joints)] = 0.0
        return a

    def extra_loss(self, it=None):
        coef = self._bc_weight(it)
        if coef == 0.0:
            if not self._anchoring(it):
                return None
            joints, n_styles, w = torch.as_tensor(self.posture_joints), len(self.styles.names), self.cfg.posture_anchor
            return lambda dist, aux: w * posture_anchor_loss(dist.mean[:, joints], aux[:, :n_styles])
        c = self.cfg
        if self.spec.imitation or self.imitating(self.it if it is None else it) or c.warmstart_iters == 0:
            return lambda dist, aux: coef * ((dist.mean - aux) ** 2).mean()
        w = self.bc_mask_after * (NUM_JOINTS / max(float(self.bc_mask_after.sum()), 1.0))  # the fade: masked joints
        return lambda dist, aux: coef * (w * (dist.mean - aux) ** 2).mean()

    def before_collect(self, it):
        self.it = it
        c = self.cfg
        if self.imitating(it):
            self.student.log_std.data.fill_(float(np.log(c.dagger_std)))
        elif c.warmstart_iters > 0 and it == c.warmstart_iters and not self.spec.imitation:
            self.student.log_std.data.fill_(float(np.log(c.handover_std)))  # the handover to the RL objective
            self.student.log_std.data[self.posture_joints] = float(np.log(c.handover_std_posture))
        if self.side != "learner":
            self._stream_steps(self.student.log_std.detach())

    def _stream_steps(self, log_std: torch.Tensor) -> None:
        """The teacher stream's steps of one iteration, its action noise the student's ``log_std`` where it matches it."""
        if self.stream is not None:
            if self.cfg.match_teacher_noise and self.spec.rl:
                self.stream.noise_std = log_std.exp().cpu()
            self.stream.steps(self.cfg.teacher_data.steps_per_iter)

    def after_update(self, it):
        logs = self._disc_steps() if self.side != "learner" else {}
        logs["bc_coef"] = self._bc_weight(it)
        return logs

    def _disc_steps(self) -> dict[str, float]:
        """Each discriminator's ``steps_per_iter`` steps on its real sources and its replay; their last logs."""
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
                    (real[0], real[1], real[2] if sl.conditioned else None), (fs, fs2, fc if sl.conditioned else None), self.gen
                )
            logs.update({f"d_{sl.name}_{k}": v for k, v in out.items()})
        return logs

    def forked(self):
        backend = self.stream.env.backend if self.stream is not None else None
        if isinstance(backend, CPUBackend):
            backend.restart_threads()

    def collector_update(self, weights):
        if weights is not None:
            self._stream_steps(weights["log_std"])
        return self._disc_steps()

    def log_columns(self):
        cols = ["shape_r_task", "bc_coef"] + (["shape_r_gait"] if self.cfg.w_gait > 0 else [])
        for sl in self.slots:
            cols += [f"shape_r_{sl.name}"] + [f"d_{sl.name}_{k}" for k in DISC_LOGS]
        return tuple(cols)

    def collector_state(self):
        return {"it": self.it}  # the imitation schedule that aux_target follows

    def load_collector_state(self, d):
        self.it = int(d["it"])

    def state_dict(self):
        return {sl.name: {"model": sl.disc.state_dict(), "opt": sl.disc.opt.state_dict()} for sl in self.slots}

    def load_state_dict(self, sd):
        for sl in self.slots:
            if sl.name in sd:
                sl.disc.load_state_dict(sd[sl.name]["model"])
                load_optimizer_state(sl.disc.opt, sd[sl.name]["opt"])


def posture_anchor_loss(actions: torch.Tensor, style_one_hot: torch.Tensor) -> torch.Tensor:
    """Sum over styles and joints of the squared per-style batch mean of ``actions`` (N, J), weighted by each
    style's share of the batch; ``style_one_hot`` (N, S). The style posture puts action 0 at the clips' mean
    pose, so this holds each style's mean pose there and leaves the swing around it (the variance) free."""
    counts = style_one_hot.sum(0)  # (S,)
    means = (style_one_hot.T @ actions) / counts.clamp(min=1.0)[:, None]  # (S, J)
    return ((counts / counts.sum().clamp(min=1.0))[:, None] * means**2).sum()


def teacher_features(cfg: StudentConfig, posture_joints: np.ndarray) -> tuple[int, ...] | None:
    """What the teacher discriminator sees: every AMP feature but the style posture's joints (unless
    ``teacher_d_sees_posture``) and, unless ``teacher_d_sees_leg_pose``, the legs' joint positions, the root
    height and the roll and pitch (their velocities stay)."""
    joints = np.zeros(0, np.int64) if cfg.teacher_d_sees_posture else posture_joints
    if cfg.teacher_d_sees_leg_pose:
        return features_without(joints)
    return features_without(joints, joint_indices(LEG_JOINTS), LEG_POSE_GROUPS)


class _Unconditioned:
    """A conditioned expert set sampled without its condition (SD-Full's single discriminator)."""

    def __init__(self, inner: ExpertSet | None) -> None:
        if inner is None:
            raise GadError("sd-full needs a dataset (--dataset)")
        self.inner = inner

    def sample(self, k, gen=None):
        s, s2, c = self.inner.sample(k, gen)
        return s, s2, c[:, :0]


def _meta(cfg: StudentConfig, teacher: str, data: StyleData | None) -> dict:
    posture = data.posture if data is not None else None
    return {
        "kind": "student",
        "method": cfg.method,
        "teacher": str(teacher),
        "dataset": data.dataset_id if data else "",
        "clips": list(data.styles.names) if data else [],
        "history": cfg.env.history,
        "clock_obs": cfg.clock_obs,
        "w_gait": cfg.w_gait,
        "w_teacher": cfg.w_teacher,
        "w_dataset": cfg.w_dataset,
        "warmstart_iters": cfg.warmstart_iters,
        "warmstart_fade": cfg.warmstart_fade,
        "posture": posture.to_meta() if posture is not None else {},
        "reference_init": cfg.reference_init,
        "dataset_disc": cfg.dataset_disc.form,
    }


def train_student(cfg: StudentConfig, teacher: str, dataset: str | None = None, resume: str | None = None) -> OnPolicyRunner:
    """Train a student of ``cfg.method`` from a teacher checkpoint (and a motionkit dataset)."""
    spec = SPECS[cfg.method]  # the method and the joint names were checked by StudentConfig
    if cfg.multi_critic and cfg.run.overlap:
        raise GadError("multi_critic needs the discriminators' rewards in the collection: run it without --overlap")
    if cfg.w_gait > 0 and not cfg.clock_obs:
        raise GadError("w_gait pays a student to step on the gait clock: it needs clock_obs=true to read the clock")
    if spec.mocap and dataset is None:
        raise GadError(f"method {cfg.method} needs a motionkit dataset (--dataset ID or folder)")
    torch.manual_seed(cfg.run.seed)
    torch.set_num_threads(cfg.run.torch_threads)  # the teacher stream's prefill below steps like the collection
    teacher_policy = load_policy(teacher)
    if teacher_policy.kind != "teacher":
        raise GadError(f"{teacher}: a {teacher_policy.kind} checkpoint, not a teacher")
    teacher_ac = teacher_policy.ac.to(cfg.run.device)
    cfg = replace(cfg, env=teacher_policy.clocked(cfg.env))  # the teacher's phase and reference follow its own clock
    data = style_data(cfg, dataset) if dataset is not None else None
    commands = (
        StyleSampler(data.styles, cfg.env.commands, cfg.style_command_prob)
        if data
        else CurriculumSampler(cfg.env.commands, cfg.env.curriculum, cfg.env.standing_fraction)
    )
    posture = data.posture if data else None
    env = H1Env(cfg.env, commands, posture=posture, reference_states=data.reference if data else None)
    stream = TeacherStream(teacher_ac, cfg.env, commands, cfg.teacher_data, cfg.run.device) if spec.teacher_data else None
    heads = 1 + spec.discriminators if cfg.multi_critic and spec.rl else 1
    ac = student_network(cfg.env.history, cfg.dagger_std if not spec.rl else per_joint(cfg.init_std), cfg.clock_obs, heads)
    ppo = cfg.ppo
    if not spec.rl:
        ac.log_std.requires_grad_(False)
        ppo = replace(ppo, policy_coef=0.0, entropy_coef=0.0, value_coef=0.0, adaptive_lr=False, lr=1e-3)
    mocap, styles, stats = (data.mocap, data.styles, data.stats) if data else (None, None, None)
    method = StudentMethod(cfg, env, ac, teacher_ac, stream, mocap, styles, stats, teacher_policy.action_reference, posture)
    if heads > 1:
        ppo = replace(ppo, advantage_weights=method.advantage_weights)
    runner = OnPolicyRunner(
        env, ac, method, cfg.run, ppo, meta={**_meta(cfg, teacher, data), "value_heads": ac.value_heads}, config=cfg
    )
    if resume:
        runner.load(resume)
    runner.learn()
    return runner
