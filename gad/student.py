"""The deployable student: GAD (two discriminators) and the paper's baselines, one code path.

Methods (``StudentConfig.method``):

- ``gad``: r = r_task + w_teacher r_teacher + w_dataset r_dataset, D_teacher on teacher rollouts,
  D_dataset on the motionkit dataset's style clips (conditioned on the commanded style).
- ``gad-sd``: teacher discriminator only.
- ``sd-motion``: one discriminator, mocap only.
- ``sd-full``: one discriminator whose real set is teacher rollouts + mocap.
- ``dagger``: the student imitates the teacher's actions on its own states (no RL objective).
- ``dagger-style``: DAgger loss + PPO on r_task + w_dataset r_dataset.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import torch

from gad.discriminator import DiscConfig, Discriminator, ExpertSet, ReplayBuffer
from gad.env import EnvConfig, H1Env
from gad.env.config import DISTILL_COMMANDS
from gad.env.observations import PRIVILEGED_DIM, STUDENT_DIM
from gad.methods import METHODS
from gad.networks import ActorCritic, StudentActor
from gad.ppo import PPOConfig
from gad.runner import Method, OnPolicyRunner, RunConfig
from gad.teacher import load_teacher

USES_TEACHER_D = {"gad", "gad-sd"}
USES_DATASET_D = {"gad", "sd-motion", "dagger-style"}
USES_BC = {"dagger", "dagger-style"}


@dataclass(frozen=True)
class StudentConfig:
    """A student run. Defaults are small enough for CPU."""

    method: str = "gad"
    """One of :data:`METHODS`."""
    env: EnvConfig = field(default_factory=lambda: EnvConfig(commands=DISTILL_COMMANDS))
    ppo: PPOConfig = field(default_factory=PPOConfig)
    run: RunConfig = field(default_factory=lambda: RunConfig(log_dir="runs/gad", stage2_iter=-1))
    disc: DiscConfig = field(default_factory=DiscConfig)
    clips: tuple[str, ...] = ("slow", "medium", "fast", "back")
    """Dataset styles used by the dataset discriminator."""
    w_task: float = 1.0
    """Weight of r_task = (exp(-|e_v|^2/s) + exp(-e_w^2/s)) / 2."""
    w_teacher: float = 1.0
    """Weight of the teacher-discriminator reward."""
    w_dataset: float = 0.5
    """Weight of the dataset-discriminator reward."""
    bc_coef: float = 1.0
    """Weight of the action-imitation loss (DAgger variants)."""
    style_command_prob: float = 0.5
    """Fraction of commands drawn inside a style's measured velocity ranges (when a dataset is given)."""
    teacher_buffer_steps: int = 300
    """Steps per env of the cached teacher-rollout buffer."""
    teacher_source: str = "cache"
    """``cache`` (rollouts made once per teacher) or ``online`` (collected alongside the student)."""
    dagger_std: float = 0.05
    """Exploration std of the DAgger student (fixed)."""


def actor_input(obs: dict[str, torch.Tensor]) -> torch.Tensor:
    """The student's actor input: history, current observation, command."""
    return torch.cat([obs["student_history"], obs["student"], obs["command"]], dim=-1)


def build_student(env_cfg: EnvConfig, init_std: float = 1.0) -> ActorCritic:
    actor = StudentActor(STUDENT_DIM, env_cfg.history, 19)
    return ActorCritic(actor, STUDENT_DIM * (env_cfg.history + 1) + 3, PRIVILEGED_DIM, 19, init_std=init_std)


@dataclass(frozen=True)
class StyleTable:
    """Styles with their measured velocity ranges, from a dataset manifest."""

    names: tuple[str, ...]
    ranges: dict[str, dict[str, tuple[float, float]]]

    def index_of(self, command: np.ndarray) -> np.ndarray:
        """(N,) style index whose forward range is nearest to each commanded vx."""
        vx = command[:, 0:1]
        lo = np.array([self.ranges[s]["vx"][0] for s in self.names])
        hi = np.array([self.ranges[s]["vx"][1] for s in self.names])
        dist = np.maximum(lo - vx, 0) + np.maximum(vx - hi, 0)
        return np.argmin(dist, axis=1)

    def one_hot(self, command: np.ndarray) -> torch.Tensor:
        idx = self.index_of(command)
        return torch.nn.functional.one_hot(torch.as_tensor(idx), len(self.names)).float()

    def sampler(self, cfg: EnvConfig, prob: float):
        base = cfg.commands

        def sample(rng: np.random.Generator, k: int) -> np.ndarray:
            out = np.stack([rng.uniform(*base.vx, k), rng.uniform(*base.vy, k), rng.uniform(*base.wz, k)], -1)
            use = rng.random(k) < prob
            style = rng.integers(0, len(self.names), k)
            for i in np.flatnonzero(use):
                r = self.ranges[self.names[style[i]]]
                vy = (max(r["vy"][0], base.vy[0]), min(r["vy"][1], base.vy[1]))
                wz = (max(r["wz"][0], base.wz[0]), min(r["wz"][1], base.wz[1]))
                out[i] = [rng.uniform(*r["vx"]), rng.uniform(*vy), rng.uniform(*wz)]
            return out

        return sample


