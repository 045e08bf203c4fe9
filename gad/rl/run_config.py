"""What a run is told (:class:`RunConfig`: length, logging, curricula, checkpoints) and what one collection
measured (:class:`IterationStats`): the records the runner, the curricula and the overlapped collector share."""

from __future__ import annotations

from dataclasses import dataclass, field

STAGE2_MODES = ("auto", "iteration", "never")
"""Values of :attr:`RunConfig.stage2`."""
ASSIST_MODES = ("off", "linear", "adaptive")
"""Values of :attr:`RunConfig.assist`."""
COLLECTORS = ("thread", "process")
"""Values of :attr:`RunConfig.collector`."""


@dataclass(frozen=True)
class RunConfig:
    """Length, logging, curricula and checkpointing of a run."""

    iterations: int = 1000
    """PPO iterations (each collects steps_per_env x num_envs steps)."""
    steps_per_env: int = 24
    """Rollout length per iteration."""
    save_every: int = 50
    """Checkpoint period (iterations); the last one is always saved."""
    keep_every: int = 0
    """Also keep a copy of the checkpoint every this many iterations as ``model_<iteration>.pt`` (rsl_rl's
    naming), so a run's evaluation can be followed over training; 0 keeps only ``last.pt``."""
    log_dir: str = "runs/teacher"
    """Where checkpoints and logs go."""
    seed: int = 0
    """Torch seed."""
    device: str = "cpu"
    """Learner device (the simulator always runs on CPU threads)."""
    stage2: str = "auto"
    """Reward-stage switch: ``auto`` (once the policy is stable, after ``stage2_iter``), ``iteration``
    (at ``stage2_iter``) or ``never``. The paper's first stage is for stability, the second for mobility,
    so the automatic switch waits for episodes that last, not for tracking (which is stage 2's job)."""
    stage2_iter: int = 200
    """Switch iteration (``iteration``) or the earliest one (``auto``)."""
    stage2_episode_frac: float = 0.6
    """``auto``: mean episode length (smoothed) at least this fraction of the maximum ..."""
    stage2_tracking: float = 0.0
    """... and linear tracking at least this fraction of its maximum (0: stability alone decides)."""
    stage2_ramp: int = 300
    """Iterations over which the stage-2 weights ramp linearly from 0 to their value (0: at once)."""
    assist: str = "off"
    """The balance aid (:class:`gad.env.config.AssistConfig`), a CPU-budget training aid: ``off``; ``linear``
    (full strength fading to zero over ``assist_iterations``); ``adaptive`` (starts at full strength and is
    lowered by ``assist_step`` after every iteration in which fewer than ``assist_max_falls`` envs in a
    thousand fell per 1000 steps, so it goes only as fast as the policy learns to balance). While any aid is
    on, the command ranges do not widen and the reward stays in stage 1: the policy first walks with the aid,
    then without it, then learns mobility. Evaluation never uses it."""
    assist_iterations: int = 800
    """``linear``: iterations to fade out."""
    assist_step: float = 0.008
    """``adaptive``: decrement per iteration."""
    assist_max_falls: float = 0.5
    """``adaptive``: the aid is lowered while falls per env per 1000 steps stay below this."""
    clock_iterations: int = 0
    """Iterations over which the gait clock's rate moves linearly from ``rewards.step_rate_from`` to
    ``rewards.step_rate``, counted from the run's (or the resumed checkpoint's) first iteration (0: at
    ``step_rate`` throughout)."""
    time_limit_s: float = 0.0
    """Stop after this many seconds of wall time (0 = no limit), saving a checkpoint."""
    torch_threads: int = 1
    """Torch threads while collecting; more fight the simulator's threads for the cores."""
    update_threads: int = 0
    """Torch threads of the PPO and discriminator updates, when the simulator is idle (0 = ``torch_threads``); with
    ``overlap``, of the whole process (torch's pool is process-wide)."""
    idle_threads: int = 0
    """With ``overlap``, torch threads of the rest of an update once the collection beside it has come back and its core
    is free (0 = ``update_threads`` throughout; see :mod:`gad.rl.overlap` on reproducibility)."""
    overlap: bool = False
    """Collect the next iteration (on a thread or in a process, ``collector``) while PPO updates on the last one (one
    iteration of policy lag, :mod:`gad.rl.overlap`); methods whose rewards read what the update trains refuse it."""
    collector: str = "thread"
    """With ``overlap``, where the collection runs: ``thread`` (a worker thread) or ``process`` (a forked process
    with its own interpreter, CPU backend; :mod:`gad.rl.collector`)."""
    collector_updates: bool = False
    """With ``collector=process``, the method's own updates (a student's teacher stream and discriminators, and their
    rewards) run in the collector process beside PPO instead of after it (:mod:`gad.rl.collector`)."""

    def __post_init__(self) -> None:
        if self.stage2 not in STAGE2_MODES:
            raise ValueError(f"run.stage2 must be one of {STAGE2_MODES}, not {self.stage2!r}")
        if self.collector not in COLLECTORS:
            raise ValueError(f"run.collector must be one of {COLLECTORS}, not {self.collector!r}")
        if self.collector != "thread" and not self.overlap:
            raise ValueError(f"run.collector={self.collector} collects beside the update: set run.overlap (--overlap) too")
        if self.collector_updates and self.collector != "process":
            raise ValueError(
                "run.collector_updates runs the method's updates in the collector process: set run.collector=process"
            )
        if self.idle_threads and not self.overlap:
            raise ValueError(
                "run.idle_threads raises an update's threads once the collection beside it is back: set run.overlap too"
            )
        if self.assist not in ASSIST_MODES:
            raise ValueError(f"run.assist must be one of {ASSIST_MODES}, not {self.assist!r}")


@dataclass
class IterationStats:
    """What one collection measured."""

    episodes: dict[str, list[float]] = field(default_factory=dict)
    shaping: dict[str, float] = field(default_factory=dict)
    lin_vel_err: float = 0.0
    ang_vel_err: float = 0.0
    negative_fraction: float = 0.0
    saturated_fraction: float = 0.0
    falls: int = 0
