"""Networks: MLPs, the actor-critic, the student's history encoder, running normalisation."""

from __future__ import annotations

import torch
from torch import nn

from gad.rl.activation import ELU


def mlp(sizes: list[int], act: type[nn.Module] = ELU, out_act: bool = False) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2 or out_act:
            layers.append(act())
    return nn.Sequential(*layers)


class RunningNorm(nn.Module):
    """Running mean/variance normaliser (Chan's parallel update); its statistics are buffers (saved)."""

    mean: torch.Tensor
    var: torch.Tensor
    count: torch.Tensor

    def __init__(self, dim: int, eps: float = 1e-5, clip: float = 10.0) -> None:
        super().__init__()
        self.register_buffer("mean", torch.zeros(dim))
        self.register_buffer("var", torch.ones(dim))
        self.register_buffer("count", torch.tensor(eps))
        self.clip = clip
        self.eps = eps

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        x = x.reshape(-1, x.shape[-1]).to(self.mean.dtype)
        bm, bv, bc = x.mean(0), x.var(0, unbiased=False), x.shape[0]
        delta = bm - self.mean
        tot = self.count + bc
        self.mean += delta * bc / tot
        self.var = (self.var * self.count + bv * bc + delta**2 * self.count * bc / tot) / tot
        self.count = tot

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.clamp((x - self.mean) / torch.sqrt(self.var + self.eps), -self.clip, self.clip)


class HistoryEncoder(nn.Module):
    """Partial-state encoder E: N-step history (N*D) -> context latent (paper, Asymmetric Actor-critic)."""

    def __init__(self, frame_dim: int, history: int, latent: int = 32, hidden: tuple[int, ...] = (128, 64)) -> None:
        super().__init__()
        self.frame_dim, self.history = frame_dim, history
        self.net = mlp([frame_dim * history, *hidden, latent])

    def forward(self, hist: torch.Tensor) -> torch.Tensor:
        return self.net(hist)


class StudentActor(nn.Module):
    """Student policy mean: [E(history), current obs, command (, clock)] -> MLP -> action."""

    def __init__(
        self,
        frame_dim: int,
        history: int,
        act_dim: int,
        hidden: tuple[int, ...] = (256, 128, 64),
        latent: int = 32,
        extra: int = 3,
    ) -> None:
        super().__init__()
        self.frame_dim, self.history = frame_dim, history
        self.encoder = HistoryEncoder(frame_dim, history, latent)
        self.head = mlp([latent + frame_dim + extra, *hidden, act_dim])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """x = concat(history (N*D), current (D), ``extra`` inputs: command (3), a clocked student's clock (2))."""
        h = x[:, : self.frame_dim * self.history]
        cur = x[:, self.frame_dim * self.history :]
        return self.head(torch.cat([self.encoder(h), cur], dim=-1))


class ActorCritic(nn.Module):
    """Gaussian policy with state-independent log std, and a value function (possibly asymmetric)."""

    def __init__(
        self,
        actor: nn.Module,
        actor_dim: int,
        critic_dim: int,
        act_dim: int,
        critic_hidden: tuple[int, ...] = (256, 128, 64),
        init_std: float | tuple[float, ...] = 1.0,
        value_heads: int = 1,
    ) -> None:
        """``value_heads`` > 1: the critic has one value output per reward source (see :func:`gad.rl.ppo.combine_advantages`)."""
        super().__init__()
        self.actor = actor
        self.value_heads = value_heads
        self.critic = mlp([critic_dim, *critic_hidden, value_heads])
        std = torch.as_tensor(init_std, dtype=torch.float32).expand(act_dim).clone()
        self.log_std = nn.Parameter(torch.log(std))
        self.actor_norm = RunningNorm(actor_dim)
        self.critic_norm = RunningNorm(critic_dim)

    def distribution(self, actor_obs: torch.Tensor, normalised: bool = False) -> torch.distributions.Normal:
        """The action distribution; ``normalised``: ``actor_obs`` has been through ``actor_norm`` already."""
        mu = self.actor(actor_obs if normalised else self.actor_norm(actor_obs))
        return torch.distributions.Normal(mu, self.log_std.exp().expand_as(mu))

    def act_mean(self, actor_obs: torch.Tensor) -> torch.Tensor:
        return self.actor(self.actor_norm(actor_obs))

    def value(self, critic_obs: torch.Tensor, normalised: bool = False) -> torch.Tensor:
        """(B,) values, or (B, value_heads) with several heads; ``normalised`` as in :meth:`distribution`."""
        v = self.critic(critic_obs if normalised else self.critic_norm(critic_obs))
        return v.squeeze(-1) if self.value_heads == 1 else v


def mlp_actor_critic(
    actor_dim: int,
    critic_dim: int,
    act_dim: int,
    hidden: tuple[int, ...] = (256, 128, 64),
    init_std: float | tuple[float, ...] = 1.0,
) -> ActorCritic:
    """An MLP actor and critic of the same hidden sizes; ``init_std`` one value or one per action."""
    return ActorCritic(mlp([actor_dim, *hidden, act_dim]), actor_dim, critic_dim, act_dim, hidden, init_std)
