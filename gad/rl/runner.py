"""The on-policy loop shared by the teacher and every student method.

``OnPolicyRunner`` collects ``steps_per_env`` steps from all envs, lets a
``Method`` shape rewards and add auxiliary losses, runs PPO, moves the curricula
(:class:`gad.rl.curricula.Curricula`: command ranges, reward stage, balance aid) on what it measured, logs a row per iteration
(:class:`gad.rl.logger.RunLogger`) and writes resumable checkpoints (model, optimisers,
normalisers, curricula, RNG states; tensors and plain values only, loadable with
``weights_only=True``). SIGINT/SIGTERM end the run with a checkpoint; a non-finite loss
or parameter ends it without one (the last good checkpoint stays).
"""

from __future__ import annotations

import json
import signal
import time
from collections.abc import Callable
from dataclasses import asdict, is_dataclass
from pathlib import Path

import numpy as np
import torch

from gad.checkpoint import load_checkpoint
from gad.env.commands import CurriculumSampler
from gad.env.h1_env import H1Env, StepResult, Transition
from gad.errors import TrainingError
from gad.rl import distributed
from gad.rl.curricula import Curricula
from gad.rl.logger import RUN_COLUMNS, RunLogger, print_row
from gad.rl.method import Method
from gad.rl.networks import ActorCritic
from gad.rl.overlap import learn_overlapped
from gad.rl.ppo import PPO, PPOConfig, Storage
from gad.rl.run_config import IterationStats, RunConfig
from motionkit.robot.h1 import NUM_JOINTS


def _tally(stats: IterationStats, res: StepResult, t_len: int) -> None:
    """Add one step of a ``t_len``-step collection to ``stats`` (means over the steps, the episodes it ended)."""
    inf = res.info
    stats.lin_vel_err += float(np.linalg.norm(inf.command[:, :2] - inf.lin_vel_h[:, :2], axis=1).mean()) / t_len
    stats.ang_vel_err += float(np.abs(inf.command[:, 2] - inf.ang_vel_w[:, 2]).mean()) / t_len
    stats.falls += int((res.done & ~res.timeout).sum())
    stats.negative_fraction += inf.reward.negative_fraction / t_len
    stats.saturated_fraction += inf.reward.saturated_fraction / t_len
    if inf.episodes is not None:
        e = inf.episodes
        stats.episodes.setdefault("length", []).extend(e.length.tolist())
        stats.episodes.setdefault("return", []).extend(e.ret.tolist())
        for k, val in e.terms.items():
            stats.episodes.setdefault(f"rew_{k}", []).extend(val.tolist())