def teacher_transitions(
    teacher: ActorCritic, env_cfg: EnvConfig, steps: int, cache: Path | None, sampler=None
) -> tuple[np.ndarray, np.ndarray]:
    """(s, s') AMP pairs of the teacher acting deterministically; cached to ``cache`` if given."""
    if cache is not None and cache.is_file():
        with np.load(cache) as z:
            return z["s"], z["s_next"]
    env = H1Env(env_cfg)
    env.command_sampler = sampler
    env.reset_all()
    s, s2 = [], []
    torch.set_num_threads(1)
    for _ in range(steps):
        with torch.no_grad():
            a = teacher.act_mean(env.obs["privileged"])
        res = env.step(a.numpy())
        s.append(res.amp_s.numpy())
        s2.append(res.amp_s_next.numpy())
    out = np.concatenate(s).astype(np.float32), np.concatenate(s2).astype(np.float32)
    if cache is not None:
        from motionkit.io_utils import atomic_write_bytes, npz_bytes

        atomic_write_bytes(cache, npz_bytes({"s": out[0], "s_next": out[1]}))
    return out


class StudentMethod(Method):
    """Reward shaping, discriminators and imitation losses of every student method."""

    def __init__(
        self,
        cfg: StudentConfig,
        env: H1Env,
        teacher: ActorCritic,
        teacher_set: ExpertSet | None,
        mocap: ExpertSet | None,
        styles: StyleTable | None,
    ) -> None:
        self.cfg, self.env, self.teacher, self.styles = cfg, env, teacher.to(cfg.run.device), styles
        self.gen = torch.Generator().manual_seed(cfg.run.seed)
        ncond = len(styles.names) if styles else 0
        dev = torch.device(cfg.run.device)
        self.discs: dict[str, tuple[Discriminator, ExpertSet, ReplayBuffer, float]] = {}
        m = cfg.method
        if m in USES_TEACHER_D:
            assert teacher_set is not None
            self.discs["teacher"] = (
                Discriminator(cfg.disc).to(dev),
                teacher_set.to(dev),
                ReplayBuffer(cfg.disc.replay_size, 0, dev),
                cfg.w_teacher,
            )
        if m in USES_DATASET_D:
            if mocap is None:
                raise ValueError(f"method {m} needs a motionkit dataset (--dataset)")
            self.discs["dataset"] = (
                Discriminator(cfg.disc, ncond).to(dev),
                mocap.to(dev),
                ReplayBuffer(cfg.disc.replay_size, ncond, dev),
                cfg.w_dataset,
            )
        if m == "sd-full":
            if mocap is None or teacher_set is None:
                raise ValueError("sd-full needs teacher rollouts and a dataset")
            full = ExpertSet(torch.cat([teacher_set.s, mocap.s]).numpy(), torch.cat([teacher_set.s2, mocap.s2]).numpy())
            self.discs["full"] = (
                Discriminator(cfg.disc).to(dev),
                full.to(dev),
                ReplayBuffer(cfg.disc.replay_size, 0, dev),
                cfg.w_teacher,
            )

    def actor_obs(self, obs):
        return actor_input(obs)

    def critic_obs(self, obs):
        return obs["privileged"]

    def reward(self, res, obs_before):
        info = res.info
        cmd = info["commands"]
        sig = self.env.cfg.rewards.tracking_sigma
        ev = cmd[:, :2] - info["lin_vel_h"][:, :2]
        ew = cmd[:, 2] - info["ang_vel_w"][:, 2]
        dev = res.amp_s.device
        r_task = torch.as_tensor(
            0.5 * (np.exp(-np.sum(ev * ev, 1) / sig) + np.exp(-(ew * ew) / sig)), dtype=torch.float32, device=dev
        )
        r = self.cfg.w_task * r_task
        logs = {"r_task": float(r_task.mean())}
        for name, (d, _, buf, w) in self.discs.items():
            cond = self.styles.one_hot(cmd).to(dev) if (name == "dataset" and self.styles) else None
            rd = d.reward(res.amp_s, res.amp_s_next, cond)
            buf.add(res.amp_s, res.amp_s_next, cond)
            r = r + w * rd
            logs[f"r_{name}"] = float(rd.mean())
        if self.cfg.method == "dagger":
            r = torch.zeros_like(r)  # no RL signal: pure imitation (the critic is unused)
        return r, logs

    def aux_target(self, obs):
        if self.cfg.method not in USES_BC:
            return None
        with torch.no_grad():
            return self.teacher.act_mean(obs["privileged"])

    def extra_loss(self):
        if self.cfg.method not in USES_BC:
            return None
        coef = self.cfg.bc_coef
        return lambda dist, aux: coef * ((dist.mean - aux) ** 2).mean()

    def after_update(self, it):
        logs = {}
        b = self.cfg.disc.batch_size
        for name, (d, real, buf, _) in self.discs.items():
            if buf.n < b:
                continue
            for _ in range(self.cfg.disc.steps_per_iter):
                rs, rs2, rc = real.sample(b, self.gen)
                fs, fs2, fc = buf.sample(b, self.gen)
                cond = d.cond_dim > 0
                out = d.update((rs, rs2, rc if cond else None), (fs, fs2, fc if cond else None))
            logs.update({f"d_{name}_{k}": v for k, v in out.items()})
        return logs

    def state_dict(self):
        return {n: {"model": d.state_dict(), "opt": d.opt.state_dict()} for n, (d, *_) in self.discs.items()}

    def load_state_dict(self, sd):
        for n, v in sd.items():
            if n in self.discs:
                self.discs[n][0].load_state_dict(v["model"])
                self.discs[n][0].opt.load_state_dict(v["opt"])


