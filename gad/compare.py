"""``python -m gad.compare``: the paper's comparison tables from a set of checkpoints.

    python -m gad.compare runs/teacher/last.pt runs/dagger/last.pt runs/gad-sd/last.pt runs/gad/last.pt

Prints the distillation table (Teacher, DAgger, GAD-SD) and the comparison table
(SD-Motion, SD-Full, DAgger+Style, GAD) for whichever methods are given. With ``--dataset ID`` the
tables get style columns (:mod:`gad.metrics.style_metric`, which the paper does not have): the Frechet
distance to each style's clips at that style's command, mean over styles, and the gap closed G
against the teacher (the teacher given, else the students' own).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from gad.checkpoint import PRETRAINED_TEACHER, resolve_teacher
from gad.env.commands import LOCO_COMMANDS
from gad.evaluate import HEADER, evaluate_policy
from gad.policy import load_policy
from gad.style_gap import report_rows, style_reports

DISTILL_ROWS = ("teacher", "dagger", "gad-sd")
COMPARE_ROWS = ("sd-motion", "sd-full", "dagger-style", "gad")
NAMES = {
    "teacher": "Teacher",
    "dagger": "DAgger",
    "gad-sd": "GAD-SD",
    "sd-motion": "SD-Motion",
    "sd-full": "SD-Full",
    "dagger-style": "DAgger+Style",
    "gad": "GAD (ours)",
}

PAPER_RESULTS: dict[str, dict[str, float]] = {
    "teacher": {"lin_track": 7.403, "ang_track": 2.824, "survival": 925.9},
    "dagger": {"lin_track": 3.744, "ang_track": 2.516, "survival": 506.6},
    "gad-sd": {"lin_track": 5.679, "ang_track": 2.653, "survival": 860.3},
    "sd-motion": {"lin_track": 4.229, "ang_track": 2.249, "survival": 813.2, "energy": 0.065},
    "sd-full": {"lin_track": 4.665, "ang_track": 2.413, "survival": 824.1, "energy": 0.093},
    "dagger-style": {"lin_track": 5.059, "ang_track": 2.384, "survival": 826.9, "energy": 0.079},
    "gad": {"lin_track": 5.485, "ang_track": 2.644, "survival": 846.5, "energy": 0.081},
}
"""The values the paper reports (Tables distill and comparison; the distillation table has no energy)."""


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``python -m gad.compare``."""
    p = argparse.ArgumentParser(
        prog="python -m gad.compare", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("checkpoints", nargs="+", help="teacher and student checkpoints (the first is the teacher)")
    p.add_argument("--episodes", type=int, default=32, help="episodes per checkpoint (default %(default)s)")
    p.add_argument("--seed", type=int, default=12345, help="evaluation seed (default %(default)s)")
    p.add_argument("--json", default=None, help="also write the table as JSON here")
    p.add_argument("--dataset", default=None, help="add style columns against this motionkit dataset's clips")
    p.add_argument("--clips", default="slow,medium,fast,back", help="styles of the style columns")
    p.add_argument("--style-envs", type=int, default=8, help="envs per seed and style of the style columns")
    p.add_argument("--style-steps", type=int, default=300, help="steps per env of the style columns")
    return p


def main(argv: list[str] | None = None) -> int:
    p = build_parser()
    a = p.parse_args(argv)
    results = {}
    paths = {}
    for c in a.checkpoints:
        pol = load_policy(c)
        key = pol.name
        r, _ = evaluate_policy(pol, a.episodes, a.seed, LOCO_COMMANDS)
        results[key] = r
        paths[key] = c
    style = style_columns(paths, a.dataset, tuple(a.clips.split(",")), a.style_envs, a.style_steps) if a.dataset else {}
    for title, rows in (
        ("Distillation (paper Table distill)", DISTILL_ROWS),
        ("Comparison (paper Table comparison)", COMPARE_ROWS),
    ):
        have = [k for k in rows if k in results]
        if not have:
            continue
        print(f"\n{title}: {a.episodes} episodes, seed {a.seed}")
        print(HEADER + (f" {'StyleFD':>8s} {'StyleG':>7s}" if style else ""))
        for k in have:
            extra = f" {style[k]['fd']:8.2f} {style[k]['g']:+7.2f}" if k in style else ""
            print(results[k].row(NAMES[k]) + extra)
    if a.json:
        Path(a.json).write_text(json.dumps({k: {**r.__dict__, **style.get(k, {})} for k, r in results.items()}, indent=1))
    return 0


def style_columns(
    paths: dict[str, str], dataset: str, clips: tuple[str, ...], envs: int = 8, steps: int = 300
) -> dict[str, dict[str, float]]:
    """Method -> mean style FD and mean G over ``clips`` (3 seeds x ``envs`` envs x ``steps`` steps per style)."""
    import numpy as np

    pols = dict(paths)
    if "teacher" not in pols:
        first = next(iter(pols.values()))
        pols["teacher"] = resolve_teacher(load_policy(first).meta.get("teacher", str(PRETRAINED_TEACHER)))
    reports, _, _ = style_reports(pols, dataset, clips, (12345, 1, 2), envs, steps, min(50, steps // 2))
    rows = report_rows(reports, "teacher")
    out = {}
    for k in paths:
        mine = [r for r in rows if r["policy"] == k]
        out[k] = {"fd": float(np.mean([r["fd"] for r in mine])), "g": float(np.mean([r["g"] for r in mine]))}
    return out


if __name__ == "__main__":
    raise SystemExit(main())
