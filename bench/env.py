"""Env throughput with a random policy vs the raw backend step of the same models, same run.

python bench/env.py [--envs 256] [--steps 400] [--threads 2] [--backend cpu|mjx] [--fk] [--teacher CKPT] [--parts] [--numpy]

``--fk`` takes the foot kinematics from FK of the state (the path a backend without foot sensors uses)
instead of the rollout's sensors. ``--teacher`` acts with a trained teacher's mean action instead of a
random policy (the training case: episodes end rarely, so resets cost little); its inference is not timed,
and the raw loop replays the same actions. ``--parts`` also prints the time per step of each part of the
env's step (inclusive: a part's time contains the parts it calls, e.g. the resets their sensor pass).
``--numpy`` runs the env's per-step code (rewards, observations, kinematics, gait) in numpy instead of the
compiled loops of :mod:`gad.env.compiled` (the path taken where numba is not installed).
"""

from __future__ import annotations

import argparse
import functools
import time
from collections.abc import Callable

import numpy as np

PARTS = ("_simulate", "_kinematics", "_gait", "_step_data", "_observe", "amp_features", "_reset_ids", "_sensors_at")
"""H1Env methods timed by ``--parts`` (with the backend's rollout and the reward terms)."""


def _timed(totals: dict[str, float], name: str, f: Callable) -> Callable:
    @functools.wraps(f)
    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return f(*args, **kwargs)
        finally:
            totals[name] = totals.get(name, 0.0) + time.perf_counter() - t0

    return wrapper


def time_parts(env, totals: dict[str, float]) -> None:
    """Wrap ``env``'s step parts so that each call adds its wall time to ``totals`` (seconds by name)."""
    for name in PARTS:
        setattr(env, name, _timed(totals, name, getattr(env, name)))
    env.backend.rollout = _timed(totals, "rollout (physics)", env.backend.rollout)
    env._rewards_of = _timed(totals, "compute_rewards", env._rewards_of)


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--envs", type=int, default=256)
    p.add_argument("--steps", type=int, default=400)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--backend", default="cpu", choices=("cpu", "mjx"))
    p.add_argument("--fk", action="store_true", help="foot kinematics by FK of the state, not the sensors")
    p.add_argument("--teacher", default=None, help="act with this teacher checkpoint instead of a random policy")
    p.add_argument("--parts", action="store_true", help="also time each part of the env's step")
    p.add_argument("--numpy", action="store_true", help="the env's per-step code in numpy, not compiled")
    a = p.parse_args()
    import torch

    from gad.env import EnvConfig, H1Env
    from gad.env.compiled import compiled_path
    from gad.policy import load_teacher

    torch.set_num_threads(1)
    t0 = time.perf_counter()
    env = H1Env(EnvConfig(num_envs=a.envs, nthread=a.threads, backend=a.backend, compiled=not a.numpy))
    if a.fk:
        env.kinematics_from_sensors = False
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (a.steps, a.envs, 19)).astype(np.float32)
    teacher = load_teacher(a.teacher) if a.teacher else None
    obs = env.reset_all()

    def act(k: int) -> torch.Tensor:  # the next action; a teacher's is written into acts for the raw loop
        if teacher is not None:
            with torch.no_grad():
                acts[k] = teacher.act_mean(obs.privileged).numpy()
        return torch.as_tensor(acts[k])

    for k in range(10):  # warm up (MJX: compile)
        obs = env.step(act(k)).obs
    t_setup = time.perf_counter() - t0
    raw_rollout = env.backend.rollout  # unwrapped: the raw loop's rollouts are not a part of the env's step
    parts: dict[str, float] = {}
    if a.parts:
        time_parts(env, parts)
    # the env and the raw loop (the same backend object and controls; no observations, rewards or resets)
    # alternate in rounds of 20 steps, so that both see the same machine load
    start = env.state.copy()
    state = start.copy()
    ctrl = np.zeros((a.envs, env.cfg.decimation, env.nu))
    t_env = t_raw = 0.0
    n_resets = 0
    for r0 in range(0, a.steps, 20):
        ks = range(r0, min(r0 + 20, a.steps))
        resets = 0
        for k in ks:
            a_k = act(k)  # outside the timing
            t0 = time.perf_counter()
            res = env.step(a_k)
            t_env += time.perf_counter() - t0
            obs, resets = res.obs, resets + int(res.done.sum())
        n_resets += resets
        state = start.copy()  # a random policy falls within ~60 steps; keep the raw loop standing (and in contact)
        t0 = time.perf_counter()
        for k in ks:
            ctrl[:, :, :19] = (env.q_default + 0.25 * acts[k])[:, None, :]
            state, _ = raw_rollout(state, ctrl)
        t_raw += time.perf_counter() - t0
    n = a.envs * a.steps
    print(
        f"{a.envs} envs x {a.steps} policy steps ({env.cfg.decimation} physics steps each), backend {a.backend}, "
        f"{a.threads} threads, foot kinematics from {'FK' if not env.kinematics_from_sensors else 'the sensors'}, "
        f"{'teacher ' + a.teacher if teacher is not None else 'random policy'}, "
        f"per-step code {'compiled' if compiled_path(env.cfg.compiled) else 'numpy'}"
    )
    print(f"  setup and warm-up (MJX compiles here): {t_setup:.1f} s")
    print(f"  env (obs, rewards, resets, torch I/O): {n / t_env:9.0f} policy steps/s")
    print(f"  raw backend step                    : {n / t_raw:9.0f} policy steps/s")
    print(f"  env / raw: {t_raw / t_env:.2f}  (env overhead {(t_env - t_raw) / t_env * 100:.1f}% of env time)")
    print(f"  episodes ended per policy step: {n_resets / a.steps:.2f}")
    if a.parts:
        print(f"  per step, ms (inclusive), env step {t_env / a.steps * 1e3:.3f}:")
        for name, total in sorted(parts.items(), key=lambda kv: -kv[1]):
            print(f"    {name:20s} {total / a.steps * 1e3:7.3f}")


if __name__ == "__main__":
    main()
