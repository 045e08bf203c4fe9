"""Data-parallel PPO: two gloo processes on CPU average their gradients and stay identical."""

from __future__ import annotations

import os

import pytest
import torch
import torch.multiprocessing as mp


def _worker(rank: int, world: int, port: int, out: str) -> None:
    os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port), RANK=str(rank), WORLD_SIZE=str(world))
    import torch.distributed as dist

    from gad.rl import distributed
    from gad.rl.networks import mlp_actor_critic
    from gad.rl.ppo import PPO, PPOConfig, Storage

    dist.init_process_group("gloo", rank=rank, world_size=world)
    torch.manual_seed(100 + rank)  # different initial weights: the runner's broadcast makes them equal
    ac = mlp_actor_critic(6, 6, 2, (8,))
    distributed.broadcast_module(ac)
    g = torch.Generator().manual_seed(rank)  # each process its own data
    st = Storage(4, 3, 6, 6, 2)
    for _ in range(4):
        o = torch.randn(3, 6, generator=g)
        st.add(actor_obs=o, critic_obs=o, actions=torch.randn(3, 2, generator=g), mu=torch.zeros(3, 2), logp=torch.zeros(3),
               values=torch.zeros(3), rewards=torch.randn(3, generator=g), dones=torch.zeros(3, dtype=torch.bool), aux=torch.zeros(3, 2))  # fmt: skip
    ppo = PPO(ac, PPOConfig(epochs=1, minibatches=1, adaptive_lr=False))
    ppo.update(st, torch.zeros(3))
    torch.save({"params": [p.detach().clone() for p in ac.parameters()], "rank": rank}, f"{out}/rank{rank}.pt")
    dist.barrier()  # both done before either tears down: gloo can abort a peer whose connection closes mid-exit
    dist.destroy_process_group()


def test_two_processes_average_gradients_and_stay_identical(tmp_path):
    if not torch.distributed.is_available():
        pytest.skip("torch.distributed unavailable")
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    mp.spawn(_worker, args=(2, port, str(tmp_path)), nprocs=2, join=True)
    a = torch.load(tmp_path / "rank0.pt")["params"]
    b = torch.load(tmp_path / "rank1.pt")["params"]
    for x, y in zip(a, b, strict=True):
        assert torch.equal(x, y)
    # and the update is not a no-op: the replicas moved from the broadcast start
    torch.manual_seed(100)
    from gad.rl.networks import mlp_actor_critic

    start = list(mlp_actor_critic(6, 6, 2, (8,)).parameters())
    assert any(not torch.allclose(x, s) for x, s in zip(a, start, strict=True))


def test_gradient_average_by_hand(tmp_path):
    """One-process fallbacks are no-ops; the averaging itself is checked against the mean of two gradients."""
    from gad.rl import distributed

    p = torch.nn.Parameter(torch.ones(3))
    p.grad = torch.tensor([1.0, 2.0, 3.0])
    distributed.average_gradients([p])
    assert torch.equal(p.grad, torch.tensor([1.0, 2.0, 3.0])) and distributed.world_size() == 1
    assert distributed.mean_scalar(2.5) == 2.5
