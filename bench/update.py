"""The PPO update's cost for the teacher's (or the student's) networks: seconds per update, the arithmetic it
does, and the policy steps per second it allows, one thread.

    python bench/update.py [--net teacher|student] [--envs 256] [--steps 24] [--threads 1] [--repeats 5]

The update is 5 epochs of 4 minibatches over envs x steps samples (``PPOConfig``), forward and backward
through the actor and the critic. Its floating-point work is fixed by the networks and the batch, so the
printed GFLOP/s is the rate of its matrix products, and samples / update time is the highest policy
steps/s a training run can reach when the update does not overlap the collection. The same update with
torch's own ELU in place of :class:`gad.rl.activation.ELU` (the networks' activation, compiled where numba is
installed), and with ReLU (not the recipe), shows what the activation's exponential costs.
"""

from __future__ import annotations

import argparse
import time

import torch
from torch import nn

from gad.policy import student_network, teacher_network
from gad.rl.activation import ELU
from gad.rl.ppo import PPO, PPOConfig, Storage


def _flop_per_sample(net: nn.Module) -> int:
    """Forward and backward of the linear layers: 2 FLOP per multiply-add forward, as many for the weight
    gradient, and as many again for the input gradient except at the first layer (its input is data)."""
    macs = [m.in_features * m.out_features for m in net.modules() if isinstance(m, nn.Linear)]
    return 6 * sum(macs) - 2 * macs[0]


def _time_update(ac, t: int, n: int, repeats: int) -> float:
    torch.manual_seed(0)
    ppo = PPO(ac, PPOConfig())
    dim, cdim, act = ac.actor_norm.mean.shape[0], ac.critic_norm.mean.shape[0], ac.log_std.shape[0]
    st = Storage(t, n, dim, cdim, act)
    st.actor_obs.normal_()
    st.critic_obs.normal_()
    st.rewards.normal_()
    with torch.no_grad():
        d = ac.distribution(st.actor_obs.reshape(-1, dim))
        st.actions.copy_(d.sample().reshape(t, n, act))
        st.mu.copy_(d.mean.reshape(t, n, act))
        st.logp.copy_(d.log_prob(st.actions.reshape(-1, act)).sum(-1).reshape(t, n))
    last = torch.zeros(n)
    ppo.update(st, last)  # warm-up
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        ppo.update(st, last)
        best = min(best, time.perf_counter() - t0)
    return best


NETS = {"teacher": lambda: teacher_network(init_std=0.5), "student": lambda: student_network(5, init_std=0.3)}
"""The networks a PPO update can train here."""

ACTIVATIONS: dict[str, type[nn.Module]] = {"ELU (recipe)": ELU, "torch ELU": nn.ELU, "ReLU": nn.ReLU}
"""Activation variants, the recipe's first."""


def _with_activation(net: nn.Module, act: type[nn.Module]) -> nn.Module:
    for seq in [m for m in net.modules() if isinstance(m, nn.Sequential)]:
        for child, m in list(seq.named_children()):
            if isinstance(m, ELU | nn.ELU):
                setattr(seq, child, act())
    return net


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--net", default="teacher", choices=sorted(NETS))
    p.add_argument("--envs", type=int, default=256)
    p.add_argument("--steps", type=int, default=24)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--repeats", type=int, default=5)
    a = p.parse_args()
    torch.set_num_threads(a.threads)
    cfg = PPOConfig()
    samples = a.envs * a.steps
    ac = NETS[a.net]()
    gflop = (_flop_per_sample(ac.actor) + _flop_per_sample(ac.critic)) * samples * cfg.epochs / 1e9
    print(f"{a.net} networks, {samples} samples x {cfg.epochs} epochs of {cfg.minibatches} minibatches, {a.threads} thread(s)")
    print(f"{'variant':>14s} {'s / update':>10s} {'GFLOP':>7s} {'GFLOP/s':>8s} {'samples/s':>10s}")
    for name, act in ACTIVATIONS.items():
        torch.manual_seed(0)
        s = _time_update(_with_activation(NETS[a.net](), act), a.steps, a.envs, a.repeats)
        print(f"{name:>14s} {s:10.3f} {gflop:7.1f} {gflop / s:8.1f} {samples / s:10.0f}")


if __name__ == "__main__":
    main()
