"""The on-policy loop shared by the teacher and every student method.

``OnPolicyRunner`` collects ``steps_per_env`` steps from all envs, lets a
``Method`` shape rewards and add auxiliary losses, runs PPO, logs CSV rows and
writes resumable checkpoints (model, optimiser, normalisers, RNG states).
"""

from __future__ import annotations

import csv
import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from gad.env.h1_env import H1Env, StepResult
from gad.networks import ActorCritic
from gad.ppo import PPO, PPOConfig, Storage


@dataclass(frozen=True)
class RunConfig:
    """Length, logging and checkpointing of a run."""

    iterations: int = 1000
    """PPO iterations (each collects steps_per_env x num_envs steps)."""
    steps_per_env: int = 24
    """Rollout length per iteration."""
    save_every: int = 50
    """Checkpoint period (iterations); the last one is always saved."""
    log_dir: str = "runs/teacher"
    """Where checkpoints and the CSV log go."""
    seed: int = 0
    """Torch seed."""
    device: str = "cpu"
    """Learner device (the simulator always runs on CPU threads)."""
    stage2_iter: int = 400
    """Iteration at which the curriculum switches to the mobility stage (-1: never)."""
    stage2_ramp: int = 300
    """Iterations over which the stage-2 weights ramp linearly from 0 to their value (0: switch at once)."""
    time_limit_s: float = 0.0
    """Stop after this many seconds of wall time (0 = no limit), saving a checkpoint."""
    torch_threads: int = 2
    """Torch threads during the update (1 during collection)."""


