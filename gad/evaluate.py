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

import argparse
import json
from dataclasses import dataclass

import numpy as np
import torch

from gad.env import EnvConfig, H1Env
from gad.env.config import DISTILL_COMMANDS, CommandRanges
from gad.networks import ActorCritic

TRACK_W = 10.0
ENERGY_W = 5e-6


@dataclass(frozen=True)
class EvalResult:
    lin_track: float
    ang_track: float
    survival: float
    energy: float
    episodes: int

    def row(self, name: str) -> str:
        return f"{name:16s} {self.lin_track:8.3f} {self.ang_track:8.3f} {self.survival:9.1f} {self.energy:9.4f}"


def load_policy(path: str) -> tuple[ActorCritic, str, dict]:
    """(actor-critic, observation kind, meta) of a teacher or student checkpoint."""
    ck = torch.load(path, map_location="cpu", weights_only=False)
    meta = ck.get("meta", {})
    if meta.get("kind") == "student":
        from gad.student import load_student

        ac, meta = load_student(path)
        return ac, "student", meta
    from gad.teacher import load_teacher

    return load_teacher(path), "privileged", meta


def evaluate_policy(
    ac: ActorCritic,
    kind: str,
    episodes: int = 32,
    seed: int = 12345,
    commands: CommandRanges = DISTILL_COMMANDS,
    max_steps: int = 1000,
    record_env: int | None = None,
    fixed_command: tuple[float, float, float] | None = None,
) -> tuple[EvalResult, dict | None]:
    """Run the fixed evaluation; optionally record env ``record_env``'s trajectory for viewing."""
    from gad.student import actor_input

    cfg = EnvConfig(num_envs=episodes, seed=seed, commands=commands, episode_steps=max_steps)
    env = H1Env(cfg)
    if fixed_command is not None:
        env.command_sampler = lambda rng, k: np.tile(np.asarray(fixed_command, dtype=float), (k, 1))
        env.reset_all()
    dt = env.dt
    alive = np.ones(episodes, bool)
    length = np.zeros(episodes)
    lin = np.zeros(episodes)
    ang = np.zeros(episodes)
    energy = np.zeros(episodes)
    sig = cfg.rewards.tracking_sigma
    rec: dict[str, list] = {"qpos": [], "command": [], "contacts": []} if record_env is not None else {}
    torch.set_num_threads(1)
    for _ in range(max_steps):
        obs = env.obs
        x = actor_input(obs) if kind == "student" else obs["privileged"]
        with torch.no_grad():
            a = ac.act_mean(x).numpy()
        res = env.step(a)
        info = res.info
        cmd = info["commands"]
        ev = cmd[:, :2] - info["lin_vel_h"][:, :2]
        ew = cmd[:, 2] - info["ang_vel_w"][:, 2]
        lin += alive * TRACK_W * np.exp(-np.sum(ev * ev, 1) / sig) * dt
        ang += alive * TRACK_W * np.exp(-(ew * ew) / sig) * dt
        p = info["tau"][:, :10] * info["qd"][:, :10]
        energy += alive * ENERGY_W * np.sum(p * p, 1) / (1 + np.linalg.norm(cmd[:, :2], axis=1)) * dt
        length += alive
        if record_env is not None and alive[record_env] and not bool(res.done[record_env]):
            rec["qpos"].append(env.qpos[record_env].copy())
            rec["command"].append(cmd[record_env].copy())
            rec["contacts"].append(env.contact_last[record_env].copy())
        alive &= ~res.done.numpy()
        if not alive.any():
            break
    horizon = max_steps * dt
    result = EvalResult(
        float(np.mean(lin / horizon)),
        float(np.mean(ang / horizon)),
        float(length.mean()),
        float(np.mean(energy / horizon)),
        episodes,
    )
    return result, ({k: np.array(v) for k, v in rec.items()} if rec else None)


HEADER = f"{'Method':16s} {'LinTrack':>8s} {'AngTrack':>8s} {'Survival':>9s} {'Energy':>9s}"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m gad.evaluate", description="Evaluate checkpoints with the paper's metrics.")
    p.add_argument("checkpoints", nargs="+")
    p.add_argument("--episodes", type=int, default=32)
    p.add_argument("--seed", type=int, default=12345)
    p.add_argument("--commands", default="distill", choices=("teacher", "distill", "styleloco"))
    p.add_argument("--json", default=None, help="write results here")
    a = p.parse_args(argv)
    from gad.env.config import STYLELOCO_COMMANDS, TEACHER_COMMANDS

    rng = {"teacher": TEACHER_COMMANDS, "distill": DISTILL_COMMANDS, "styleloco": STYLELOCO_COMMANDS}[a.commands]
    print(HEADER)
    out = {}
    for c in a.checkpoints:
        ac, kind, meta = load_policy(c)
        r, _ = evaluate_policy(ac, kind, a.episodes, a.seed, rng)
        name = meta.get("method", "teacher") if kind == "student" else "Teacher"
        print(r.row(name), flush=True)
        out[c] = {"name": name, **r.__dict__}
    if a.json:
        from pathlib import Path

        Path(a.json).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
