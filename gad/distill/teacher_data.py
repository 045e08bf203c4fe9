"""Online teacher rollouts: the real samples of the teacher discriminator.

A second env runs the teacher under the student's own command source. Each training
iteration it advances ``steps_per_iter`` steps and pushes the AMP transitions into a FIFO
(:class:`~gad.distill.discriminator.ReplayBuffer`), so D_teacher sees the teacher across the same
commands, resets and pushes as the student, not a one-off cache. Transitions within
``warmup_s`` of a reset are dropped (the robot settling from its reset pose is not the
teacher's gait). ``noise_std`` adds Gaussian action noise to the teacher; it is set to the
student's current exploration std so that D cannot tell the two apart by jitter alone.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import torch

from gad.distill.discriminator import ReplayBuffer
from gad.env import EnvConfig, H1Env
from gad.env.commands import CommandSource
from gad.rl.networks import ActorCritic


@dataclass(frozen=True)
class TeacherDataConfig:
    """The online teacher stream."""

    num_envs: int = 64
    """Envs of the teacher's own simulator."""
    steps_per_iter: int = 8
    """Teacher steps per training iteration (the teacher is fixed: the FIFO needs refreshing, not replacing)."""
    prefill_steps: int = 200
    """Steps collected before the first iteration."""
    capacity: int = 100_000
    """FIFO size (transitions)."""
    warmup_s: float = 1.0
    """Transitions within this many seconds after a reset are dropped."""
    seed_offset: int = 1000
    """The teacher env's seed is the student's plus this."""


class TeacherStream:
    """A teacher acting in its own env, filling a FIFO of (s, s') (see the module doc)."""

    def __init__(
        self,
        teacher: ActorCritic,
        env_cfg: EnvConfig,
        commands: CommandSource,
        cfg: TeacherDataConfig,
        device: torch.device | str,
    ) -> None:
        self.teacher, self.cfg = teacher, cfg
        self.env = H1Env(replace(env_cfg, num_envs=cfg.num_envs, seed=env_cfg.seed + cfg.seed_offset), commands)
        self.buffer = ReplayBuffer(cfg.capacity, 0, device)
        self.noise_std: torch.Tensor | float = 0.0
        self.gen = torch.Generator().manual_seed(env_cfg.seed + cfg.seed_offset)
        self._warm = int(round(cfg.warmup_s / self.env.dt))
        self.steps(cfg.prefill_steps)

    def steps(self, n: int) -> int:
        """Advance the teacher ``n`` steps; returns the number of transitions kept."""
        kept = 0
        for _ in range(n):
            obs = self.env.obs.privileged
            with torch.no_grad():
                a = self.teacher.act_mean(obs)
                if torch.is_tensor(self.noise_std) or self.noise_std > 0:
                    a = a + torch.randn(a.shape, generator=self.gen) * self.noise_std
            age = self.env.step_count.copy()  # steps since the reset, before this step
            res = self.env.step(a.numpy())
            keep = torch.as_tensor(age >= self._warm)
            if keep.any():
                dev = self.buffer.s.device
                self.buffer.add(res.amp_s[keep].to(dev), res.amp_s_next[keep].to(dev))
                kept += int(keep.sum())
        return kept

    def sample(self, k: int, gen: torch.Generator | None = None) -> tuple[torch.Tensor, ...]:
        return self.buffer.sample(k, gen)

    def __len__(self) -> int:
        return self.buffer.n

    @property
    def ready(self) -> bool:
        return self.buffer.n > 0
