"""PPO with GAE, clipped surrogate, value clipping, KL-adaptive learning rate (rsl_rl style).

The loss pieces are pure functions (``compute_gae``, ``ppo_losses``) so they can be
checked against hand-computed values.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from gad.networks import ActorCritic


@dataclass(frozen=True)
class PPOConfig:
    """PPO hyper-parameters."""

    gamma: float = 0.99
    """Discount."""
    lam: float = 0.95
    """GAE lambda."""
    clip: float = 0.2
    """Surrogate and value clip range."""
    epochs: int = 5
    """Passes over each rollout."""
    minibatches: int = 4
    """Minibatches per epoch."""
    lr: float = 1e-3
    """Initial learning rate."""
    adaptive_lr: bool = True
    """Adapt the learning rate to keep the KL near ``desired_kl``."""
    desired_kl: float = 0.01
    """Target KL for the adaptive schedule."""
    value_coef: float = 1.0
    """Weight of the value loss."""
    entropy_coef: float = 0.005
    """Weight of the entropy bonus."""
    max_grad_norm: float = 1.0
    """Gradient clipping."""
    clip_value: bool = True
    """Clip the value update around the old values."""
    policy_coef: float = 1.0
    """Weight of the surrogate loss (0 for pure supervised distillation such as DAgger)."""


def compute_gae(
    rewards: torch.Tensor, values: torch.Tensor, dones: torch.Tensor, last_values: torch.Tensor, gamma: float, lam: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """Advantages and returns. rewards, values, dones (T, N); last_values (N,).

    ``dones[t]`` means the episode ended at step t, so step t+1's value is not used.
    (Timeouts are handled by the caller adding gamma * V to the reward.)
    """
    t_len = rewards.shape[0]
    adv = torch.zeros_like(rewards)
    gae = torch.zeros_like(last_values)
    for t in reversed(range(t_len)):
        next_v = last_values if t == t_len - 1 else values[t + 1]
        nonterminal = 1.0 - dones[t].float()
        delta = rewards[t] + gamma * next_v * nonterminal - values[t]
        gae = delta + gamma * lam * nonterminal * gae
        adv[t] = gae
    return adv, adv + values


def ppo_losses(
    new_logp: torch.Tensor,
    old_logp: torch.Tensor,
    adv: torch.Tensor,
    values: torch.Tensor,
    old_values: torch.Tensor,
    returns: torch.Tensor,
    clip: float,
    clip_value: bool,
) -> dict[str, torch.Tensor]:
    """Clipped surrogate loss and (clipped) value loss, as means over the batch."""
    ratio = torch.exp(new_logp - old_logp)
    surr = -torch.min(ratio * adv, torch.clamp(ratio, 1 - clip, 1 + clip) * adv).mean()
    if clip_value:
        v_clipped = old_values + (values - old_values).clamp(-clip, clip)
        v_loss = torch.max((values - returns) ** 2, (v_clipped - returns) ** 2).mean()
    else:
        v_loss = ((values - returns) ** 2).mean()
    return {"surrogate": surr, "value": v_loss}


class Storage:
    """One rollout of T steps for N envs."""

    def __init__(self, t: int, n: int, actor_dim: int, critic_dim: int, act_dim: int, device: torch.device | str = "cpu") -> None:
        def z(*shape: int, dtype: torch.dtype = torch.float32) -> torch.Tensor:
            return torch.zeros(*shape, device=device, dtype=dtype)

        self.actor_obs = z(t, n, actor_dim)
        self.critic_obs = z(t, n, critic_dim)
        self.actions = z(t, n, act_dim)
        self.mu = z(t, n, act_dim)
        self.logp = z(t, n)
        self.values = z(t, n)
        self.rewards = z(t, n)
        self.dones = z(t, n, dtype=torch.bool)
        self.aux = z(t, n, act_dim)  # e.g. teacher actions for DAgger losses
        self.t = 0

    def add(self, **kw: torch.Tensor) -> None:
        for k, v in kw.items():
            getattr(self, k)[self.t] = v
        self.t += 1


class PPO:
    """The learner: owns the optimiser, updates an :class:`ActorCritic` from a :class:`Storage`."""

    def __init__(self, ac: ActorCritic, cfg: PPOConfig = PPOConfig()) -> None:
        self.ac = ac
        self.cfg = cfg
        self.lr = cfg.lr
        self.opt = torch.optim.Adam(ac.parameters(), lr=cfg.lr)

    def update(self, st: Storage, last_values: torch.Tensor, extra_loss=None) -> dict[str, float]:
        """PPO epochs over the storage. ``extra_loss(idx_actor_obs, dist, batch)`` adds an auxiliary term."""
        c = self.cfg
        adv, ret = compute_gae(st.rewards, st.values, st.dones, last_values, c.gamma, c.lam)
        t, n = st.rewards.shape
        flat = lambda x: x.reshape(t * n, *x.shape[2:])
        a_obs, c_obs, acts, logp0, v0 = flat(st.actor_obs), flat(st.critic_obs), flat(st.actions), flat(st.logp), flat(st.values)
        mu0, aux = flat(st.mu), flat(st.aux)
        adv_f, ret_f = flat(adv), flat(ret)
        adv_f = (adv_f - adv_f.mean()) / (adv_f.std() + 1e-8)
        total = t * n
        mb = total // c.minibatches
        logs = {"surrogate": 0.0, "value": 0.0, "entropy": 0.0, "kl": 0.0, "extra": 0.0}
        count = 0
        std0 = self.ac.log_std.exp().detach().clone()  # the collecting policy's std
        for _ in range(c.epochs):
            perm = torch.randperm(total, device=st.rewards.device)
            for k in range(c.minibatches):
                idx = perm[k * mb : (k + 1) * mb]
                dist = self.ac.distribution(a_obs[idx])
                new_logp = dist.log_prob(acts[idx]).sum(-1)
                values = self.ac.value(c_obs[idx])
                losses = ppo_losses(new_logp, logp0[idx], adv_f[idx], values, v0[idx], ret_f[idx], c.clip, c.clip_value)
                entropy = dist.entropy().sum(-1).mean()
                loss = c.policy_coef * losses["surrogate"] + c.value_coef * losses["value"] - c.entropy_coef * entropy
                if extra_loss is not None:
                    e = extra_loss(dist, aux[idx])
                    loss = loss + e
                    logs["extra"] += float(e.detach())
                with torch.no_grad():
                    kl = torch.sum(
                        torch.log(dist.stddev / std0) + (std0**2 + (mu0[idx] - dist.mean) ** 2) / (2 * dist.stddev**2) - 0.5, -1
                    ).mean()
                if c.adaptive_lr:
                    if kl > 2 * c.desired_kl:
                        self.lr = max(1e-5, self.lr / 1.5)
                    elif 0 < kl < c.desired_kl / 2:
                        self.lr = min(1e-2, self.lr * 1.5)
                    for g in self.opt.param_groups:
                        g["lr"] = self.lr
                self.opt.zero_grad()
                loss.backward()
                torch.nn.utils.clip_grad_norm_(self.ac.parameters(), c.max_grad_norm)
                self.opt.step()
                logs["surrogate"] += float(losses["surrogate"].detach())
                logs["value"] += float(losses["value"].detach())
                logs["entropy"] += float(entropy.detach())
                logs["kl"] += float(kl)
                count += 1
        out = {k: v / count for k, v in logs.items()}
        out["lr"] = self.lr
        return out
