"""Env throughput with a random policy vs the raw backend step of the same models, same run.

python bench/env.py [--envs 256] [--steps 200] [--threads 2] [--backend cpu|mjx] [--fk]

``--fk`` takes the foot kinematics from FK of the state (the path a backend without foot sensors uses)
instead of the rollout's sensors.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--envs", type=int, default=256)
    p.add_argument("--steps", type=int, default=400)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--backend", default="cpu", choices=("cpu", "mjx"))
    p.add_argument("--fk", action="store_true", help="foot kinematics by FK of the state, not the sensors")
    a = p.parse_args()
    import torch

    from gad.env import EnvConfig, H1Env

    torch.set_num_threads(1)
    t0 = time.perf_counter()
    env = H1Env(EnvConfig(num_envs=a.envs, nthread=a.threads, backend=a.backend))
    if a.fk:
        env.kinematics_from_sensors = False
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (a.steps, a.envs, 19)).astype(np.float32)
    for k in range(10):  # warm up (MJX: compile)
        env.step(torch.as_tensor(acts[k]))
    t_setup = time.perf_counter() - t0
    # the env and the raw loop (the same backend object and controls; no observations, rewards or resets)
    # alternate in rounds of 20 steps, so that both see the same machine load
    start = env.state.copy()
    state = start.copy()
    ctrl = np.zeros((a.envs, env.cfg.decimation, env.nu))
    t_env = t_raw = 0.0
    for r0 in range(0, a.steps, 20):
        ks = range(r0, min(r0 + 20, a.steps))
        t0 = time.perf_counter()
        for k in ks:
            env.step(torch.as_tensor(acts[k]))
        t_env += time.perf_counter() - t0
        state = start.copy()  # a random policy falls within ~60 steps; keep the raw loop standing (and in contact)
        t0 = time.perf_counter()
        for k in ks:
            ctrl[:, :, :19] = (env.q_default + 0.25 * acts[k])[:, None, :]
            state, _ = env.backend.rollout(state, ctrl)
        t_raw += time.perf_counter() - t0
    n = a.envs * a.steps
    print(
        f"{a.envs} envs x {a.steps} policy steps ({env.cfg.decimation} physics steps each), backend {a.backend}, "
        f"{a.threads} threads, foot kinematics from {'FK' if not env.kinematics_from_sensors else 'the sensors'}"
    )
    print(f"  setup and warm-up (MJX compiles here): {t_setup:.1f} s")
    print(f"  env (obs, rewards, resets, torch I/O): {n / t_env:9.0f} policy steps/s")
    print(f"  raw backend step                    : {n / t_raw:9.0f} policy steps/s")
    print(f"  env / raw: {t_raw / t_env:.2f}  (env overhead {(t_env - t_raw) / t_env * 100:.1f}% of env time)")


if __name__ == "__main__":
    main()
