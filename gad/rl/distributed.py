"""Data-parallel training with ``torch.distributed`` (launched by ``torchrun``), as rsl_rl does.

Every process runs its own envs (its own seed) and learner replica; after each backward pass the
gradients are averaged over the processes (one flat all-reduce), the KL that drives the learning rate
and the observation-normaliser statistics are averaged too, so all replicas stay identical. Process 0
writes logs and checkpoints. Without ``torchrun`` (``WORLD_SIZE`` unset) every function is a no-op.
"""

from __future__ import annotations

import os

import torch
import torch.distributed as dist


def enabled() -> bool:
    return dist.is_available() and dist.is_initialized() and dist.get_world_size() > 1


def rank() -> int:
    return dist.get_rank() if enabled() else 0


def world_size() -> int:
    return dist.get_world_size() if enabled() else 1


def init_from_env(device: str = "cpu") -> str:
    """Join the process group ``torchrun`` describes (gloo on CPU, nccl on CUDA); returns this process's device."""
    if int(os.environ.get("WORLD_SIZE", "1")) <= 1 or dist.is_initialized():
        return device
    backend = "nccl" if device.startswith("cuda") else "gloo"
    dist.init_process_group(backend)
    if device.startswith("cuda"):
        local = int(os.environ.get("LOCAL_RANK", "0"))
        torch.cuda.set_device(local)
        return f"cuda:{local}"
    return device


def average_gradients(params: list[torch.nn.Parameter]) -> None:
    """Replace every ``p.grad`` by its mean over the processes (one flat all-reduce)."""
    if not enabled():
        return
    grads = [p.grad if p.grad is not None else torch.zeros_like(p) for p in params]
    flat = torch.cat([g.reshape(-1) for g in grads])
    dist.all_reduce(flat, op=dist.ReduceOp.SUM)
    flat /= world_size()
    i = 0
    for p, g in zip(params, grads, strict=True):
        n = g.numel()
        if p.grad is None:
            p.grad = flat[i : i + n].view_as(p).clone()
        else:
            p.grad.copy_(flat[i : i + n].view_as(p))
        i += n


def mean_scalar(x: float) -> float:
    """The mean of a Python number over the processes."""
    if not enabled():
        return x
    t = torch.tensor([float(x)], dtype=torch.float64)
    dist.all_reduce(t, op=dist.ReduceOp.SUM)
    return float(t.item()) / world_size()


def broadcast_module(module: torch.nn.Module) -> None:
    """Copy process 0's parameters and buffers into every replica (start from the same weights)."""
    if not enabled():
        return
    for t in list(module.parameters()) + list(module.buffers()):
        dist.broadcast(t.data, src=0)


def gather_rows(x: torch.Tensor) -> torch.Tensor:
    """All processes' rows of ``x`` (same shape on every process), concatenated in rank order."""
    if not enabled():
        return x
    out = [torch.empty_like(x) for _ in range(world_size())]
    dist.all_gather(out, x.contiguous())
    return torch.cat(out)
