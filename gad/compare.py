"""``python -m gad.compare``: the paper's comparison tables from a set of checkpoints.

    python -m gad.compare runs/teacher/last.pt runs/dagger/last.pt runs/gad-sd/last.pt runs/gad/last.pt

Prints the distillation table (Teacher, DAgger, GAD-SD) and the comparison table
(SD-Motion, SD-Full, DAgger+Style, GAD) for whichever methods are given. With ``--dataset ID`` the
tables get style columns (:mod:`gad.metrics.style_metric`, which the paper does not have): the Frechet
distance to each style's clips at that style's command, mean over styles, the gap closed G against the
teacher (the teacher given, else the students' own), mean and smallest over styles, and how many styles'
rollouts are nearest their own clips.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from gad.argtypes import add_version, positive_int, run_command
from motionkit.io_utils import atomic_write_text


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``python -m gad.compare``."""
    p = argparse.ArgumentParser(
        prog="python -m gad.compare", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_version(p)
    p.add_argument("checkpoints", nargs="+", help="teacher and student checkpoints (the first is the teacher)")
    p.add_argument("--episodes", type=positive_int, default=32, help="episodes per checkpoint (default %(default)s)")
    p.add_argument("--seed", type=int, default=12345, help="evaluation seed (default %(default)s)")
    p.add_argument("--json", default=None, help="also write the table as JSON here")
    p.add_argument("--dataset", default=None, help="add style columns against this motionkit dataset's clips")
    p.add_argument("--clips", default="slow,medium,fast,back", help="styles of the style columns")
    p.add_argument("--style-envs", type=positive_int, default=8, help="envs per seed and style of the style columns")
    p.add_argument("--style-steps", type=positive_int, default=300, help="steps per env of the style columns")
    return p


def main(argv: list[str] | None = None) -> int:
    p = build_parser()
    return run_command(run, p.parse_args(argv))


def run(a: argparse.Namespace) -> None:
    from gad.env.commands import LOCO_COMMANDS
    from gad.metrics.comparison import COMPARE_ROWS, DISTILL_ROWS, NAMES, style_columns
    from gad.metrics.evaluation import HEADER, evaluate_policy
    from gad.policy import load_policy

    results: dict = {}
    paths: dict[str, str] = {}
    method: dict[str, str] = {}  # row key -> its method (several checkpoints of one method get one row each)
    label: dict[str, str] = {}  # row key -> the name printed
    for c in a.checkpoints:
        pol = load_policy(c)
        key = row_key(pol.name, c, results)
        r, _ = evaluate_policy(pol, a.episodes, a.seed, LOCO_COMMANDS)
        results[key], paths[key], method[key] = r, c, pol.name
        label[key] = NAMES[pol.name] + ("" if key == pol.name else f" {key.split('@', 1)[1]}")
    style = style_columns(paths, a.dataset, tuple(a.clips.split(",")), a.style_envs, a.style_steps) if a.dataset else {}
    for title, rows in (
        ("Distillation (paper Table distill)", DISTILL_ROWS),
        ("Comparison (paper Table comparison)", COMPARE_ROWS),
    ):
        have = [k for m in rows for k in results if method[k] == m]
        if not have:
            continue
        print(f"\n{title}: {a.episodes} episodes, seed {a.seed}")
        print(HEADER + (f" {'StyleFD':>8s} {'StyleG':>7s} {'G min':>6s} {'own':>5s}" if style else ""))
        n = len(a.clips.split(","))
        for k in have:
            s = style.get(k)
            extra = f" {s['fd']:8.2f} {s['g']:+7.2f} {s['g_min']:+6.2f} {s['own']:>3d}/{n}" if s else ""
            print(results[k].row(label[k]) + extra)
    if a.json:
        atomic_write_text(Path(a.json), json.dumps({k: {**r.__dict__, **style.get(k, {})} for k, r in results.items()}, indent=1))


def row_key(name: str, path: str, taken: dict) -> str:
    """The table key of a checkpoint of method ``name``: the method itself, or ``name@<file stem>`` (then with its
    folder) when a checkpoint of that method is already in ``taken``."""
    if name not in taken:
        return name
    key = f"{name}@{Path(path).stem}"
    return key if key not in taken else f"{name}@{Path(path).parent.name}/{Path(path).stem}"


if __name__ == "__main__":
    raise SystemExit(main())
