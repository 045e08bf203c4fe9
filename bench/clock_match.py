"""How closely a policy steps on its gait clock: the mean stance match at each forward command.

    python bench/clock_match.py CKPT [CKPT ...] [--speeds 0.66,1.6,3.14,-0.62] [--envs 8] [--steps 500]

The stance match is the teacher's ``feet_contact_number`` reading (``StepInfo.stance_match``): per step, +1 when both
feet's contacts agree with the clock's stance schedule, -1 when neither does, 0 for a policy that ignores the clock.
Each policy walks push-free on its own clock (the one its checkpoint records) at each constant command; the first
50 steps are dropped. The default speeds are the four style commands of the second LaFAN1 dataset.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from gad.env import EnvConfig, H1Env
from gad.env.commands import fixed_sampler
from gad.policy import Policy, load_policy


def stance_match(policy: Policy, vx: float, envs: int, steps: int, seed: int = 5) -> float:
    """Mean stance match of ``policy`` walking at ``vx`` m/s, ``envs`` envs for ``steps`` steps (the first 50 dropped)."""
    base = EnvConfig(num_envs=envs, seed=seed)
    cfg = policy.env_config(replace(base, randomization=replace(base.randomization, push_interval_s=0.0)))
    env = H1Env(cfg, fixed_sampler((vx, 0.0, 0.0)), posture=policy.posture)
    match = []
    for t in range(steps):
        res = env.step(policy.act(env.obs))
        if t >= 50:
            match.append(float(res.info.stance_match.mean()))
    return float(np.mean(match))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("checkpoints", nargs="+")
    p.add_argument("--speeds", default="0.66,1.6,3.14,-0.62", help="forward commands, m/s")
    p.add_argument("--envs", type=int, default=8)
    p.add_argument("--steps", type=int, default=500)
    a = p.parse_args()
    speeds = [float(x) for x in a.speeds.split(",")]
    print(f"{'checkpoint':40s} " + " ".join(f"{v:+7.2f}" for v in speeds))
    for path in a.checkpoints:
        policy = load_policy(path)
        print(f"{path[-40:]:40s} " + " ".join(f"{stance_match(policy, v, a.envs, a.steps):+7.2f}" for v in speeds))


if __name__ == "__main__":
    main()
