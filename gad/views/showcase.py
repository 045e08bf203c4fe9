"""A policy walking at a style's command beside that style's clip: a Rerun recording and a PNG filmstrip.

    python -m gad.showcase CHECKPOINT --dataset ID --style slow --out docs/showcase

The command is the clip's mean forward speed (clipped to the paper's distillation range), lateral
and yaw commands zero; the rollout is one evaluation episode without pushes.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gad.env.commands import LOCO_COMMANDS
from gad.errors import GadError
from gad.policy import Policy
from gad.views.playback import Played, Schedule, mean_forward_speed, play
from motionkit.views import viz
from motionkit.views.plots import labelled_filmstrips


@dataclass(frozen=True)
class Showcase:
    style: str
    command_vx: float
    survival: float
    mean_vx: float  # achieved forward speed over the episode (m/s, heading frame, negative = backwards)
    rrd: Path
    png: Path


def rollout_motion(policy: Policy, command: tuple[float, float, float], steps: int = 500, seed: int = 7) -> Played:
    """One episode at a fixed command, no pushes: the H1's motion at 50 Hz, the commands, the steps survived."""
    return play(policy, Schedule.constant(command), steps, seed)


def style_showcase(
    policy: Policy, dataset, style: str, out_dir: str | Path, steps: int = 500, source=None, notes: str | None = None
) -> Showcase:
    """Record ``policy`` at ``style``'s command next to the style's longest clip of ``dataset`` (and, given
    ``source``, a function of the clip's manifest entry returning its source :class:`motionkit.source.motion.Motion`
    or None, the human take it was retargeted from); ``notes`` (markdown, e.g. the style metric) go on a panel."""

    entry = clip_style(dataset, style)
    clip = dataset.clip(entry)
    vx = float(np.clip(np.mean(entry["vx_range"]), *LOCO_COMMANDS.vx))
    played = rollout_motion(policy, (vx, 0.0, 0.0), steps)
    roll, cmd, survival = played.motion, played.commands, float(played.survived)
    out = Path(out_dir)
    rrd = out / f"{policy.name}_{style}.rrd"
    human = source(entry) if source is not None else None
    viz.record(rrd, source=human, retargeted=clip, rollout=roll, rollout_command=cmd, notes=notes)
    rows = [(f"{style} clip (retargeted)", clip), (f"{policy.name} at {vx:+.2f} m/s", roll)]
    png = labelled_filmstrips(rows, out / f"{policy.name}_{style}.png")
    return Showcase(style, vx, survival, mean_forward_speed(roll), rrd, png)


def clip_style(dataset, style: str) -> dict:
    """The manifest entry of ``style``'s longest clip in ``dataset``; :class:`GadError` naming the styles it has."""
    clips = [c for c in dataset.manifest["clips"] if c["style"] == style]
    if not clips:
        have = sorted({c["style"] for c in dataset.manifest["clips"]})
        raise GadError(f"dataset {dataset.dataset_id} has no clip of style {style!r} (it has {', '.join(have) or 'none'})")
    return max(clips, key=lambda c: c["frames"])
