"""``python -m gad.compare``: the paper's comparison tables from a set of checkpoints.

    python -m gad.compare runs/teacher/last.pt runs/dagger/last.pt runs/gad-sd/last.pt runs/gad/last.pt

Prints the distillation table (Teacher, DAgger, GAD-SD) and the comparison table
(SD-Motion, SD-Full, DAgger+Style, GAD) for whichever methods are given.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from gad.env.commands import LOCO_COMMANDS
from gad.evaluate import HEADER, evaluate_policy
from gad.policy import load_policy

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


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m gad.compare", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("checkpoints", nargs="+")
    p.add_argument("--episodes", type=int, default=32)
    p.add_argument("--seed", type=int, default=12345)
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    results = {}
    for c in a.checkpoints:
        pol = load_policy(c)
        key = pol.name
        r, _ = evaluate_policy(pol, a.episodes, a.seed, LOCO_COMMANDS)
        results[key] = r
    for title, rows in (
        ("Distillation (paper Table distill)", DISTILL_ROWS),
        ("Comparison (paper Table comparison)", COMPARE_ROWS),
    ):
        have = [k for k in rows if k in results]
        if not have:
            continue
        print(f"\n{title}: {a.episodes} episodes, seed {a.seed}")
        print(HEADER)
        for k in have:
            print(results[k].row(NAMES[k]))
    if a.json:
        Path(a.json).write_text(json.dumps({k: r.__dict__ for k, r in results.items()}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
