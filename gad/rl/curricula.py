"""The curricula a run moves after every iteration: command ranges, reward stage, balance aid.

A :class:`Curricula` is handed to :class:`gad.rl.runner.OnPolicyRunner` (built from its
:class:`~gad.rl.run_config.RunConfig` by default). After each collection it reads what the finished episodes
measured (tracking as a fraction of its maximum, episode length, falls) and

- lowers the balance aid (``RunConfig.assist``: ``linear`` over ``assist_iterations``; ``adaptive`` by
  ``assist_step`` after every iteration with fewer than ``assist_max_falls`` falls per env per 1000 steps);
- while no aid is on, widens a :class:`~gad.env.commands.CurriculumSampler`'s command ranges on the
  measured tracking, and switches the reward to stage 2 (``stage2``: ``auto`` once the smoothed episode
  length reaches ``stage2_episode_frac`` after ``stage2_iter``; ``iteration`` at ``stage2_iter``), ramping
  the stage-2 weights in over ``stage2_ramp`` iterations;
- moves the gait clock's rate from ``rewards.step_rate_from`` to ``rewards.step_rate`` over ``clock_iterations``.

Its state (the stage switch iteration, the clock's start iteration) goes into the checkpoint.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gad.env.commands import CurriculumSampler
from gad.env.gait import rate_between
from gad.env.h1_env import H1Env
from gad.rl import distributed
from gad.rl.run_config import IterationStats, RunConfig


@dataclass(frozen=True)
class CurriculumSettings:
    """What the curricula move in an env: a collector process's copy of the env is given these before each
    collection (:mod:`gad.rl.collector`)."""

    stage: int  # reward stage, 1 or 2
    stage2_scale: float  # the stage-2 weights' ramp, 0..1
    assist: float  # the balance aid's strength
    step_rate: tuple[float, float]  # the gait clock's rate (a, b)
    commands: dict | None  # a CurriculumSampler's state (None for another command source)


def settings_of(env: H1Env) -> CurriculumSettings:
    """``env``'s curriculum settings now."""
    src = env.command_source
    commands = src.state_dict() if isinstance(src, CurriculumSampler) else None
    a, b = env.clock.step_rate
    return CurriculumSettings(env.stage, env.stage2_scale, env.assist_scale, (float(a), float(b)), commands)


def apply_settings(env: H1Env, s: CurriculumSettings) -> None:
    """Give ``env`` the curriculum settings ``s``."""
    env.set_stage(s.stage, s.stage2_scale)
    env.set_assist(s.assist)
    env.clock.step_rate = s.step_rate
    if s.commands is not None and isinstance(env.command_source, CurriculumSampler):
        env.command_source.load_state_dict(s.commands)


def tracking_weights(env: H1Env) -> tuple[float, float]:
    """Stage-1 weights of the linear and angular tracking terms (what a tracking fraction divides by)."""
    w = env.cfg.rewards.stage1
    return float(w.get("tracking_lin_vel", 0.0)), float(w.get("tracking_ang_vel", 0.0))


class Curricula:
    """Moves ``env``'s command ranges, reward stage and balance aid as ``run`` says (see the module doc)."""

    def __init__(self, run: RunConfig) -> None:
        self.run = run
        self.stage2_start: int | None = None
        self.ep_frac_ema: float | None = None
        self.clock_start: int | None = None

    def start(self, env: H1Env, it: int) -> None:
        """A fresh run with an aid starts at its full strength; a moving clock starts where it is."""
        if self.run.assist != "off" and it == 0:
            env.set_assist(1.0)
        if self.run.clock_iterations > 0:
            self.clock_start = it if self.clock_start is None else self.clock_start
            self._move_clock(env, it)

    def _move_clock(self, env: H1Env, it: int) -> None:
        if self.run.clock_iterations > 0 and self.clock_start is not None:
            rc = env.cfg.rewards
            env.clock.step_rate = rate_between(
                rc.step_rate_from, rc.step_rate, (it - self.clock_start) / self.run.clock_iterations
            )

    def state_dict(self) -> dict:
        return {
            "stage2_start": -1 if self.stage2_start is None else self.stage2_start,
            "clock_start": -1 if self.clock_start is None else self.clock_start,
        }

    def load_state_dict(self, d: dict) -> None:
        s2, c0 = int(d.get("stage2_start", -1)), int(d.get("clock_start", -1))
        self.stage2_start = None if s2 < 0 else s2
        self.clock_start = None if c0 < 0 else c0

    def update(self, env: H1Env, it: int, stats: IterationStats, before_stage2: Callable[[], object]) -> dict[str, float]:
        """Move the curricula after iteration ``it``; ``before_stage2()`` runs once, just before the switch
        (the runner keeps the stability-stage policy). Returns the log columns."""
        eps, r = stats.episodes, self.run
        w_lin, w_ang = tracking_weights(env)
        lin = float(np.mean(eps["rew_tracking_lin_vel"])) / w_lin if eps.get("rew_tracking_lin_vel") and w_lin else 0.0
        ang = float(np.mean(eps["rew_tracking_ang_vel"])) / w_ang if eps.get("rew_tracking_ang_vel") and w_ang else 0.0
        fall_rate = 1000.0 * stats.falls / (env.n * r.steps_per_env)  # falls per env per 1000 steps
        lin, ang, fall_rate = (distributed.mean_scalar(x) for x in (lin, ang, fall_rate))  # one decision for all replicas
        self._update_assist(env, it, fall_rate)
        aided = env.assist_scale > 0
        src = env.command_source
        if isinstance(src, CurriculumSampler) and eps and not aided:
            src.update(it, lin, ang)
        if eps.get("length"):  # smoothed over iterations: one iteration's few episodes are noisy
            frac = float(np.mean(eps["length"])) / env.cfg.episode_steps
            self.ep_frac_ema = frac if self.ep_frac_ema is None else 0.9 * self.ep_frac_ema + 0.1 * frac
        if self.stage2_start is None and r.stage2 != "never" and it >= r.stage2_iter and not (aided and r.stage2 == "auto"):
            ep_frac = self.ep_frac_ema or 0.0
            if r.stage2 == "iteration" or (ep_frac >= r.stage2_episode_frac and lin >= r.stage2_tracking):
                before_stage2()
                self.stage2_start = it
        if self.stage2_start is not None:
            env.set_stage(2, min(1.0, (it - self.stage2_start + 1) / max(1, r.stage2_ramp)))
        self._move_clock(env, it + 1)
        out = {"track_lin_frac": lin, "track_ang_frac": ang, "stage": float(env.stage), "stage2_scale": env.stage2_scale}
        if self.run.clock_iterations > 0:
            out["clock_steps_per_s_a"], out["clock_steps_per_s_b"] = env.clock.step_rate
        out["ep_frac_ema"] = self.ep_frac_ema if self.ep_frac_ema is not None else float("nan")
        out["assist"] = env.assist_scale
        out["falls_per_1000"] = fall_rate
        if isinstance(src, CurriculumSampler):
            b = src.ranges.bounds()
            out.update({"cmd_vx_lo": b[0, 0], "cmd_vx_hi": b[0, 1], "cmd_vy_hi": b[1, 1], "cmd_wz_hi": b[2, 1]})
        return out

    def _update_assist(self, env: H1Env, it: int, fall_rate: float) -> None:
        r = self.run
        if r.assist == "linear":
            env.set_assist(max(0.0, 1.0 - it / max(1, r.assist_iterations)))
        elif r.assist == "adaptive" and fall_rate < r.assist_max_falls:
            env.set_assist(max(0.0, env.assist_scale - r.assist_step))
