"""A policy walking at a style's command beside that style's clip: a Rerun recording and a PNG filmstrip.

    python -m gad.showcase CHECKPOINT --dataset ID --style slow --out docs/showcase

The command is the clip's mean forward speed (clipped to the paper's distillation range), lateral
and yaw commands zero; the rollout is one evaluation episode without pushes.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gad.argtypes import add_version, positive_int
from gad.env.commands import LOCO_COMMANDS
from gad.errors import GadError
from gad.policy import Policy
from motionkit.errors import MotionkitError
from motionkit.robot_motion import RobotMotion


@dataclass(frozen=True)
class Showcase:
    style: str
    command_vx: float
    survival: float
    mean_vx: float  # achieved forward speed over the episode (m/s, heading frame, negative = backwards)
    rrd: Path
    png: Path


def rollout_motion(
    policy: Policy, command: tuple[float, float, float], steps: int = 500, seed: int = 7
) -> tuple[RobotMotion, np.ndarray, float]:
    """(the H1's motion at 50 Hz, commands (T, 3), survival steps) of one episode at a fixed command, no pushes."""
    from dataclasses import replace

    from gad.env import EnvConfig, H1Env
    from gad.env.commands import fixed_sampler

    base = EnvConfig()
    cfg = EnvConfig(
        num_envs=1, seed=seed, episode_steps=steps, random_start_step=False, action_reference=policy.action_reference,
        randomization=replace(base.randomization, push_interval_s=0.0),
    )  # fmt: skip
    env = H1Env(cfg, fixed_sampler(command), posture=policy.posture)
    qpos, cmd, contacts = [], [], []
    for _ in range(steps):
        res = env.step(policy.act(env.obs))
        if bool(res.done[0]):
            break
        qpos.append(env.qpos[0].copy())
        cmd.append(res.info.command[0].copy())
        contacts.append(env.contact_last[0].copy())
    q = np.array(qpos) if qpos else env.qpos[:1].copy()
    motion = RobotMotion(1.0 / env.dt, q[:, :3], q[:, 3:7], q[:, 7:], contacts=np.array(contacts) if contacts else None)
    return motion, np.array(cmd) if cmd else np.zeros((1, 3)), float(len(qpos))


def style_showcase(
    policy: Policy, dataset, style: str, out_dir: str | Path, steps: int = 500, source=None, notes: str | None = None
) -> Showcase:
    """Record ``policy`` at ``style``'s command next to the style's longest clip of ``dataset`` (and, given
    ``source``, a function of the clip's manifest entry returning its source :class:`motionkit.motion.Motion`
    or None, the human take it was retargeted from); ``notes`` (markdown, e.g. the style metric) go on a panel."""
    from motionkit import render, viz
    from motionkit.io_utils import atomic_write_bytes

    entry = clip_style(dataset, style)
    clip = dataset.clip(entry)
    vx = float(np.clip(np.mean(entry["vx_range"]), *LOCO_COMMANDS.vx))
    roll, cmd, survival = rollout_motion(policy, (vx, 0.0, 0.0), steps)
    out = Path(out_dir)
    rrd = out / f"{policy.name}_{style}.rrd"
    human = source(entry) if source is not None else None
    viz.record(rrd, source=human, retargeted=clip, rollout=roll, rollout_command=cmd, notes=notes)
    strip = np.concatenate([render.filmstrip(clip, 6), render.filmstrip(roll, 6)], axis=0)  # clip above, policy below
    png = atomic_write_bytes(out / f"{policy.name}_{style}.png", render.png_bytes(strip))
    return Showcase(style, vx, survival, mean_forward_speed(roll), rrd, png)


def clip_style(dataset, style: str) -> dict:
    """The manifest entry of ``style``'s longest clip in ``dataset``; :class:`GadError` naming the styles it has."""
    clips = [c for c in dataset.manifest["clips"] if c["style"] == style]
    if not clips:
        have = sorted({c["style"] for c in dataset.manifest["clips"]})
        raise GadError(f"dataset {dataset.dataset_id} has no clip of style {style!r} (it has {', '.join(have) or 'none'})")
    return max(clips, key=lambda c: c["frames"])


def mean_forward_speed(motion: RobotMotion) -> float:
    """Mean forward velocity in the heading frame (m/s; negative when walking backwards), the channel the
    styles are binned on (:func:`motionkit.segment.velocity_profile`, unsmoothed)."""
    from motionkit.segment import velocity_profile

    if motion.num_frames < 2:
        return 0.0
    return float(velocity_profile(motion, 0.0)[:, 0].mean())


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m gad.showcase", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_version(p)
    p.add_argument("checkpoint")
    p.add_argument("--dataset", required=True, help="motionkit dataset id or folder")
    p.add_argument("--style", action="append", help="style(s); default: every style of the dataset")
    p.add_argument("--out", default="showcase")
    p.add_argument("--steps", type=positive_int, default=500)
    a = p.parse_args(argv)
    try:
        run(a)
    except (GadError, MotionkitError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


def run(a: argparse.Namespace) -> None:
    from gad.policy import load_policy
    from motionkit.dataset import load_dataset

    pol = load_policy(a.checkpoint)
    ds = load_dataset(a.dataset)
    styles = a.style or ds.styles
    for s in styles:  # every style checked before the first rollout
        clip_style(ds, s)
    for s in styles:
        r = style_showcase(pol, ds, s, a.out, a.steps)
        print(json.dumps({k: str(v) if isinstance(v, Path) else v for k, v in r.__dict__.items()}))


if __name__ == "__main__":
    raise SystemExit(main())
