"""AMP-style discriminators on transitions (s, s') of the 47-value feature (or a subset of it).

Two forms (``DiscConfig.form``):

- ``lsq``, the paper's (GAD): min_D E_real[(D - 1)^2] + E_student[(D + 1)^2] + lambda E_real[||grad D||^2],
  reward r = max(0, 1 - 0.25 (D - 1)^2). Where real and student samples do not overlap, every student
  sample sits at D = -1 and the reward is exactly 0: it ranks nothing.
- ``wasserstein``, a critic with a soft boundary (HumanMimic): c = tanh(eta D),
  min_D E_student[c] - E_real[c] + lambda E_interp[(||grad D|| - 1)^2] on random interpolates of real and
  student samples, reward r = (1 + c) / 2 in (0, 1). The critic's slope is held near 1, so a student far
  from the mocap still reads a critic value that grows as it comes closer.

``features`` restricts the inputs to some of the 47 values (e.g. a teacher discriminator that does not
see the upper body whose posture comes from the mocap).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from gad.rl import distributed
from gad.rl.networks import RunningNorm, mlp
from motionkit.data.features import AMP_DIM, layout_slices


@dataclass(frozen=True)
class DiscConfig:
    """Discriminator size and training."""

    hidden: tuple[int, ...] = (256, 128)
    """Hidden layer sizes."""
    lr: float = 3e-4
    """Adam learning rate."""
    grad_penalty: float = 5.0
    """lambda of the gradient penalty (on real samples only)."""
    batch_size: int = 512
    """Real and fake samples per discriminator step."""
    steps_per_iter: int = 4
    """Discriminator steps after each policy update."""
    replay_size: int = 100_000
    """Capacity of the student-transition replay buffer."""
    logit_reg: float = 0.01
    """L2 penalty on the output layer weights (AMP practice)."""
    form: str = "lsq"
    """``lsq`` (the paper's least-squares form) or ``wasserstein`` (bounded critic, see the module doc)."""
    eta: float = 0.3
    """Soft boundary of the ``wasserstein`` critic, c = tanh(eta D)."""

    def __post_init__(self) -> None:
        if self.form not in DISC_FORMS:
            raise ValueError(f"discriminator form {self.form!r} is not one of {DISC_FORMS}")


DISC_FORMS = ("lsq", "wasserstein")


def lsq_loss(d_real: torch.Tensor, d_fake: torch.Tensor) -> torch.Tensor:
    """Least-squares GAN loss with targets +1 (real) and -1 (student)."""
    return ((d_real - 1.0) ** 2).mean() + ((d_fake + 1.0) ** 2).mean()


def style_reward(d: torch.Tensor) -> torch.Tensor:
    """r = max(0, 1 - 0.25 (D - 1)^2)."""
    return torch.clamp(1.0 - 0.25 * (d - 1.0) ** 2, min=0.0)


def critic_reward(d: torch.Tensor, eta: float) -> torch.Tensor:
    """r = (1 + tanh(eta D)) / 2 of the ``wasserstein`` form."""
    return 0.5 * (1.0 + torch.tanh(eta * d))


LEG_POSE_GROUPS = ("root_height", "roll_pitch")
"""AMP feature groups that a teacher discriminator blind to the legs' pose leaves out with the leg joints' positions."""


def features_without(
    joints: np.ndarray, positions: np.ndarray | None = None, groups: tuple[str, ...] = ()
) -> tuple[int, ...] | None:
    """AMP feature indices without the positions and velocities of ``joints``, the positions of ``positions``
    and the layout ``groups`` (None: all 47)."""
    sl = layout_slices()
    drop = {sl["joint_pos"].start + int(j) for j in joints} | {sl["joint_vel"].start + int(j) for j in joints}
    drop |= {sl["joint_pos"].start + int(j) for j in (positions if positions is not None else ())}
    drop |= {i for g in groups for i in range(AMP_DIM)[sl[g]]}
    return tuple(i for i in range(AMP_DIM) if i not in drop) if drop else None


class Discriminator(nn.Module):
    """D(s, s' [, condition]) -> scalar. Inputs are normalised by running statistics of raw features.

    ``features`` (indices into the 47 AMP values) selects what it sees; all of them by default."""

    def __init__(self, cfg: DiscConfig = DiscConfig(), cond_dim: int = 0, features: tuple[int, ...] | None = None) -> None:
        super().__init__()
        self.cfg = cfg
        self.cond_dim = cond_dim
        self.features = tuple(range(AMP_DIM)) if features is None else tuple(int(i) for i in features)
        self._all = self.features == tuple(range(AMP_DIM))
        dim = len(self.features)
        self.norm = RunningNorm(dim)
        self.trunk = mlp([2 * dim + cond_dim, *cfg.hidden], out_act=True)
        self.out = nn.Linear(cfg.hidden[-1], 1)
        self.opt = torch.optim.Adam(self.parameters(), lr=cfg.lr, fused=True)

    def _pick(self, s: torch.Tensor) -> torch.Tensor:
        return s if self._all else s[..., list(self.features)]

    def _head(self, a: torch.Tensor, b: torch.Tensor, cond: torch.Tensor | None) -> torch.Tensor:
        x = torch.cat([a, b] + ([cond] if cond is not None and self.cond_dim else []), dim=-1)
        return self.out(self.trunk(x)).squeeze(-1)

    def forward(self, s: torch.Tensor, s_next: torch.Tensor, cond: torch.Tensor | None = None) -> torch.Tensor:
        return self._head(self.norm(self._pick(s)), self.norm(self._pick(s_next)), cond)

    def gradient_penalty(self, s: torch.Tensor, s_next: torch.Tensor, cond: torch.Tensor | None = None) -> torch.Tensor:
        """E ||d D / d(s, s')||^2 on the given (real) samples, w.r.t. the normalised inputs."""
        return self._scored_penalty(s, s_next, cond)[1]

    def _scored_penalty(
        self, s: torch.Tensor, s_next: torch.Tensor, cond: torch.Tensor | None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """D on the samples and :meth:`gradient_penalty` there, from one forward pass."""
        a = self.norm(self._pick(s)).detach().requires_grad_(True)
        b = self.norm(self._pick(s_next)).detach().requires_grad_(True)
        d = self._head(a, b, cond)
        (ga, gb) = torch.autograd.grad(d.sum(), (a, b), create_graph=True)
        return d, (ga.pow(2).sum(-1) + gb.pow(2).sum(-1)).mean()

    def interpolate_penalty(self, real: tuple, fake: tuple, gen: torch.Generator | None = None) -> torch.Tensor:
        """E (||d D / d(s, s')|| - 1)^2 on random interpolates of real and fake samples (WGAN-GP)."""
        ra, rb = self.norm(self._pick(real[0])), self.norm(self._pick(real[1]))
        fa, fb = self.norm(self._pick(fake[0])), self.norm(self._pick(fake[1]))
        u = torch.rand(ra.shape[0], 1, generator=gen).to(ra.device)
        a = (u * ra + (1 - u) * fa).detach().requires_grad_(True)
        b = (u * rb + (1 - u) * fb).detach().requires_grad_(True)
        cond = real[2] if self.cond_dim else None
        (ga, gb) = torch.autograd.grad(self._head(a, b, cond).sum(), (a, b), create_graph=True)
        return ((ga.pow(2).sum(-1) + gb.pow(2).sum(-1) + 1e-12).sqrt() - 1.0).pow(2).mean()

    def loss(self, real: tuple, fake: tuple, gen: torch.Generator | None = None) -> dict[str, torch.Tensor]:
        """The loss terms of one step; ``gen`` draws the Wasserstein penalty's interpolation weights."""
        d_fake = self(*fake)
        reg = self.out.weight.pow(2).sum()
        if self.cfg.form == "wasserstein":
            eta = self.cfg.eta
            d_real = self(*real)
            gp = self.interpolate_penalty(real, fake, gen)
            main = torch.tanh(eta * d_fake).mean() - torch.tanh(eta * d_real).mean()
        else:  # the penalty is on the real samples: their forward pass serves both terms
            d_real, gp = self._scored_penalty(*real)
            main = lsq_loss(d_real, d_fake)
        total = main + self.cfg.grad_penalty * gp + self.cfg.logit_reg * reg
        return {"total": total, "lsq": main, "gp": gp, "d_real": d_real.mean(), "d_fake": d_fake.mean()}

    def update(self, real: tuple, fake: tuple, gen: torch.Generator | None = None) -> dict[str, float]:
        """One optimiser step; the normaliser is fed the raw features of both batches first. ``gen``: as in :meth:`loss`."""

        with torch.no_grad():
            self.norm.update(distributed.gather_rows(self._pick(torch.cat([real[0], fake[0]]))))
        losses = self.loss(real, fake, gen)
        self.opt.zero_grad()
        losses["total"].backward()
        distributed.average_gradients(list(self.parameters()))
        self.opt.step()
        return {k: float(v.detach()) for k, v in losses.items()}

    @torch.no_grad()
    def init_normaliser(self, mean: np.ndarray, std: np.ndarray, count: int) -> None:
        """Start the input normaliser from known statistics (e.g. a dataset's stored AMP mean/std, (47,))."""
        idx = list(self.features)
        self.norm.mean.copy_(torch.as_tensor(np.asarray(mean)[idx], dtype=torch.float32))
        self.norm.var.copy_(torch.as_tensor(np.asarray(std)[idx], dtype=torch.float32) ** 2)
        self.norm.count.fill_(float(count))

    @torch.no_grad()
    def reward(self, s: torch.Tensor, s_next: torch.Tensor, cond: torch.Tensor | None = None) -> torch.Tensor:
        d = self(s, s_next, cond)
        return critic_reward(d, self.cfg.eta) if self.cfg.form == "wasserstein" else style_reward(d)


class ReplayBuffer:
    """FIFO of transitions (s, s', cond) as float32 tensors."""

    def __init__(self, capacity: int, cond_dim: int = 0, device: torch.device | str = "cpu") -> None:
        self.s = torch.zeros(capacity, AMP_DIM, device=device)
        self.s2 = torch.zeros(capacity, AMP_DIM, device=device)
        self.c = torch.zeros(capacity, cond_dim, device=device)
        self.capacity, self.n, self.i = capacity, 0, 0

    def add(self, s: torch.Tensor, s2: torch.Tensor, c: torch.Tensor | None = None) -> None:
        k = s.shape[0]
        idx = (torch.arange(k, device=self.s.device) + self.i) % self.capacity
        self.s[idx], self.s2[idx] = s, s2
        if c is not None and self.c.shape[1]:
            self.c[idx] = c
        self.i = (self.i + k) % self.capacity
        self.n = min(self.n + k, self.capacity)

    def sample(self, k: int, gen: torch.Generator | None = None) -> tuple[torch.Tensor, ...]:
        idx = torch.randint(0, self.n, (k,), generator=gen).to(self.s.device)
        return self.s.index_select(0, idx), self.s2.index_select(0, idx), self.c.index_select(0, idx)  # x[idx], faster


class ExpertSet:
    """Fixed real transitions (teacher rollouts or mocap) with optional condition vectors.

    With ``groups`` (N,) ints, :meth:`sample` draws the same number from every group (stratified:
    a short style weighs as much as a long one), else uniformly over all transitions.
    """

    def __init__(self, s: np.ndarray, s2: np.ndarray, cond: np.ndarray | None = None, groups: np.ndarray | None = None) -> None:
        self.s = torch.as_tensor(s, dtype=torch.float32)
        self.s2 = torch.as_tensor(s2, dtype=torch.float32)
        self.c = torch.as_tensor(cond, dtype=torch.float32) if cond is not None else torch.zeros(len(self.s), 0)
        self.group_index = (
            [torch.as_tensor(np.flatnonzero(groups == g)) for g in np.unique(groups)] if groups is not None else None
        )

    def __len__(self) -> int:
        return self.s.shape[0]

    def to(self, device: torch.device | str) -> ExpertSet:
        self.s, self.s2, self.c = self.s.to(device), self.s2.to(device), self.c.to(device)
        return self

    def sample(self, k: int, gen: torch.Generator | None = None) -> tuple[torch.Tensor, ...]:
        if self.group_index is None:
            idx = torch.randint(0, len(self), (k,), generator=gen)
        else:
            g = len(self.group_index)
            per = [k // g + (1 if i < k % g else 0) for i in range(g)]
            idx = torch.cat(
                [gi[torch.randint(0, len(gi), (n,), generator=gen)] for gi, n in zip(self.group_index, per, strict=True)]
            )
        idx = idx.to(self.s.device)
        return self.s.index_select(0, idx), self.s2.index_select(0, idx), self.c.index_select(0, idx)
