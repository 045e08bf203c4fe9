"""PPO with GAE, clipped surrogate, value clipping, KL-adaptive learning rate (rsl_rl style).

The loss pieces are pure functions (``compute_gae``, ``ppo_losses``) so they can be
checked against hand-computed values.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch

from gad.rl import distributed
from gad.rl.networks import ActorCritic


@dataclass(frozen=True)
class PPOConfig:
    """PPO hyper-parameters."""

    gamma: float = 0.99
    """Discount."""
    lam: float = 0.95
    """GAE lambda."""
    clip: float = 0.2
    """Surrogate clip range (and value clip range when ``clip_value``)."""
    epochs: int = 5
    """Passes over each rollout."""
    minibatches: int = 4
    """Minibatches per epoch."""
    lr: float = 1e-3
    """Initial actor learning rate."""
    adaptive_lr: bool = True
    """Adapt the actor learning rate once per epoch to keep the epoch's mean KL near ``desired_kl``."""
    desired_kl: float = 0.01
    """Target KL for the adaptive schedule."""
    lr_bounds: tuple[float, float] = (1e-4, 1e-2)
    """The adaptive actor learning rate stays inside these bounds."""
    critic_lr: float = 1e-3
    """Learning rate of the critic's own optimiser (fixed)."""
    value_coef: float = 1.0
    """Weight of the value loss (0: the critic is not trained)."""
    entropy_coef: float = 0.005
    """Weight of the entropy bonus."""
    max_grad_norm: float = 1.0
    """Gradient clipping, actor and critic separately."""
    clip_value: bool = False
    """Clip the value update around the old values (off: returns move by far more than the clip range)."""
    policy_coef: float = 1.0
    """Weight of the surrogate loss (0 for pure supervised distillation such as DAgger)."""
    advantage_weights: tuple[float, ...] = ()
    """With a critic of several value heads (one per reward source): the weight of each head's standardised
    advantage (:func:`combine_advantages`); () for one head."""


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
        nonterminal = (1.0 - dones[t].float()).reshape(-1, *([1] * (values.dim() - 2)))  # (N,), or (N, 1) for heads
        delta = rewards[t] + gamma * next_v * nonterminal - values[t]
        gae = delta + gamma * lam * nonterminal * gae
        adv[t] = gae
    return adv, adv + values


def combine_advantages(adv: torch.Tensor, weights: tuple[float, ...]) -> torch.Tensor:
    """(T, N) advantage of (T, N, K) per-source advantages: each standardised over the batch, then weighted by
    ``weights`` (K,) and summed, so each reward source moves the policy by its weight whatever its scale."""
    if adv.shape[-1] != len(weights):
        raise ValueError(f"{adv.shape[-1]} value heads but {len(weights)} advantage weights")
    flat = adv.reshape(-1, adv.shape[-1])
    z = (adv - flat.mean(0)) / (flat.std(0) + 1e-8)
    return (z * torch.as_tensor(weights, dtype=adv.dtype, device=adv.device)).sum(-1)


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


def reference_kl(mu0: torch.Tensor, std0: torch.Tensor, dist: torch.distributions.Normal) -> torch.Tensor:
    """Mean over the batch of KL(N(mu0, std0) || dist), summed over the action dimensions: how far an update moved
    the policy from the one it started from (the adaptive learning rate's measure)."""
    return torch.sum(torch.log(dist.stddev / std0) + (std0**2 + (mu0 - dist.mean) ** 2) / (2 * dist.stddev**2) - 0.5, -1).mean()


class Storage:
    """One rollout of T steps for N envs."""

    def __init__(
        self, t: int, n: int, actor_dim: int, critic_dim: int, act_dim: int, device: torch.device | str = "cpu", heads: int = 1
    ) -> None:
        """``heads`` > 1: rewards and values (t, n, heads), one column per reward source."""

        def z(*shape: int, dtype: torch.dtype = torch.float32) -> torch.Tensor:
            return torch.zeros(*shape, device=device, dtype=dtype)

        per = (heads,) if heads > 1 else ()

        self.actor_obs = z(t, n, actor_dim)
        self.critic_obs = z(t, n, critic_dim)
        self.actions = z(t, n, act_dim)
        self.mu = z(t, n, act_dim)
        self.logp = z(t, n)
        self.values = z(t, n, *per)
        self.rewards = z(t, n, *per)
        self.dones = z(t, n, dtype=torch.bool)
        self.aux = z(t, n, act_dim)  # e.g. teacher actions for DAgger losses
        self.t = 0

    def add(self, **kw: torch.Tensor) -> None:
        for k, v in kw.items():
            getattr(self, k)[self.t] = v
        self.t += 1


def load_optimizer_state(opt: torch.optim.Optimizer, state: dict) -> None:
    """Load a saved optimiser state into ``opt`` keeping ``opt``'s own ``fused`` setting: a state saved by an
    unfused optimiser would otherwise switch it back to one kernel per parameter tensor."""
    groups = [{**saved, "fused": own.get("fused")} for saved, own in zip(state["param_groups"], opt.param_groups, strict=True)]
    opt.load_state_dict({**state, "param_groups": groups})


