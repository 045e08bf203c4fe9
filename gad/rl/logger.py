"""Training logs: one row per iteration to CSV (always), TensorBoard (when installed) and
Weights & Biases (when ``wandb`` is installed and ``$WANDB_PROJECT`` is set).

The runner hands each iteration's flat ``{name: number}`` row to :class:`RunLogger`;
the logger owns the files (rsl_rl's runner / logger split).
"""

from __future__ import annotations

import csv
import math
import os
from pathlib import Path
from typing import IO

from gad.env.rewards import TERMS


class RunLogger:
    """Appends rows to ``log_dir/log.csv`` (a resumed run continues the file) and to TensorBoard events.

    The CSV's columns are fixed by the first row written (plus ``columns``); later rows may lack
    some (empty cells) and extra keys are ignored, so the file stays rectangular.
    """

    def __init__(self, log_dir: str | Path, columns: tuple[str, ...] = (), tensorboard: bool = True) -> None:
        self.dir = Path(log_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.path = self.dir / "log.csv"
        self.columns = columns
        self._file: IO[str] | None = None
        self._writer: csv.DictWriter | None = None
        self._tb = None
        if tensorboard:
            try:
                from torch.utils.tensorboard import SummaryWriter
            except ImportError:  # the tensorboard package is optional
                self._tb = None
            else:
                self._tb = SummaryWriter(str(self.dir / "tb"))
        self._wandb = _wandb_run(self.dir)

    def _open(self, row: dict[str, float]) -> csv.DictWriter:
        if self._writer is not None:
            return self._writer
        existing: list[str] | None = None
        if self.path.is_file() and self.path.stat().st_size > 0:
            with open(self.path, newline="") as f:
                existing = next(csv.reader(f), None)
        self._file = open(self.path, "a", newline="")
        fields = existing or sorted(set(row) | set(self.columns))
        self._writer = csv.DictWriter(self._file, fieldnames=fields, extrasaction="ignore")
        if existing is None:
            self._writer.writeheader()
        return self._writer

    def write(self, row: dict[str, float], step: int) -> None:
        """One iteration: CSV row, and every finite number as a TensorBoard scalar at ``step`` (env steps)."""
        self._open(row).writerow(row)
        assert self._file is not None
        self._file.flush()
        if self._tb is not None:
            for k, v in row.items():
                if isinstance(v, int | float) and math.isfinite(v):
                    self._tb.add_scalar(_tb_name(k), v, step)
        if self._wandb is not None:
            self._wandb.log(
                {_tb_name(k): v for k, v in row.items() if isinstance(v, int | float) and math.isfinite(v)}, step=step
            )

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file, self._writer = None, None
        if self._tb is not None:
            self._tb.close()
            self._tb = None
        if self._wandb is not None:
            self._wandb.finish()
            self._wandb = None


def _wandb_run(log_dir: Path):
    """A W&B run named after the log folder when ``$WANDB_PROJECT`` is set and wandb is installed, else None."""
    project = os.environ.get("WANDB_PROJECT")
    if not project:
        return None
    try:
        import wandb
    except ImportError:
        return None
    return wandb.init(project=project, name=log_dir.name, dir=str(log_dir), resume="allow")


def _tb_name(key: str) -> str:
    """Group TensorBoard tags: episode terms, shaping rewards, losses, timing."""
    for prefix, group in (("ep_rew_", "Episode_Reward/"), ("ep_", "Episode/"), ("shape_", "Shaping/"), ("d_", "Discriminator/")):
        if key.startswith(prefix):
            return group + key[len(prefix) :]
    if key in TIMING_COLUMNS:
        return "Perf/" + key
    return "Train/" + key


def read_log(path: str | Path) -> dict[str, list[float]]:
    """A log.csv as columns of floats (empty cells become NaN)."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    cols: dict[str, list[float]] = {}
    for r in rows:
        for k, v in r.items():
            cols.setdefault(k, []).append(float(v) if v not in ("", None) else math.nan)
    return cols


TIMING_COLUMNS: tuple[str, ...] = ("before_s", "collect_s", "update_s", "steps_per_s", "collect_steps_per_s")
"""Wall-time columns of a run's log (the only ones that differ between two runs of one seed)."""

RUN_COLUMNS: tuple[str, ...] = (
    tuple(f"ep_rew_{k}" for k in TERMS)
    + ("episodes", "ep_length", "ep_return", "track_lin_frac", "track_ang_frac", "stage", "stage2_scale")
    + ("ep_frac_ema", "assist", "falls_per_1000", "cmd_vx_lo", "cmd_vx_hi", "cmd_vy_hi", "cmd_wz_hi", "lr", "action_std")
)
"""The runner's own log columns (a method adds its shaping and update columns)."""


def print_row(row: dict) -> None:
    """One console line of an iteration's log row (fields a run does not log are left out)."""
    parts = [f"it {row['iteration']:5d}", f"steps/s {row['steps_per_s']:7.0f}", f"reward {row['mean_reward']:+.4f}"]
    named: list[tuple[str, str, str]] = [("ep_length", "ep_len", "6.1f"), ("ep_rew_tracking_lin_vel", "lin", ".3f")]
    named += [("ep_rew_tracking_ang_vel", "ang", ".3f"), ("cmd_vx_hi", "vx<=", ".2f"), ("stage", "stage", ".0f")]
    named += [("lr", "lr", ".1e")]
    parts += [f"{label} {row[k]:{fmt}}" for k, label, fmt in named if k in row and row[k] == row[k]]
    if "eta_s" in row:
        eta = int(row["eta_s"])
        parts.append(f"eta {eta // 3600:d}:{eta // 60 % 60:02d}:{eta % 60:02d}")
    print("  ".join(parts), flush=True)
