"""``python -m gad.evaluate``: the paper's metrics (:mod:`gad.metrics.evaluation`) for teacher and student checkpoints.

python -m gad.evaluate checkpoints/teacher_h1.pt runs/gad/last.pt --seed 12345 --json eval.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from gad.argtypes import add_version, positive_int, run_command
from motionkit.io_utils import atomic_write_text


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``python -m gad.evaluate``."""
    p = argparse.ArgumentParser(prog="python -m gad.evaluate", description="Evaluate checkpoints with the paper's metrics.")
    add_version(p)
    p.add_argument("checkpoints", nargs="+", help="teacher or student checkpoints")
    p.add_argument("--episodes", type=positive_int, default=32, help="episodes per checkpoint (default %(default)s)")
    p.add_argument("--seed", type=int, default=12345, help="evaluation seed (default %(default)s)")
    p.add_argument(
        "--commands", default="distill", choices=("teacher", "distill", "styleloco"), help="command ranges (default %(default)s)"
    )
    p.add_argument("--json", default=None, help="write results here")
    return p


def main(argv: list[str] | None = None) -> int:
    p = build_parser()
    return run_command(run, p.parse_args(argv))


def run(a: argparse.Namespace) -> None:
    from gad.env.commands import PAPER_COMMANDS
    from gad.metrics.evaluation import HEADER, evaluate_policy
    from gad.policy import load_policy

    rng = PAPER_COMMANDS[a.commands]
    policies = [(c, load_policy(c)) for c in a.checkpoints]  # every checkpoint checked before the first evaluation
    print(HEADER)
    out = {}
    for c, pol in policies:
        r, _ = evaluate_policy(pol, a.episodes, a.seed, rng)
        name = pol.name if pol.kind == "student" else "Teacher"
        print(r.row(name), flush=True)
        out[c] = {"name": name, **r.__dict__}
    if a.json:
        atomic_write_text(Path(a.json), json.dumps(out, indent=1))


if __name__ == "__main__":
    raise SystemExit(main())
