"""Figures of runs and tables: learning curves from run logs, the paper-table comparison as bars, the style
trade-off over dataset weights (``python -m gad.plots`` draws them).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from gad.rl.logger import read_log
from motionkit.views.plots import pyplot, save_figure, style_colour

CURVES = (
    ("ep_rew_tracking_lin_vel", "linear tracking (training reading, per s of episode)"),
    ("ep_rew_tracking_ang_vel", "angular tracking (training reading)"),
    ("ep_length", "episode length (steps)"),
)
METRICS = (
    ("lin_track", "Linear tracking ↑"),
    ("ang_track", "Angular tracking ↑"),
    ("survival", "Survival (of 1000) ↑"),
    ("energy", "Energy ↓"),
)


def _smooth(y: np.ndarray, k: int = 20) -> np.ndarray:
    """Moving average ignoring NaN (iterations without finished episodes)."""
    ok = np.isfinite(y)
    if ok.sum() < 2:
        return y
    k = max(1, min(k, len(y)))  # np.convolve's "same" output has the longer input's length
    x = np.where(ok, y, 0.0)
    num = np.convolve(x, np.ones(k), "same")
    den = np.convolve(ok.astype(float), np.ones(k), "same")
    return np.where(den > 0, num / np.maximum(den, 1e-9), np.nan)


def learning_curves(runs: dict[str, str | Path], path: str | Path) -> Path:
    """Tracking and episode length vs environment steps for each run (``{label: run folder or log.csv}``)."""

    plt = pyplot()
    fig, axes = plt.subplots(1, len(CURVES), figsize=(5 * len(CURVES), 4))
    for label, run in runs.items():
        p = Path(run)
        log = read_log(p / "log.csv" if p.is_dir() else p)
        steps = np.asarray(log["steps"]) / 1e6
        for ax, (key, _) in zip(axes, CURVES, strict=True):
            if key in log:
                ax.plot(steps, _smooth(np.asarray(log[key])), label=label)
    for ax, (_, title) in zip(axes, CURVES, strict=True):
        ax.set_xlabel("environment steps (millions)")
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path)


def comparison_bars(
    results: dict[str, dict[str, float]], path: str | Path, paper: dict[str, dict[str, float]] | None = None
) -> Path:
    """The paper's metrics as grouped bars per method (``results[method][metric]``), paper values hatched."""

    plt = pyplot()
    methods = list(results)
    fig, axes = plt.subplots(1, len(METRICS), figsize=(4 * len(METRICS), 4))
    x = np.arange(len(methods))
    for ax, (key, title) in zip(axes, METRICS, strict=True):
        w = 0.4 if paper else 0.7
        ax.bar(x - (w / 2 if paper else 0), [results[m].get(key, np.nan) for m in methods], w, label="this project")
        if paper:
            ax.bar(x + w / 2, [paper.get(m, {}).get(key, np.nan) for m in methods], w, hatch="//", alpha=0.6, label="paper")
        ax.set_xticks(x, methods, rotation=30, ha="right", fontsize=8)
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3, axis="y")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path)


def _lin_tracks(evs: str) -> list[float]:
    """Linear tracking of each ``gad.evaluate --json`` file in the comma-separated ``evs``."""
    return [next(iter(json.loads(Path(ev).read_text()).values()))["lin_track"] for ev in evs.split(",")]


def tradeoff_points(specs: list[str], teacher_evals: str | None = None) -> list[dict]:
    """``W:EVAL_JSON[,EVAL_JSON...]:STYLE_JSON`` (``gad.evaluate --json`` files, e.g. one per evaluation seed, and
    a ``gad.style_gap --json`` file of one student trained at dataset weight W) -> points with the weight, linear
    tracking (the mean over the evaluation files; with ``teacher_evals``, comma-separated evaluations of the
    teacher on the same seeds, that mean over the teacher's) and G per style of that student. Several students
    may share a weight (training seeds); the plot averages them."""
    teacher = float(np.mean(_lin_tracks(teacher_evals))) if teacher_evals else None
    out = []
    for spec in specs:
        w, evs, st = spec.split(":", 2)
        lin = float(np.mean(_lin_tracks(evs)))
        rows = [r for r in json.loads(Path(st).read_text())["rows"] if "g" in r and not r["policy"].startswith("teacher")]
        out.append(
            {
                "w_dataset": float(w),
                "lin_track": lin / teacher if teacher else lin,
                "relative": teacher is not None,
                "g": {r["style"]: float(r["g"]) for r in rows},
            }
        )
    return sorted(out, key=lambda p: p["w_dataset"])


def _by_weight(points: list[dict]) -> list[dict]:
    """Points that share a dataset weight averaged into one (G per style and tracking)."""
    out = []
    for w in sorted({p["w_dataset"] for p in points}):
        group = [p for p in points if p["w_dataset"] == w]
        styles = group[0]["g"]
        g = {s: float(np.mean([p["g"].get(s, np.nan) for p in group])) for s in styles}
        out.append({"w_dataset": w, "lin_track": float(np.mean([p["lin_track"] for p in group])), "g": g, "n": len(group)})
    return out


def tradeoff_plot(points: list[dict], path: str | Path) -> Path:
    """The paper's trade-off: gap closed G per style and linear tracking against the dataset weight (students
    at one weight averaged, each also drawn as a small dot)."""

    plt = pyplot()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.6))
    mean = _by_weight(points)
    w = [p["w_dataset"] for p in mean]
    for style in points[0]["g"]:
        a1.plot(w, [p["g"].get(style, np.nan) for p in mean], "o-", label=style, color=style_colour(style))
        a1.plot(
            [p["w_dataset"] for p in points], [p["g"].get(style, np.nan) for p in points], ".", ms=3, color=style_colour(style)
        )
    a1.plot(w, [np.nanmean(list(p["g"].values())) for p in mean], "k--", label="mean")
    a1.axhline(0.0, color="grey", lw=0.8)
    a1.set(xlabel="w_dataset", ylabel="G (gap closed vs teacher)", title="style")
    a1.legend(fontsize=8)
    a2.plot(w, [p["lin_track"] for p in mean], "o-")
    a2.plot([p["w_dataset"] for p in points], [p["lin_track"] for p in points], ".", ms=4, color="grey")
    relative = bool(points[0].get("relative"))
    ylabel = "linear tracking x teacher" if relative else "linear tracking (mean over evaluations)"
    a2.set(xlabel="w_dataset", ylabel=ylabel, title="tracking")
    for ax in (a1, a2):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path)