class PPO:
    """The learner: owns two optimisers (actor with the log-std, critic) and updates an :class:`ActorCritic`."""

    def __init__(self, ac: ActorCritic, cfg: PPOConfig = PPOConfig()) -> None:
        self.ac = ac
        self.cfg = cfg
        self.lr = cfg.lr
        self._fixed_last = False  # the previous update ran at a fixed rate (a warm start)
        self.actor_params = [p for n, p in ac.named_parameters() if not n.startswith("critic.")]
        self.critic_params = [p for n, p in ac.named_parameters() if n.startswith("critic.")]
        self.opt = torch.optim.Adam(self.actor_params, lr=cfg.lr, fused=True)  # one kernel per step, not one per tensor
        self.critic_opt = torch.optim.Adam(self.critic_params, lr=cfg.critic_lr, fused=True)

    def state_dict(self) -> dict:
        return {
            "actor": self.opt.state_dict(),
            "critic": self.critic_opt.state_dict(),
            "lr": self.lr,
            "fixed_last": self._fixed_last,
        }

    def load_state_dict(self, d: dict) -> None:
        load_optimizer_state(self.opt, d["actor"])
        load_optimizer_state(self.critic_opt, d["critic"])
        self._fixed_last = bool(d.get("fixed_last", False))
        self._set_lr(float(d["lr"]))

    def _set_lr(self, lr: float) -> None:
        self.lr = lr
        for g in self.opt.param_groups:
            g["lr"] = lr

    def _adapt_lr(self, kl: float) -> None:
        c = self.cfg
        if not c.adaptive_lr:
            return
        lo, hi = c.lr_bounds
        if kl > 2 * c.desired_kl:
            self._set_lr(max(lo, self.lr / 1.5))
        elif kl < c.desired_kl / 2:
            self._set_lr(min(hi, self.lr * 1.5))

    def _step(self, loss: torch.Tensor) -> None:
        """One step of the actor's and the critic's optimisers on ``loss`` (disjoint parameters: one backward for both)."""
        self.opt.zero_grad()
        self.critic_opt.zero_grad()
        loss.backward()
        distributed.average_gradients(self.actor_params + self.critic_params)  # no-op in one process
        torch.nn.utils.clip_grad_norm_(self.actor_params, self.cfg.max_grad_norm)
        torch.nn.utils.clip_grad_norm_(self.critic_params, self.cfg.max_grad_norm)
        self.opt.step()
        if self.cfg.value_coef > 0:
            self.critic_opt.step()

    def update(
        self, st: Storage, last_values: torch.Tensor, extra_loss=None, progress: Callable[[], None] | None = None
    ) -> dict[str, float]:
        """PPO epochs over the storage; ``extra_loss(dist, aux)`` adds an actor term (DAgger), ``progress()`` runs per minibatch."""
        c = self.cfg
        if not c.adaptive_lr or self._fixed_last:  # a fixed rate, or the adaptive one starting after fixed ones
            self._set_lr(c.lr)
        self._fixed_last = not c.adaptive_lr
        adv, ret = compute_gae(st.rewards, st.values, st.dones, last_values, c.gamma, c.lam)
        if adv.dim() == 3:  # one column per reward source
            adv = combine_advantages(adv, c.advantage_weights)
        t, n = st.rewards.shape[:2]
        flat = lambda x: x.reshape(t * n, *x.shape[2:])
        with torch.no_grad():  # the normalisers' statistics hold through the update: normalise each sample once
            a_obs, c_obs = self.ac.actor_norm(flat(st.actor_obs)), self.ac.critic_norm(flat(st.critic_obs))
        acts, logp0, v0, mu0, aux, ret_f, adv_f = (flat(x) for x in (st.actions, st.logp, st.values, st.mu, st.aux, ret, adv))
        adv_f = (adv_f - adv_f.mean()) / (adv_f.std() + 1e-8)
        total = t * n
        mb = total // c.minibatches
        logs = {"surrogate": 0.0, "value": 0.0, "entropy": 0.0, "kl": 0.0, "extra": 0.0}
        count = 0
        std0 = self.ac.log_std.exp().detach().clone()  # the std the update starts from (the KL's reference, with st.mu)
        for _ in range(c.epochs):
            perm = torch.randperm(total, device=st.rewards.device)
            epoch_kl = 0.0
            for k in range(c.minibatches):
                idx = perm[k * mb : (k + 1) * mb]
                take = lambda x, idx=idx: x.index_select(0, idx)  # x[idx], at a quarter of its cost on the CPU
                dist = self.ac.distribution(take(a_obs), normalised=True)
                new_logp = dist.log_prob(take(acts)).sum(-1)
                losses = ppo_losses(
                    new_logp,
                    take(logp0),
                    take(adv_f),
                    self.ac.value(take(c_obs), normalised=True),
                    take(v0),
                    take(ret_f),
                    c.clip,
                    c.clip_value,
                )
                entropy = dist.entropy().sum(-1).mean()
                actor_loss = c.policy_coef * losses["surrogate"] - c.entropy_coef * entropy
                if extra_loss is not None:
                    e = extra_loss(dist, take(aux))
                    actor_loss = actor_loss + e
                    logs["extra"] += float(e.detach())
                with torch.no_grad():
                    kl = reference_kl(take(mu0), std0, dist)
                self._step(actor_loss + c.value_coef * losses["value"])
                if progress is not None:
                    progress()
                for key, value in (*losses.items(), ("entropy", entropy), ("kl", kl)):
                    logs[key] += float(value.detach())
                epoch_kl += float(kl) / c.minibatches
                count += 1
            self._adapt_lr(distributed.mean_scalar(epoch_kl))
        out = {k: v / count for k, v in logs.items()}
        out["lr"] = self.lr
        out["action_std"] = float(self.ac.log_std.exp().mean().detach())
        return out
