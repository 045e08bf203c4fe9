"""Env throughput with a random policy vs a raw MuJoCo rollout loop of the same model, same run.

python bench/env.py [--envs 256] [--steps 200]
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
    a = p.parse_args()
    import mujoco
    import torch
    from mujoco import rollout

    from gad.env import EnvConfig, H1Env

    torch.set_num_threads(1)
    env = H1Env(EnvConfig(num_envs=a.envs, nthread=a.threads))
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (a.steps, a.envs, 19)).astype(np.float32)
    for k in range(10):
        env.step(torch.as_tensor(acts[k]))
    t0 = time.perf_counter()
    for k in range(a.steps):
        env.step(torch.as_tensor(acts[k]))
    t_env = time.perf_counter() - t0
    # raw loop: same models, same batched rollout of `decimation` physics steps, no observations/rewards/resets
    pool = rollout.Rollout(nthread=a.threads)
    env.reset_all()
    start = env.state.copy()
    state = start.copy()
    out_s = np.zeros((a.envs, env.cfg.decimation, env.nstate))
    out_d = np.zeros((a.envs, env.cfg.decimation, env.m0.nsensordata))
    datas = [mujoco.MjData(env.m0) for _ in range(a.threads)]
    ctrl = np.repeat(np.asarray(env.q_default)[None, None, :], a.envs, 0).repeat(env.cfg.decimation, 1)
    t0 = time.perf_counter()
    for k in range(a.steps):
        if k % 60 == 0:  # a random policy falls within ~60 steps; keep the raw loop standing (and in contact) too
            state = start.copy()
        ctrl[:] = (env.q_default + 0.25 * acts[k])[:, None, :]
        pool.rollout(env.models, datas, state, ctrl, nstep=env.cfg.decimation, state=out_s, sensordata=out_d, skip_checks=True)
        state = out_s[:, -1].copy()
    t_raw = time.perf_counter() - t0
    n = a.envs * a.steps
    print(f"{a.envs} envs x {a.steps} policy steps ({env.cfg.decimation} physics steps each), {a.threads} threads")
    print(f"  env (obs, rewards, resets, torch I/O): {n / t_env:9.0f} policy steps/s")
    print(f"  raw MuJoCo rollout loop             : {n / t_raw:9.0f} policy steps/s")
    print(f"  env overhead: {(t_env - t_raw) / t_env * 100:.1f}% of env time")


if __name__ == "__main__":
    main()
