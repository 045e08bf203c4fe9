"""One policy walking at a command or a schedule of commands, recorded and summarised.

:func:`play` runs one push-free env with the policy's mean action, the command re-read every step from a
:class:`Schedule` (stopping early if the robot falls); :func:`summary` gives the walked forward speed
(heading frame) overall and per schedule segment and the survival; :func:`write_outputs` writes the Rerun
recording (and an mp4). ``python -m gad.play`` is its command line.
"""

from __future__ import annotations

import bisect
import json
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from gad.env import EnvConfig, H1Env
from gad.errors import GadError
from gad.policy import Policy
from motionkit.data.segment import velocity_profile
from motionkit.errors import MotionkitError
from motionkit.progress import Progress
from motionkit.robot.motion import RobotMotion
from motionkit.views import viz
from motionkit.views.render import write_mp4

Command = tuple[float, float, float]


@dataclass(frozen=True)
class Schedule:
    """Commands from times on: ``commands[i]`` holds over [times[i], times[i + 1]); times ascending, the first 0."""

    times: tuple[float, ...]
    commands: tuple[Command, ...]

    def __post_init__(self) -> None:
        if not self.times or self.times[0] != 0.0 or len(self.times) != len(self.commands):
            raise GadError("a schedule needs one command per time, the first at t = 0")
        if any(b <= a for a, b in zip(self.times, self.times[1:], strict=False)):
            raise GadError(f"schedule times must increase, got {list(self.times)}")

    def at(self, t: float) -> NDArray[np.float64]:
        """The command in force at time ``t`` (s)."""
        return np.asarray(self.commands[max(bisect.bisect_right(self.times, t + 1e-9) - 1, 0)], dtype=np.float64)

    @classmethod
    def constant(cls, command: Command) -> Schedule:
        return cls((0.0,), (command,))


def parse_command(text: str, where: str = "--command") -> Command:
    """``vx,vy,wz`` (three finite numbers) -> a command; :class:`GadError` otherwise."""
    parts = text.split(",")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise GadError(f"{where} {text!r}: expected vx,vy,wz (three numbers, m/s and rad/s), e.g. 1.0,0,0")
    return values[0], values[1], values[2]


def load_schedule(path: str | Path, default: Command) -> Schedule:
    """A schedule file: JSON list of {"t": s, "command": [vx, vy, wz]}; ``default`` holds before the first entry."""
    p = Path(path)
    try:
        entries = json.loads(p.read_text())
    except OSError as e:
        raise GadError(f"{p}: cannot read the schedule ({e.strerror})") from None
    except json.JSONDecodeError as e:
        raise GadError(f"{p}:{e.lineno}: not JSON ({e.msg})") from None
    if not isinstance(entries, list) or not entries:
        raise GadError(f'{p}: a schedule is a non-empty JSON list of {{"t": seconds, "command": [vx, vy, wz]}}')
    rows: dict[float, Command] = {}
    for k, entry in enumerate(entries):
        where = f"{p}: entry {k}"
        t = entry.get("t") if isinstance(entry, dict) else None
        c = entry.get("command") if isinstance(entry, dict) else None
        if isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t) or t < 0:
            raise GadError(f'{where}: "t" must be a time in seconds >= 0, got {t!r}')
        if not isinstance(c, list) or any(isinstance(v, bool) or not isinstance(v, int | float) for v in c):
            raise GadError(f'{where}: "command" must be a list [vx, vy, wz], got {c!r}')
        if float(t) in rows:
            raise GadError(f"{where}: a second command at t = {t}")
        rows[float(t)] = parse_command(",".join(map(str, c)), f"{where}: command")
    rows.setdefault(0.0, default)
    times = sorted(rows)
    return Schedule(tuple(times), tuple(rows[t] for t in times))


class ScheduleSource:
    """A :class:`gad.env.commands.CommandSource` giving the schedule's command at :attr:`time`."""

    def __init__(self, schedule: Schedule) -> None:
        self.schedule, self.time = schedule, 0.0

    def sample(self, rng: np.random.Generator, k: int) -> NDArray[np.float64]:
        return np.tile(self.schedule.at(self.time), (k, 1))


@dataclass(frozen=True)
class Played:
    motion: RobotMotion  # the H1's motion at the control rate (one frame per survived step)
    commands: NDArray[np.float64]  # (T, 3) the command of each frame's step
    steps: int  # steps asked for
    survived: int  # steps before the episode ended (== steps when it did not fall)
    dt: float


