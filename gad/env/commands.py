"""Velocity commands: the paper's ranges, a widening curriculum, and samplers the env is given.

A command is (vx, vy, wz): forward and lateral velocity in the heading frame (m/s) and
yaw rate (rad/s). The env asks its :class:`CommandSource` for new commands at resets and
every ``command_resample_s``; the teacher's source is a :class:`CurriculumSampler`, style-aware
students bring their own (``gad.distill.student.StyleSampler``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

CHANNELS = ("vx", "vy", "wz")


@dataclass(frozen=True)
class CommandRanges:
    """Uniform command ranges (paper Table loco_cmd_range)."""

    vx: tuple[float, float] = (-1.0, 3.5)
    """Forward velocity in the heading frame (m/s)."""
    vy: tuple[float, float] = (-0.8, 0.8)
    """Lateral velocity (m/s)."""
    wz: tuple[float, float] = (-1.0, 1.0)
    """Yaw rate (rad/s)."""

    def __post_init__(self) -> None:
        for c in CHANNELS:
            lo, hi = getattr(self, c)
            if not lo <= hi:
                raise ValueError(f"command range {c}: low {lo} > high {hi}")

    def bounds(self) -> Array:
        """(3, 2) low/high per channel."""
        return np.array([self.vx, self.vy, self.wz], dtype=np.float64)

    def uniform(self, rng: np.random.Generator, k: int) -> Array:
        """(k, 3) uniform samples."""
        b = self.bounds()
        return rng.uniform(b[:, 0], b[:, 1], (k, 3))

    def clip(self, command: Array) -> Array:
        """Commands (..., 3) clipped into these ranges."""
        b = self.bounds()
        return np.clip(command, b[:, 0], b[:, 1])


LOCO_COMMANDS = CommandRanges()
"""Teacher training and distillation students (the two columns of Table loco_cmd_range are equal)."""
STYLELOCO_COMMANDS = CommandRanges(vx=(-1.0, 4.5), vy=(-1.0, 1.0), wz=(-1.5, 1.5))
"""The StyleLoco student column of Table loco_cmd_range."""
PAPER_COMMANDS: dict[str, CommandRanges] = {"teacher": LOCO_COMMANDS, "distill": LOCO_COMMANDS, "styleloco": STYLELOCO_COMMANDS}


@dataclass(frozen=True)
class CommandCurriculum:
    """Start narrow, widen towards the final ranges when the policy tracks (legged_gym's command curriculum)."""

    enabled: bool = True
    """False: sample the final ranges from the start."""
    start: CommandRanges = CommandRanges(vx=(-0.5, 1.0), vy=(-0.3, 0.3), wz=(-0.5, 0.5))
    """Ranges of the first iterations (clipped into the final ones)."""
    levels: int = 5
    """Widenings from ``start`` to the final ranges, in equal steps."""
    threshold: float = 0.5
    """Widen linear (vx, vy) or angular (wz) ranges when that tracking term (episode sum over the episode's
    maximum, so falls and the full-range commands it cannot track yet count against it) reaches this
    fraction of its maximum. legged_gym uses 0.8 without full-range commands; at 0.35 the ranges widened
    while a policy still walked 0.3 m/s at a 1 m/s command, and it never learned to track speed."""
    min_iterations: int = 30
    """Iterations between two widenings of the same group (episodes must come from the current ranges)."""
    full_range_fraction: float = 0.2
    """Share of commands drawn from the final ranges at every level, so the policy meets (and learns to
    survive) the commands it cannot track yet, as evaluation will give it."""


class CommandSource(Protocol):
    """What the env needs of a command sampler."""

    def sample(self, rng: np.random.Generator, k: int) -> Array:
        """(k, 3) new commands."""
        ...


@dataclass
class CurriculumSampler:
    """Uniform sampling inside ranges that widen on tracking; a fraction of samples are zero (stand still)."""

    final: CommandRanges = LOCO_COMMANDS
    curriculum: CommandCurriculum = field(default_factory=CommandCurriculum)
    standing_fraction: float = 0.05
    level_lin: int = 0
    level_ang: int = 0
    last_change: int = -(10**9)
    _ranges: tuple[tuple, CommandRanges] | None = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self.curriculum.enabled:
            self.level_lin = self.level_ang = self.curriculum.levels

    @property
    def ranges(self) -> CommandRanges:
        """The ranges in force (kept while the levels stay: the env samples every step)."""
        if not self.curriculum.enabled or self.curriculum.levels <= 0:
            return self.final
        key = (self.level_lin, self.level_ang, self.final, self.curriculum)
        if self._ranges is None or self._ranges[0] != key:
            self._ranges = key, self._ranges_at_levels()
        return self._ranges[1]

    def _ranges_at_levels(self) -> CommandRanges:
        start = self.curriculum.start.bounds()
        fin = self.final.bounds()
        start = np.clip(start, fin[:, :1], fin[:, 1:])
        frac = np.array([self.level_lin, self.level_lin, self.level_ang]) / self.curriculum.levels
        b = start + (fin - start) * np.minimum(frac, 1.0)[:, None]
        return CommandRanges(*(tuple(map(float, r)) for r in b))  # type: ignore[arg-type]

    def sample(self, rng: np.random.Generator, k: int) -> Array:
        cmd = self.ranges.uniform(rng, k)
        if self.curriculum.enabled and self.curriculum.full_range_fraction > 0:
            full = rng.random(k) < self.curriculum.full_range_fraction
            cmd[full] = self.final.uniform(rng, int(full.sum()))
        cmd[rng.random(k) < self.standing_fraction] = 0.0
        return cmd

    def update(self, iteration: int, lin_fraction: float, ang_fraction: float) -> bool:
        """Widen the groups whose tracking fraction (0..1 of the term's maximum) passed the threshold."""
        c = self.curriculum
        if not c.enabled or iteration - self.last_change < c.min_iterations:
            return False
        changed = False
        if lin_fraction >= c.threshold and self.level_lin < c.levels:
            self.level_lin += 1
            changed = True
        if ang_fraction >= c.threshold and self.level_ang < c.levels:
            self.level_ang += 1
            changed = True
        if changed:
            self.last_change = iteration
        return changed

    def state_dict(self) -> dict[str, int]:
        return {"level_lin": self.level_lin, "level_ang": self.level_ang, "last_change": self.last_change}

    def load_state_dict(self, d: dict[str, int]) -> None:
        self.level_lin, self.level_ang, self.last_change = int(d["level_lin"]), int(d["level_ang"]), int(d["last_change"])


def fixed_sampler(command: tuple[float, float, float]) -> CommandSource:
    """Every env gets the same command (evaluation of one style, recordings)."""
    c = np.asarray(command, dtype=np.float64)

    class _Fixed:
        def sample(self, rng: np.random.Generator, k: int) -> Array:
            return np.tile(c, (k, 1))

    return _Fixed()


def final_ranges_sampler(ranges: CommandRanges, standing_fraction: float = 0.05) -> CurriculumSampler:
    """Uniform sampling of ``ranges`` without a curriculum (evaluation)."""
    return CurriculumSampler(ranges, replace(CommandCurriculum(), enabled=False), standing_fraction)