class Method:
    """Hooks a training method plugs into the runner; the default is plain PPO on env rewards."""

    def actor_obs(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        return obs["privileged"]

    def critic_obs(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        return obs["privileged"]

    def reward(self, res: StepResult, obs_before: dict[str, torch.Tensor]) -> tuple[torch.Tensor, dict[str, float]]:
        return res.reward, {}

    def aux_target(self, obs: dict[str, torch.Tensor]) -> torch.Tensor | None:
        return None

    def extra_loss(self):
        return None

    def after_update(self, it: int) -> dict[str, float]:
        return {}

    def state_dict(self) -> dict:
        return {}

    def load_state_dict(self, d: dict) -> None:
        pass


class OnPolicyRunner:
    def __init__(
        self, env: H1Env, ac: ActorCritic, method: Method, run: RunConfig, ppo: PPOConfig | None = None, meta: dict | None = None
    ) -> None:
        ppo = ppo or PPOConfig()
        self.env, self.ac, self.method, self.run, self.ppo_cfg = env, ac, method, run, ppo
        self.ppo = PPO(ac, ppo)
        self.it = 0
        self.meta = meta or {}
        self.dir = Path(run.log_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        torch.manual_seed(run.seed)
        self.device = torch.device(run.device)
        self.ac.to(self.device)

    # -------------------------------------------------------------- checkpoints
    def save(self, name: str = "last.pt") -> Path:
        path = self.dir / name
        tmp = path.with_suffix(".tmp")
        torch.save(
            {
                "model": self.ac.state_dict(),
                "optimizer": self.ppo.opt.state_dict(),
                "lr": self.ppo.lr,
                "iteration": self.it,
                "method": self.method.state_dict(),
                "torch_rng": torch.get_rng_state(),
                "env_rng": self.env.rng.bit_generator.state,
                "meta": self.meta,
            },
            tmp,
        )
        tmp.replace(path)
        return path

    def load(self, path: str | Path) -> None:
        ck = torch.load(path, map_location="cpu", weights_only=False)
        self.ac.load_state_dict(ck["model"])
        self.ppo.opt.load_state_dict(ck["optimizer"])
        self.ppo.lr = ck["lr"]
        self.it = int(ck["iteration"])
        self.method.load_state_dict(ck.get("method", {}))
        torch.set_rng_state(ck["torch_rng"])
        self.env.rng.bit_generator.state = ck["env_rng"]

    # -------------------------------------------------------------- loop
    def collect(self) -> tuple[Storage, torch.Tensor, dict]:
        env, ac, m = self.env, self.ac, self.method
        t_len, n = self.run.steps_per_env, env.n
        dev = self.device
        to = lambda o: {k: v.to(dev) for k, v in o.items()}
        obs = to(env.obs)
        a0, c0 = m.actor_obs(obs), m.critic_obs(obs)
        st = Storage(t_len, n, a0.shape[1], c0.shape[1], 19, device=dev)
        err_v = err_w = 0.0
        ep: dict[str, list[float]] = {}
        shaping: dict[str, float] = {}
        torch.set_num_threads(1)
        for _ in range(t_len):
            a_obs, c_obs = m.actor_obs(obs), m.critic_obs(obs)
            with torch.no_grad():
                dist = ac.distribution(a_obs)
                act = dist.sample()
                logp = dist.log_prob(act).sum(-1)
                v = ac.value(c_obs)
                aux = m.aux_target(obs)
            res = env.step(act.cpu().numpy())
            cmd = res.info["commands"]
            err_v += float(np.linalg.norm(cmd[:, :2] - res.info["lin_vel_h"][:, :2], axis=1).mean()) / t_len
            err_w += float(np.abs(cmd[:, 2] - res.info["ang_vel_w"][:, 2]).mean()) / t_len
            res.reward, res.done, res.timeout = res.reward.to(dev), res.done.to(dev), res.timeout.to(dev)
            res.amp_s, res.amp_s_next = res.amp_s.to(dev), res.amp_s_next.to(dev)
            r, sh = m.reward(res, obs)
            for k, val in sh.items():
                shaping[k] = shaping.get(k, 0.0) + val / t_len
            r = r + self.ppo_cfg.gamma * v * res.timeout.float()
            st.add(
                actor_obs=a_obs,
                critic_obs=c_obs,
                actions=act,
                mu=dist.mean,
                logp=logp,
                values=v,
                rewards=r,
                dones=res.done,
                aux=aux if aux is not None else torch.zeros_like(act),
            )
            if "episode" in res.info:
                for k, val in res.info["episode"].items():
                    ep.setdefault(k, []).extend(np.asarray(val).tolist())
            obs = to(res.obs)
        with torch.no_grad():
            last_v = ac.value(m.critic_obs(obs))
        return st, last_v, {"episodes": ep, "shaping": shaping, "lin_vel_err": err_v, "ang_vel_err": err_w}

    def learn(self) -> None:
        log_path = self.dir / "log.csv"
        writer = None
        f = open(log_path, "a", newline="")
        t_start = time.perf_counter()
        (self.dir / "config.json").write_text(
            json.dumps({"run": asdict(self.run), "ppo": asdict(self.ppo_cfg), **self.meta}, indent=1, default=str)
        )
        try:
            while self.it < self.run.iterations:
                if self.run.stage2_iter >= 0 and self.it >= self.run.stage2_iter:
                    if self.env.stage < 2:
                        self.save("stage1_last.pt")  # the stability-stage policy, kept if mobility training goes wrong
                    self.env.stage = 2
                    ramp = max(1, self.run.stage2_ramp)
                    self.env.stage2_scale = min(1.0, (self.it - self.run.stage2_iter + 1) / ramp)
                t0 = time.perf_counter()
                st, last_v, info = self.collect()
                t1 = time.perf_counter()
                torch.set_num_threads(self.run.torch_threads)
                logs = self.ppo.update(st, last_v, self.method.extra_loss())
                with torch.no_grad():  # after the update, so stored and recomputed means share one normaliser
                    self.ac.actor_norm.update(st.actor_obs)
                    self.ac.critic_norm.update(st.critic_obs)
                logs.update(self.method.after_update(self.it))
                t2 = time.perf_counter()
                self.it += 1
                steps = st.rewards.numel()
                row = {
                    "iteration": self.it,
                    "steps": self.it * steps,
                    "stage": self.env.stage,
                    "collect_s": round(t1 - t0, 3),
                    "update_s": round(t2 - t1, 3),
                    "steps_per_s": round(steps / (t2 - t0), 1),
                    "mean_reward": float(st.rewards.mean()),
                    "lin_vel_err": round(info["lin_vel_err"], 4),
                    "ang_vel_err": round(info["ang_vel_err"], 4),
                    **{k: round(v, 5) for k, v in logs.items()},
                    **{f"shape_{k}": round(v, 5) for k, v in info["shaping"].items()},
                }
                eps = info["episodes"]
                if eps:
                    row["episodes"] = len(eps["length"])
                    for k, vals in eps.items():
                        row[f"ep_{k}"] = round(float(np.mean(vals)), 4)
                if writer is None:
                    writer = csv.DictWriter(
                        f,
                        fieldnames=sorted(
                            set(row) | {f"ep_rew_{k}" for k in _all_terms()} | {"episodes", "ep_length", "ep_return"}
                        ),
                        extrasaction="ignore",
                    )
                    if f.tell() == 0:
                        writer.writeheader()
                writer.writerow(row)
                f.flush()
                if self.it % 10 == 0 or self.it == 1:
                    print(
                        f"it {self.it:5d}  steps/s {row['steps_per_s']:7.0f}  reward {row['mean_reward']:+.4f}  "
                        f"ep_len {row.get('ep_length', float('nan')):6.1f}  lin {row.get('ep_rew_tracking_lin_vel', float('nan')):.3f}  "
                        f"ang {row.get('ep_rew_tracking_ang_vel', float('nan')):.3f}  lr {self.ppo.lr:.1e}",
                        flush=True,
                    )
                if self.it % self.run.save_every == 0:
                    self.save()
                if self.run.time_limit_s and time.perf_counter() - t_start > self.run.time_limit_s:
                    print(f"time limit reached at iteration {self.it}", flush=True)
                    break
        finally:
            f.close()
            self.save()


def _all_terms() -> list[str]:
    from gad.env.rewards import TERMS

    return list(TERMS)
