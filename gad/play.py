"""``python -m gad.play``: one policy walking at a command (or a schedule of commands), as a Rerun recording and a video.

    python -m gad.play checkpoints/teacher_h1.pt --command 1.0,0,0
    python -m gad.play runs/gad/last.pt --schedule turns.json --steps 1000 --video

A schedule is a JSON list of {"t": seconds, "command": [vx, vy, wz]}: from each entry's time on, its
command (before the first entry, --command). One env, no pushes, the policy's mean action; the episode
stops early if the robot falls. Prints the walked forward speed (heading frame) overall and per schedule
segment, the survival, and each written file with how to open it. User errors (bad command or schedule,
missing or foreign checkpoint) are one line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from gad.argtypes import add_version, positive_int, run_command


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``python -m gad.play``."""
    p = argparse.ArgumentParser(
        prog="python -m gad.play", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_version(p)
    p.add_argument("checkpoint", help="a teacher or student checkpoint")
    p.add_argument("--command", default="1.0,0,0", help="vx,vy,wz (m/s, m/s, rad/s; default %(default)s)")
    p.add_argument("--schedule", default=None, help='JSON list of {"t": seconds, "command": [vx, vy, wz]}')
    p.add_argument("--steps", type=positive_int, default=500, help="control steps at 50 Hz (default %(default)s)")
    p.add_argument("--seed", type=int, default=7, help="env seed (default %(default)s)")
    p.add_argument("--out", default="play", help="output folder (default %(default)s)")
    p.add_argument("--video", action="store_true", help="also an mp4 of MuJoCo offscreen renders")
    return p


def main(argv: list[str] | None = None) -> int:
    p = build_parser()
    return run_command(run, p.parse_args(argv))


def run(a: argparse.Namespace) -> None:
    from gad.policy import load_policy
    from gad.views.playback import Schedule, load_schedule, parse_command, play, summary, write_outputs

    command = parse_command(a.command)
    schedule = load_schedule(a.schedule, command) if a.schedule else Schedule.constant(command)
    policy = load_policy(a.checkpoint)
    played = play(policy, schedule, a.steps, a.seed)
    for line in summary(policy.name, played, schedule):
        print(line, flush=True)
    for line in write_outputs(policy.name, played, Path(a.out), a.video):
        print(line, flush=True)


if __name__ == "__main__":
    raise SystemExit(main())
