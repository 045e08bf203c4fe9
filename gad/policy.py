"""A trained policy as evaluation, recording and distillation use it: network, kind and action convention."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from gad.checkpoint import checkpoint_kind, load_checkpoint
from gad.env.observations import Observation
from gad.networks import ActorCritic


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
    def name(self) -> str:
        return str(self.meta.get("method", "student")) if self.kind == "student" else "teacher"

    def inputs(self, obs: Observation) -> torch.Tensor:
        if self.kind == "student":
            from gad.student import actor_input

            return actor_input(obs)
        return obs.privileged

    @torch.no_grad()
    def act(self, obs: Observation) -> np.ndarray:
        """(N, 19) mean actions in this policy's own convention."""
        return self.ac.act_mean(self.inputs(obs)).numpy()


def load_policy(path: str) -> Policy:
    """A teacher or student checkpoint (raises CheckpointError with the reason)."""
    ck = load_checkpoint(path)
    if checkpoint_kind(ck) == "student":
        from gad.student import load_student

        ac, meta = load_student(path)
        return Policy(ac, "student", meta)
    from gad.teacher import load_teacher

    return Policy(load_teacher(path), "teacher", ck["meta"])
