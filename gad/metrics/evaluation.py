"""The paper's evaluation metrics over a fixed seed set of commands.

For E environments, each runs one episode (up to 1000 steps) with the policy's
mean action, commands drawn from the given ranges with a fixed seed (resampled
every 5 s as in training). Metrics follow legged_gym's episode logging, which
is what the paper's tables report:

- linear / angular velocity tracking reward: episode sum of w * exp(-|e|^2/sigma) * dt,
  divided by the maximum episode length in seconds (w = 10, the teacher weights);
- average survival time: episode length in steps (1000 = never fell);
- energy consumption: episode sum of |w_energy| * energy_square * dt over the same 20 s
  (w_energy = 5e-6, the paper's Energy Square term).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from gad.env import EnvConfig, H1Env
from gad.env.commands import LOCO_COMMANDS, CommandRanges, final_ranges_sampler, fixed_sampler
from gad.env.config import EVAL_TRACKING_SIGMA, RewardConfig
from gad.env.rewards import leg_energy, track_exp, velocity_errors
from gad.policy import Policy
from motionkit.progress import Progress

_W = RewardConfig().stage1
TRACK_W = _W["tracking_lin_vel"]
"""Weight of the tracking terms in the paper's tables (10, Table teacher_reward)."""
ENERGY_W = abs(_W["energy_square"])
"""|weight| of Energy Square (5e-6, Table teacher_reward)."""


NAME_WIDTH = 22
"""Characters of the name column of :data:`HEADER` and :meth:`EvalResult.row` (a method and a checkpoint's stem)."""


@dataclass(frozen=True)
class EvalResult:
    lin_track: float
    ang_track: float
    survival: float
    energy: float
    episodes: int

    def row(self, name: str) -> str:
        return f"{name:{NAME_WIDTH}s} {self.lin_track:8.3f} {self.ang_track:8.3f} {self.survival:9.1f} {self.energy:9.4f}"


def evaluate_policy(
    policy: Policy,
    episodes: int = 32,
    seed: int = 12345,
    commands: CommandRanges = LOCO_COMMANDS,
    max_steps: int = 1000,
    record_env: int | None = None,
    fixed_command: tuple[float, float, float] | None = None,
) -> tuple[EvalResult, dict | None]:
    """Run the fixed evaluation (no training aids, full episodes from step 0); optionally record env
    ``record_env``'s trajectory for viewing."""
    cfg = policy.env_config(
        EnvConfig(num_envs=episodes, seed=seed, commands=commands, episode_steps=max_steps, random_start_step=False)
    )
    source = fixed_sampler(fixed_command) if fixed_command is not None else final_ranges_sampler(commands, cfg.standing_fraction)
    env = H1Env(cfg, source, posture=policy.posture)
    dt = env.dt
    alive = np.ones(episodes, bool)
    length = np.zeros(episodes)
    lin = np.zeros(episodes)
    ang = np.zeros(episodes)
    energy = np.zeros(episodes)
    rec: dict[str, list] = {"qpos": [], "command": [], "contacts": []} if record_env is not None else {}
    torch.set_num_threads(1)
    progress = Progress(max_steps, f"evaluating {policy.name}")
    for _ in range(max_steps):
        progress.advance()
        res = env.step(policy.act(env.obs))
        info = res.info
        ev2, ew2 = velocity_errors(info.command, info.lin_vel_h, info.ang_vel_w)
        lin += alive * TRACK_W * track_exp(ev2, EVAL_TRACKING_SIGMA) * dt
        ang += alive * TRACK_W * track_exp(ew2, EVAL_TRACKING_SIGMA) * dt
        energy += alive * ENERGY_W * leg_energy(info.tau, info.qd, info.command) * dt
        length += alive
        if record_env is not None and alive[record_env] and not bool(res.done[record_env]):
            rec["qpos"].append(env.qpos[record_env].copy())
            rec["command"].append(info.command[record_env].copy())
            rec["contacts"].append(env.contact_last[record_env].copy())
        alive &= ~res.done.numpy()
        if not alive.any():
            break
    progress.close()
    horizon = max_steps * dt
    result = EvalResult(
        float(np.mean(lin / horizon)),
        float(np.mean(ang / horizon)),
        float(length.mean()),
        float(np.mean(energy / horizon)),
        episodes,
    )
    return result, ({k: np.array(v) for k, v in rec.items()} if rec else None)


HEADER = f"{'Method':{NAME_WIDTH}s} {'LinTrack':>8s} {'AngTrack':>8s} {'Survival':>9s} {'Energy':>9s}"