def play(policy: Policy, schedule: Schedule, steps: int = 500, seed: int = 7, env_cfg: EnvConfig | None = None) -> Played:
    """Run ``policy`` in one push-free env following ``schedule`` (the command is re-read every step); ``env_cfg``:
    the env config to start from (default :class:`EnvConfig`), the run's own settings on top."""

    base = env_cfg or EnvConfig()
    cfg = policy.env_config(
        replace(
            base,
            num_envs=1,
            seed=seed,
            episode_steps=steps + 1,  # no timeout within the run: done means fallen
            random_start_step=False,
            randomization=replace(base.randomization, push_interval_s=0.0),
            command_resample_s=base.dt,
        )
    )
    source = ScheduleSource(schedule)
    env = H1Env(cfg, source, posture=policy.posture)
    qpos, cmd, contacts = [], [], []
    with Progress(steps, f"playing {policy.name}, step") as bar:
        for i in range(steps):
            source.time = (i + 1) * env.dt  # read by the resampling after this step: the next observation's command
            res = env.step(policy.act(env.obs))
            bar.advance()
            if bool(res.done[0]):
                break
            qpos.append(env.qpos[0].copy())
            cmd.append(res.info.command[0].copy())
            contacts.append(env.contact_last[0].copy())
    q = np.array(qpos) if qpos else env.qpos[:1].copy()
    c = np.array(contacts) if contacts else None
    motion = RobotMotion(1.0 / env.dt, q[:, :3], q[:, 3:7], q[:, 7:], contacts=c)
    return Played(motion, np.array(cmd) if cmd else schedule.at(0.0)[None], steps, len(qpos), env.dt)


def mean_forward_speed(motion: RobotMotion) -> float:
    """Mean forward velocity in the heading frame (m/s; negative when walking backwards), the channel the
    styles are binned on (:func:`motionkit.data.segment.velocity_profile`, unsmoothed)."""

    if motion.num_frames < 2:
        return 0.0
    return float(velocity_profile(motion, 0.0)[:, 0].mean())


def summary(name: str, played: Played, schedule: Schedule) -> list[str]:
    """Lines saying how long it survived and how fast it walked (overall and per schedule segment)."""
    dt, n = played.dt, played.survived
    fell = "" if n == played.steps else f", fell at {n * dt:.2f} s"
    lines = [
        f"{name}: survived {n}/{played.steps} steps ({n * dt:.1f} s{fell}), "
        f"walked {mean_forward_speed(played.motion):+.2f} m/s forward (mean command {played.commands[:, 0].mean():+.2f} m/s)"
    ]
    if len(schedule.times) > 1:
        ends = [*schedule.times[1:], played.steps * dt]
        for t0, t1, c in zip(schedule.times, ends, schedule.commands, strict=True):
            a, b = int(round(t0 / dt)), min(int(round(t1 / dt)), n)
            walked = f"walked {mean_forward_speed(played.motion.slice(a, b)):+.2f} m/s" if b - a >= 2 else "not reached"
            lines.append(f"  {t0:6.2f}-{t1:6.2f} s  command ({c[0]:+.2f}, {c[1]:+.2f}, {c[2]:+.2f})  {walked}")
    past = [t for t in schedule.times if t >= played.steps * dt]
    if past:
        lines.append(f"  note: schedule entries at {past} s are past the run's {played.steps * dt:g} s (--steps)")
    return lines


def write_outputs(name: str, played: Played, out_dir: Path, video: bool) -> list[str]:
    """Write ``<name>.rrd`` (and ``<name>.mp4``) under ``out_dir``; the lines saying where and how to open them."""

    rrd = out_dir / f"{name}.rrd"
    viz.record(rrd, rollout=played.motion, rollout_command=played.commands)
    lines = [f"wrote {rrd.resolve()}", f"  {viz.open_hint(rrd)}"]
    if video:
        mp4 = out_dir / f"{name}.mp4"
        try:
            write_mp4(played.motion, mp4)
        except MotionkitError:
            raise
        except Exception as e:  # noqa: BLE001 - no offscreen GL (EGL/OSMesa) here: say so in one line
            raise GadError(f"{mp4}: cannot render the video ({type(e).__name__}: {e}); the .rrd was written") from None
        lines += [
            f"wrote {mp4.resolve()} ({played.motion.num_frames} frames at {played.motion.fps:g} fps)",
            "  open with any video player",
        ]
    return lines