class OnPolicyRunner:
    def __init__(
        self,
        env: H1Env,
        ac: ActorCritic,
        method: Method,
        run: RunConfig,
        ppo: PPOConfig | None = None,
        meta: dict | None = None,
        curricula: Curricula | None = None,
        config: object | None = None,
    ) -> None:
        """``curricula`` (default: :class:`gad.rl.curricula.Curricula` of ``run``) moves the env after each iteration;
        ``config`` (a dataclass: the run's whole resolved config) is written to ``config.json`` beside the meta."""
        self.curricula = curricula or Curricula(run)
        ppo = ppo or PPOConfig()
        self.env, self.ac, self.method, self.run, self.ppo_cfg = env, ac, method, run, ppo
        self.ppo = PPO(ac, ppo)
        self.it = 0
        self.meta = meta or {}
        self.config = asdict(config) if config is not None and is_dataclass(config) and not isinstance(config, type) else {}
        self.dir = Path(run.log_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        torch.manual_seed(run.seed)
        self.device = torch.device(run.device)
        self.ac.to(self.device)
        distributed.broadcast_module(self.ac)  # data-parallel replicas start from process 0's weights
        self._stop_signal: int | None = None
        self.before_save: Callable[[], object] | None = None
        """Called by :meth:`save` first (an overlapped run's collector process hands back the method's state)."""
        if run.overlap and (not method.concurrent_collection or distributed.world_size() > 1):
            why = (
                "one process"
                if method.concurrent_collection
                else f"a method whose rewards read only the env ({type(method).__name__} trains what its rewards read)"
            )
            raise TrainingError(f"run.overlap needs {why}")

    # -------------------------------------------------------------- checkpoints
    def save(self, name: str = "last.pt") -> Path:
        path = self.dir / name
        if distributed.rank() != 0:
            return path  # replicas are identical: process 0 writes
        if self.before_save is not None:
            self.before_save()
        tmp = path.with_name(path.name + ".tmp")
        cmd = self.env.command_source
        torch.save(
            {
                "model": self.ac.state_dict(),
                "optimizer": self.ppo.state_dict(),
                "iteration": self.it,
                **self.curricula.state_dict(),
                "commands": cmd.state_dict() if isinstance(cmd, CurriculumSampler) else {},
                "assist": self.env.assist_scale,
                "method": self.method.state_dict(),
                "torch_rng": torch.get_rng_state(),
                "env_rng": json.dumps(self.env.rng.bit_generator.state),
                "meta": {**self.meta, "gait_clock": self.env.clock.record()},  # the clock it acts on now
            },
            tmp,
        )
        tmp.replace(path)
        return path

    def load(self, path: str | Path) -> None:

        ck = load_checkpoint(path)
        self.ac.load_state_dict(ck["model"])
        self.ppo.load_state_dict(ck["optimizer"])
        self.it = int(ck["iteration"])
        self.curricula.load_state_dict(ck)
        if isinstance(self.env.command_source, CurriculumSampler) and ck.get("commands"):
            self.env.command_source.load_state_dict(ck["commands"])
        self.env.set_assist(float(ck.get("assist", 0.0)))
        self.method.load_state_dict(ck.get("method", {}))
        torch.set_rng_state(ck["torch_rng"])
        self.env.rng.bit_generator.state = json.loads(ck["env_rng"])

    # -------------------------------------------------------------- loop
    def new_storage(self) -> Storage:
        """An empty :class:`Storage` of one collection of this run."""
        obs = self.env.obs.to(self.device)
        dims = (self.method.actor_obs(obs).shape[1], self.method.critic_obs(obs).shape[1])
        return Storage(self.run.steps_per_env, self.env.n, *dims, NUM_JOINTS, device=self.device, heads=self.ac.value_heads)

    def collect(
        self,
        ac: ActorCritic | None = None,
        deferred: list[Transition] | None = None,
        gen: torch.Generator | None = None,
        storage: Storage | None = None,
    ) -> tuple[Storage, torch.Tensor, IterationStats]:
        """One iteration of ``steps_per_env`` steps of every env, acting with ``ac`` (default: the trained network).
        With ``deferred`` (a list to fill) the rewards are the method's ``collection_reward`` and each step's AMP
        transition is appended for its ``learner_reward``; actions are drawn from ``gen`` if given (else torch's
        global generator); the steps are written into ``storage`` if given (else a :meth:`new_storage`)."""
        env, m = self.env, self.method
        ac = ac if ac is not None else self.ac
        t_len = self.run.steps_per_env
        obs = env.obs.to(self.device)
        st = storage if storage is not None else self.new_storage()
        st.t = 0
        stats = IterationStats()
        for _ in range(t_len):
            a_obs, c_obs = m.actor_obs(obs), m.critic_obs(obs)
            with torch.no_grad():
                dist = ac.distribution(a_obs)
                act = dist.sample() if gen is None else dist.mean + dist.stddev * torch.randn(dist.mean.shape, generator=gen)
                logp = dist.log_prob(act).sum(-1)
                v = ac.value(c_obs)
                aux = m.aux_target(obs)
            res = env.step(act.cpu().numpy())
            _tally(stats, res, t_len)
            if deferred is None:
                r, sh = m.reward(res)
            else:
                r, sh = m.collection_reward(res)
                deferred.append(Transition(res.amp_s, res.amp_s_next, res.info.command))
            for k, mean in sh.items():
                stats.shaping[k] = stats.shaping.get(k, 0.0) + mean / t_len
            timeout = res.timeout.to(self.device).float().reshape(-1, *([1] * (v.dim() - 1)))  # (N,), (N, 1) for heads
            r = r.to(self.device) + self.ppo_cfg.gamma * v * timeout
            st.add(
                actor_obs=a_obs,
                critic_obs=c_obs,
                actions=act,
                mu=dist.mean,
                logp=logp,
                values=v,
                rewards=r,
                dones=res.done.to(self.device),
                aux=aux if aux is not None else torch.zeros_like(act),
            )
            obs = res.obs.to(self.device)
        with torch.no_grad():
            last_v = ac.value(m.critic_obs(obs))
        return st, last_v, stats

    def _check_finite(self, logs: dict[str, float]) -> None:
        bad = [k for k, v in logs.items() if isinstance(v, float) and not np.isfinite(v)]
        bad += [n for n, p in self.ac.named_parameters() if not torch.isfinite(p).all()]
        if bad:
            raise TrainingError(
                f"iteration {self.it + 1}: non-finite {', '.join(bad[:5])}; stopped without saving "
                f"(the last checkpoint in {self.dir} is from iteration {self.it})"
            )

    def _on_signal(self, signum, frame) -> None:
        self._stop_signal = signum

    def learn(self) -> None:
        logger = RunLogger(self.dir, columns=RUN_COLUMNS + self.method.log_columns()) if distributed.rank() == 0 else None
        t_start = time.perf_counter()
        (self.dir / "config.json").write_text(
            json.dumps(
                {"run": asdict(self.run), "ppo": asdict(self.ppo_cfg), **self.meta, "config": self.config}, indent=1, default=str
            )
        )
        previous = {s: signal.signal(s, self._on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        torch.set_num_threads(self.run.torch_threads)
        if distributed.rank() == 0:
            print(self.summary(), flush=True)
        self.curricula.start(self.env, self.it)
        ok, it0 = False, self.it
        try:
            (learn_overlapped if self.run.overlap else OnPolicyRunner.learn_serial)(self, logger, t_start, it0)
            ok = True
        finally:
            if logger is not None:
                logger.close()
            for s, h in previous.items():
                signal.signal(s, h)
            if ok:
                print(f"saved {self.save()} (iteration {self.it})", flush=True)
        if self._stop_signal is not None:
            print(
                f"stopped by signal {self._stop_signal} at iteration {self.it}; resumable from {self.dir / 'last.pt'}", flush=True
            )

    def learn_serial(self, logger: RunLogger | None, t_start: float, it0: int) -> None:
        """Collect, then update, one iteration after the other."""
        while self.it < self.run.iterations and self._stop_signal is None:
            t_begin = time.perf_counter()
            self.method.before_collect(self.it)  # the teacher stream of the students steps here
            t0 = time.perf_counter()
            st, last_v, stats = self.collect()
            t1 = time.perf_counter()
            torch.set_num_threads(self.run.update_threads or self.run.torch_threads)
            logs = self.update(st, last_v)
            torch.set_num_threads(self.run.torch_threads)
            t2 = time.perf_counter()
            self.it += 1
            row = self._row(st, stats, logs, t1 - t0, t2 - t1, t0 - t_begin)
            row.update(self.curricula.update(self.env, self.it, stats, lambda: self.save("stage1_last.pt")))
            self.log_row(logger, row, t_start, it0)
            self.periodic_saves()
            if self.time_up(t_start):
                break

    def update(self, st: Storage, last_v: torch.Tensor, progress: Callable[[], None] | None = None) -> dict[str, float]:
        """PPO (and the method's updates) on iteration ``self.it``'s collection, then the observation normalisers;
        the update's logs. ``progress()`` is called after each PPO minibatch (:meth:`PPO.update`)."""
        self.ppo.cfg = self.method.ppo_config(self.it, self.ppo_cfg)
        logs = self.ppo.update(st, last_v, self.method.extra_loss(self.it), progress)
        with torch.no_grad():  # after the update, so stored and recomputed means share one normaliser
            flat = lambda x: distributed.gather_rows(x.reshape(-1, x.shape[-1]))
            self.ac.actor_norm.update(flat(st.actor_obs))
            self.ac.critic_norm.update(flat(st.critic_obs))
        logs.update(self.method.after_update(self.it))
        self._check_finite(logs)
        return logs

    def log_row(self, logger: RunLogger | None, row: dict, t_start: float, it0: int) -> None:
        """Write an iteration's row (process 0), and print every tenth."""
        if logger is not None:
            logger.write(row, step=int(row["steps"]) * distributed.world_size())
        if (self.it % 10 == 0 or self.it == 1) and distributed.rank() == 0:
            print_row({**row, "eta_s": self._eta(time.perf_counter() - t_start, it0)})

    def periodic_saves(self) -> None:
        """``last.pt`` every ``save_every`` iterations and ``model_<it>.pt`` every ``keep_every``."""
        if self.it % self.run.save_every == 0:
            self.save()
        if self.run.keep_every and self.it % self.run.keep_every == 0:
            self.save(f"model_{self.it}.pt")

    def time_up(self, t_start: float, say: bool = True) -> bool:
        """The run's wall-time limit has passed (and, with ``say``, says so)."""
        if self.run.time_limit_s and time.perf_counter() - t_start > self.run.time_limit_s:
            if say:
                print(f"time limit reached at iteration {self.it}", flush=True)
            return True
        return False

    def summary(self) -> str:
        """One line of what this run is: kind, method, teacher, dataset, styles, envs, length, log folder."""
        m = self.meta
        what = m.get("kind", "run") + (f" {m['method']}" if m.get("method") else "")
        parts = [what] + [f"{k} {m[k]}" for k in ("teacher", "dataset") if m.get(k)]
        if m.get("clips"):
            parts.append("styles " + ",".join(m["clips"]))
        r = self.run
        length = f"{r.time_limit_s / 60:g} min" if r.time_limit_s else f"{r.iterations} iterations"
        parts += [f"{self.env.n} envs x {r.steps_per_env} steps per iteration", f"for {length} from iteration {self.it}"]
        return "start: " + "; ".join(parts) + f"; logs and checkpoints in {self.dir}"

    def _eta(self, elapsed: float, it0: int) -> float:
        """Seconds left: to the time limit, or to the last iteration at the pace so far."""
        done = max(self.it - it0, 1)
        by_iterations = (self.run.iterations - self.it) * elapsed / done
        return max(min(self.run.time_limit_s - elapsed, by_iterations), 0.0) if self.run.time_limit_s else by_iterations

    def _row(
        self, st: Storage, stats: IterationStats, logs: dict[str, float], t_collect: float, t_update: float, t_before: float
    ) -> dict:
        steps = st.rewards.shape[0] * st.rewards.shape[1]  # (T, N), or (T, N, heads)
        row = {
            "iteration": self.it,
            "steps": self.it * steps,
            "before_s": round(t_before, 3),
            "collect_s": round(t_collect, 3),
            "update_s": round(t_update, 3),
            "steps_per_s": round(steps / (t_before + t_collect + t_update), 1),
            "collect_steps_per_s": round(steps / t_collect, 1),
            "mean_reward": float((st.rewards if st.rewards.dim() == 2 else st.rewards[..., 0]).mean()),  # heads: the task's
            "lin_vel_err": round(stats.lin_vel_err, 4),
            "ang_vel_err": round(stats.ang_vel_err, 4),
            "reward_negative_frac": round(stats.negative_fraction, 4),
            "reward_saturated_frac": round(stats.saturated_fraction, 4),
            **{k: round(v, 6) for k, v in logs.items()},
            **{f"shape_{k}": round(v, 5) for k, v in stats.shaping.items()},
        }
        if stats.episodes:
            row["episodes"] = len(stats.episodes["length"])
            for k, vals in stats.episodes.items():
                row[f"ep_{k}"] = round(float(np.mean(vals)), 4)
        return row
