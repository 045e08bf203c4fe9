"""A trained policy as evaluation, recording and distillation use it: networks, their inputs, loading.

The teacher's and the student's networks are built and loaded here (one place for each architecture);
:mod:`gad.rl.teacher` and :mod:`gad.distill.student` train them.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import torch

from gad.checkpoint import checkpoint_kind, load_checkpoint
from gad.distill.posture import StylePosture
from gad.env.config import EnvConfig
from gad.env.observations import CLOCK_DIM, PRIVILEGED_DIM, STUDENT_DIM, Observation
from gad.errors import CheckpointError
from gad.rl.networks import ActorCritic, StudentActor, mlp_actor_critic
from motionkit.robot.h1 import NUM_JOINTS

TEACHER_HIDDEN = (256, 128, 64)
"""Hidden sizes of the teacher's actor and critic (a checkpoint's meta may name others)."""


def actor_input(obs: Observation, clock: bool = False) -> torch.Tensor:
    """The student's actor input: history, current observation, command, and the gait clock if ``clock``."""
    parts = [obs.student_history, obs.student, obs.command]
    return torch.cat([*parts, obs.clock] if clock else parts, dim=-1)


def student_network(
    history: int, init_std: float | tuple[float, ...] = 1.0, clock: bool = False, value_heads: int = 1
) -> ActorCritic:
    """The student: history encoder + actor on deployable observations (and the gait clock if ``clock``), critic on
    privileged ones (``value_heads`` values: one per reward source with ``StudentConfig.multi_critic``)."""
    extra = 3 + (CLOCK_DIM if clock else 0)  # the command, and the clock
    actor = StudentActor(STUDENT_DIM, history, NUM_JOINTS, extra=extra)
    dim = STUDENT_DIM * (history + 1) + extra
    return ActorCritic(actor, dim, PRIVILEGED_DIM, NUM_JOINTS, init_std=init_std, value_heads=value_heads)


def teacher_network(hidden: tuple[int, ...] = TEACHER_HIDDEN, init_std: float | tuple[float, ...] = 1.0) -> ActorCritic:
    """The teacher: MLP actor and critic on privileged observations."""
    return mlp_actor_critic(PRIVILEGED_DIM, PRIVILEGED_DIM, NUM_JOINTS, hidden, init_std)


def _load_weights(path: str, kind: str) -> tuple[ActorCritic, dict]:
    ck = load_checkpoint(path)
    if checkpoint_kind(ck) != kind:
        raise CheckpointError(f"{path}: a {ck['meta'].get('kind')} checkpoint, not a {kind}")
    meta = ck["meta"]
    if kind == "student":
        heads = int(meta.get("value_heads", 1))
        ac = student_network(int(meta.get("history", 5)), clock=bool(meta.get("clock_obs", False)), value_heads=heads)
    else:
        ac = teacher_network(tuple(int(h) for h in meta.get("hidden", TEACHER_HIDDEN)))
    try:
        ac.load_state_dict(ck["model"])
    except RuntimeError as e:
        raise CheckpointError(f"{path}: weights do not fit the {kind} network ({str(e).splitlines()[0]})") from None
    ac.eval()
    return ac, meta


def load_student(path: str) -> tuple[ActorCritic, dict]:
    """A trained student's actor-critic (normalisers restored) and its meta."""
    return _load_weights(path, "student")


def load_teacher(path: str) -> ActorCritic:
    """A trained teacher's actor-critic (normalisers restored) for distillation and evaluation."""
    return _load_weights(path, "teacher")[0]


@dataclass(frozen=True)
class Policy:
    """A teacher or student checkpoint, ready to act (mean actions)."""

    ac: ActorCritic
    kind: str  # "teacher" or "student"
    meta: dict

    @property
    def action_reference(self) -> bool:
        """True when its actions are offsets from the gait reference (a teacher trained that way)."""
        return self.kind == "teacher" and bool(self.meta.get("action_reference", False))

    @property
    def gait_clock(self) -> dict:
        """The gait clock it (or its teacher) was trained on, ``{cycle_time, step_rate}``; {} = the default clock."""
        return dict(self.meta.get("gait_clock") or {})

    def clocked(self, cfg: EnvConfig) -> EnvConfig:
        """``cfg`` with this policy's gait clock (what a teacher's phase observation and reference follow)."""
        c = self.gait_clock
        if not c:
            return cfg
        a, b = (float(x) for x in c["step_rate"])
        rewards = replace(cfg.rewards, cycle_time=float(c["cycle_time"]), step_rate=(a, b))
        return replace(cfg, rewards=rewards)

    def env_config(self, cfg: EnvConfig) -> EnvConfig:
        """``cfg`` set up to run this policy: its gait clock and its action convention."""
        return replace(self.clocked(cfg), action_reference=self.action_reference)

    @property
    def posture(self) -> StylePosture | None:
        """The per-style pose offsets its actions are taken around (a student trained with style posture)."""
        d = self.meta.get("posture") if self.kind == "student" else None
        return StylePosture.from_meta(d) if d else None

    @property
    def name(self) -> str:
        return str(self.meta.get("method", "student")) if self.kind == "student" else "teacher"

    @property
    def clock_obs(self) -> bool:
        """True for a student that reads the gait clock (``StudentConfig.clock_obs``)."""
        return self.kind == "student" and bool(self.meta.get("clock_obs", False))

    def inputs(self, obs: Observation) -> torch.Tensor:
        return actor_input(obs, self.clock_obs) if self.kind == "student" else obs.privileged

    @torch.no_grad()
    def act(self, obs: Observation) -> np.ndarray:
        """(N, 19) mean actions in this policy's own convention."""
        return self.ac.act_mean(self.inputs(obs)).numpy()


def load_policy(path: str) -> Policy:
    """A teacher or student checkpoint (raises CheckpointError with the reason)."""
    kind = checkpoint_kind(load_checkpoint(path))
    ac, meta = _load_weights(path, kind)
    return Policy(ac, kind, meta)
