"""The paper's comparison tables as data: which methods form each table, their display names, the paper's
reported values (:data:`PAPER_RESULTS`), and the style columns the paper does not have (:func:`style_columns`).
``python -m gad.compare`` prints them.
"""

from __future__ import annotations

import numpy as np

from gad.checkpoint import PRETRAINED_TEACHER, resolve_teacher
from gad.metrics.style_report import report_rows, style_reports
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


def style_columns(
    paths: dict[str, str], dataset: str, clips: tuple[str, ...], envs: int = 8, steps: int = 300
) -> dict[str, dict[str, float]]:
    """Method -> mean style FD and mean G over ``clips``, the smallest G of any style (``g_min``) and how many styles'
    rollouts are nearest their own clips (``own``); 3 seeds x ``envs`` envs x ``steps`` steps per style."""

    pols = dict(paths)
    if "teacher" not in pols:
        first = next(iter(pols.values()))
        pols["teacher"] = resolve_teacher(load_policy(first).meta.get("teacher", str(PRETRAINED_TEACHER)))
    reports = style_reports(pols, dataset, clips, (12345, 1, 2), envs, steps, min(50, steps // 2)).reports
    rows = report_rows(reports, "teacher")
    out = {}
    for k in paths:
        mine = [r for r in rows if r["policy"] == k]
        g = [r["g"] for r in mine]
        own = sum(r["nearest"] == r["style"] for r in mine)
        out[k] = {"fd": float(np.mean([r["fd"] for r in mine])), "g": float(np.mean(g)), "g_min": float(min(g)), "own": own}
    return out
