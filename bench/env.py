"""Env throughput with a random policy vs the raw backend step of the same models, same run.

python bench/env.py [--envs 256] [--steps 200] [--threads 2] [--backend cpu|mjx]
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--envs", type=int, default=256)
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--backend", default="cpu", choices=("cpu", "mjx"))
    a = p.parse_args()
    import torch

    from gad.env import EnvConfig, H1Env

    torch.set_num_threads(1)
    t0 = time.perf_counter()
    env = H1Env(EnvConfig(num_envs=a.envs, nthread=a.threads, backend=a.backend))
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (a.steps, a.envs, 19)).astype(np.float32)
    for k in range(10):  # warm up (MJX: compile)
        env.step(torch.as_tensor(acts[k]))
    t_setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    for k in range(a.steps):
        env.step(torch.as_tensor(acts[k]))
    t_env = time.perf_counter() - t0
    # raw loop: the same backend object, the same controls; no observations, rewards or resets
    env.reset_all()
    start = env.state.copy()
    state = start.copy()
    ctrl = np.zeros((a.envs, env.cfg.decimation, env.nu))
    t0 = time.perf_counter()
    for k in range(a.steps):
        if k % 60 == 0:  # a random policy falls within ~60 steps; keep the raw loop standing (and in contact) too
            state = start.copy()
        ctrl[:, :, :19] = (env.q_default + 0.25 * acts[k])[:, None, :]
        state, _ = env.backend.rollout(state, ctrl)
    t_raw = time.perf_counter() - t0
    n = a.envs * a.steps
    print(
        f"{a.envs} envs x {a.steps} policy steps ({env.cfg.decimation} physics steps each), backend {a.backend}, {a.threads} threads"
    )
    print(f"  setup and warm-up (MJX compiles here): {t_setup:.1f} s")
    print(f"  env (obs, rewards, resets, torch I/O): {n / t_env:9.0f} policy steps/s")
    print(f"  raw backend step                    : {n / t_raw:9.0f} policy steps/s")
    print(f"  env overhead: {(t_env - t_raw) / t_env * 100:.1f}% of env time")


if __name__ == "__main__":
    main()