def _style_table(ds, clips) -> StyleTable:
    names = tuple(ds.select(list(clips)))
    return StyleTable(names, {s: {c: tuple(ds.manifest["styles"][s]["ranges"][c]) for c in ("vx", "vy", "wz")} for s in names})


def _mocap_set(ds, styles: StyleTable) -> ExpertSet:
    s, s2, cond = [], [], []
    for k, name in enumerate(styles.names):
        a, b = ds.amp[f"{name}/s"], ds.amp[f"{name}/s_next"]
        s.append(a)
        s2.append(b)
        c = np.zeros((len(a), len(styles.names)), np.float32)
        c[:, k] = 1.0
        cond.append(c)
    return ExpertSet(np.concatenate(s), np.concatenate(s2), np.concatenate(cond))


def train_student(cfg: StudentConfig, teacher: str, dataset: str | None = None, resume: str | None = None) -> OnPolicyRunner:
    """Train a student of ``cfg.method`` from a teacher checkpoint (and a motionkit dataset)."""
    if cfg.method not in METHODS:
        raise ValueError(f"unknown method {cfg.method!r}; choose from {METHODS}")
    torch.manual_seed(cfg.run.seed)
    teacher_ac = load_teacher(teacher)
    styles = mocap = None
    ds_id = None
    if dataset is not None:
        from motionkit.dataset import load_dataset

        ds = load_dataset(dataset)
        ds_id = ds.dataset_id
        styles = _style_table(ds, cfg.clips)
        mocap = _mocap_set(ds, styles)
    sampler = styles.sampler(cfg.env, cfg.style_command_prob) if styles else None
    teacher_set = None
    if cfg.method in USES_TEACHER_D or cfg.method == "sd-full":
        key = hashlib.sha256(Path(teacher).read_bytes()).hexdigest()[:12]
        cache = Path(teacher).parent / f"teacher_amp_{key}_{cfg.teacher_buffer_steps}_{ds_id or 'uniform'}.npz"
        s, s2 = teacher_transitions(
            teacher_ac,
            replace(cfg.env, seed=cfg.env.seed + 1000),
            cfg.teacher_buffer_steps,
            cache if cfg.teacher_source == "cache" else None,
            sampler,
        )
        teacher_set = ExpertSet(s, s2)
    env = H1Env(cfg.env)
    env.command_sampler = sampler
    env.reset_all()
    init_std = cfg.dagger_std if cfg.method == "dagger" else 1.0
    ac = build_student(cfg.env, init_std)
    ppo = cfg.ppo
    if cfg.method == "dagger":
        ac.log_std.requires_grad_(False)
        ppo = replace(ppo, policy_coef=0.0, entropy_coef=0.0, value_coef=0.0, adaptive_lr=False, lr=1e-3)
    method = StudentMethod(cfg, env, teacher_ac, teacher_set, mocap, styles)
    meta = {
        "kind": "student",
        "method": cfg.method,
        "teacher": str(teacher),
        "dataset": ds_id,
        "clips": list(styles.names) if styles else [],
        "history": cfg.env.history,
        "w_teacher": cfg.w_teacher,
        "w_dataset": cfg.w_dataset,
    }
    runner = OnPolicyRunner(env, ac, method, cfg.run, ppo, meta=meta)
    if resume:
        runner.load(resume)
    runner.learn()
    return runner


def load_student(path: str) -> tuple[ActorCritic, dict]:
    ck = torch.load(path, map_location="cpu", weights_only=False)
    meta = ck.get("meta", {})
    ac = build_student(EnvConfig(history=int(meta.get("history", 5))))
    ac.load_state_dict(ck["model"])
    ac.eval()
    return ac, meta
