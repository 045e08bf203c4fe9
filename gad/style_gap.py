"""``python -m gad.style_gap``: how far policies walk from a dataset's style clips (:mod:`gad.metrics.style_report`).

    python -m gad.style_gap runs/gad/last.pt --dataset ID [--terms 6] [--features] [--json rows.json]

Rolls each policy at each style's command and prints the style metric of :mod:`gad.metrics.style_metric`
(Frechet distance to the clips, gap closed against the teacher, nearest style, arm posture, gait
amplitudes and steps per second) and the distance to every style's clips; ``--terms N`` adds the N largest
per-dimension terms of the distance to the own style's clips and to the nearest style's (what makes a style
read as another); ``--features`` adds the per-feature gaps of the AMP states and their linear separability.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from gad.argtypes import add_version, non_negative_int, positive_int
from gad.errors import GadError
from gad.metrics.style_metric import dimension_terms, gait_summary, standardiser
from motionkit.errors import MotionkitError
from motionkit.io_utils import atomic_write_text

Array = NDArray[np.float64]


def print_rows(rows: list[dict], frames: dict[str, Array], clip_rates: dict[str, float]) -> None:
    """The style metric per policy and style, below each style's clip gait (``clip_rates``: the clips' steps per s)."""
    gait_keys = [k for k in rows[0] if k.startswith(("mean ", "range ", "steps "))]
    short = [k.replace("mean ", "").replace("range ", "rng ").replace("shoulder", "sh").replace("_", " ") for k in gait_keys]
    print(f"{'policy':14s} {'style':7s} {'vx':>6s} {'FD':>7s} {'mean':>7s} {'cov':>7s} {'G':>6s} {'G_cov':>6s} {'nearest':8s} "
          + " ".join(f"{k[:11]:>11s}" for k in short))  # fmt: skip
    for style, f in frames.items():
        g = {**gait_summary(f), "steps per s": clip_rates.get(style, float("nan"))}
        print(f"{'clips':14s} {style:7s} {'':>6s} {'':>7s} {'':>7s} {'':>7s} {'':>6s} {'':>6s} {'':8s} "
              + " ".join(f"{g[k]:+11.3f}" for k in gait_keys))  # fmt: skip
    nan = float("nan")
    for r in rows:
        print(f"{r['policy'][:14]:14s} {r['style']:7s} {r['command_vx']:+6.2f} {r['fd']:7.2f} {r['fd_mean']:7.2f} "
              f"{r['fd_cov']:7.2f} {r.get('g', nan):+6.2f} {r.get('g_cov', nan):+6.2f} {r['nearest']:8s} "
              + " ".join(f"{r[k]:+11.3f}" for k in gait_keys))  # fmt: skip


def print_distances(rows: list[dict], styles: tuple[str, ...]) -> None:
    """Each policy and command's FD to every style's clips, the nearest marked with a *."""
    print("FD to each style's clips (* nearest)")
    print(f"{'policy':14s} {'command':8s} " + " ".join(f"{c:>9s}" for c in styles))
    for r in rows:
        cells = (f"{r['fd_by_style'][c]:8.1f}{'*' if c == r['nearest'] else ' '}" for c in styles)
        print(f"{r['policy'][:14]:14s} {r['style']:8s} " + " ".join(cells))


def print_terms(reports: list, frames: dict[str, Array], top: int) -> list[dict]:
    """The ``top`` largest per-dimension terms of each policy and command's FD to its own style's clips and, where
    another is nearer, to the nearest's: standardised mean^2 + spread^2, with the policy's and the clips' means."""
    std = standardiser(list(frames.values()))
    out = []
    for rep in reports:
        for sc in rep.scores:
            for c in dict.fromkeys((sc.style, sc.nearest)):
                terms = dimension_terms(sc.frame_mean, sc.frame_std, frames[c], *std)[:top]
                print(f"{rep.name} at the {sc.style} command against {c}'s clips (FD {sc.fd_by_style[c]:.1f}): "
                      + ", ".join(f"{t.name} {t.mean:.1f}+{t.spread:.1f} ({t.policy_mean:+.3f} vs {t.clips_mean:+.3f})" for t in terms))  # fmt: skip
                out.append({"policy": rep.name, "style": sc.style, "clips": c, "terms": [asdict(t) for t in terms]})
    return out


def print_feature_gaps(real: Array, fake: Array, top: int) -> dict:
    """The ``top`` largest per-feature gaps and the linear separability of mocap and policy states."""
    from gad.metrics.style_report import feature_gaps, separability

    gaps, sep = feature_gaps(real, fake), separability(real, fake)
    print(f"{len(real)} mocap states, {len(fake)} policy states")
    print(f"{'feature':36s} {'effect':>7s} {'mocap':>15s} {'policy':>15s}")
    for g in gaps[:top]:
        print(f"{g.name:36s} {g.effect:+7.2f} {g.real_mean:+7.3f}±{g.real_std:.3f} {g.fake_mean:+7.3f}±{g.fake_std:.3f}")
    print("linear separability (held-out balanced accuracy; 0.5 = none):")
    print("  " + "  ".join(f"{k} {v:.3f}" for k, v in sep.items()))
    return {"gaps": [asdict(g) for g in gaps], "separability": sep}


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``python -m gad.style_gap``."""
    p = argparse.ArgumentParser(prog="python -m gad.style_gap", description=__doc__.split("\n\n")[0])
    add_version(p)
    p.add_argument("policies", nargs="+", help="teacher or student checkpoints")
    p.add_argument("--dataset", required=True, help="motionkit dataset id or folder")
    p.add_argument("--clips", default="slow,medium,fast,back", help="styles to compare against")
    p.add_argument("--teacher", default=None, help="baseline of G (default: the first student's teacher)")
    p.add_argument("--seeds", default="12345,1,2", help="evaluation seeds of the style rollouts")
    p.add_argument("--envs", type=positive_int, default=8, help="envs per seed and style")
    p.add_argument("--steps", type=positive_int, default=300, help="policy steps per env")
    p.add_argument("--skip", type=non_negative_int, default=50, help="steps after reset left out (50 = 1 s)")
    p.add_argument("--features", action="store_true", help="also the per-feature gaps and linear separability")
    p.add_argument(
        "--clip-posture",
        action="store_true",
        help="roll policies without a style posture with the clips' upper-body posture (the untrained mechanism alone)",
    )
    p.add_argument("--top", type=positive_int, default=12, help="features listed with --features")
    p.add_argument("--terms", type=non_negative_int, default=0, help="per-dimension terms listed per policy and command")
    p.add_argument("--json", default=None, help="write the rows here")
    return p


def main(argv: list[str] | None = None) -> int:
    p = build_parser()
    a = p.parse_args(argv)
    from gad.checkpoint import resolve_teacher
    from gad.metrics.style_report import clip_step_rates, policy_states, report_rows, style_reports
    from gad.policy import load_policy
    from motionkit.data.dataset import load_dataset

    if a.steps <= a.skip:
        p.error(f"--steps {a.steps} must exceed --skip {a.skip}")
    clips = tuple(a.clips.split(","))
    try:
        seeds = tuple(int(x) for x in a.seeds.split(","))
        pols = {f"{load_policy(c).name}:{i}": c for i, c in enumerate(a.policies)}
        teacher = a.teacher or next(
            (load_policy(c).meta.get("teacher") for c in a.policies if load_policy(c).kind == "student"), None
        )
        baseline = next((n for n, c in pols.items() if load_policy(c).kind == "teacher"), None)
        if baseline is None and teacher:
            pols = {"teacher": resolve_teacher(teacher), **pols}
            baseline = "teacher"
        named = {("teacher+posture" if a.clip_posture and n == baseline else n): c for n, c in pols.items()}
        run = style_reports(named, a.dataset, clips, seeds, a.envs, a.steps, a.skip, a.clip_posture)
        reports, frames = run.reports, run.frames
        if a.clip_posture and baseline is not None:  # G against the plain teacher
            reports += style_reports({baseline: pols[baseline]}, a.dataset, clips, seeds, a.envs, a.steps, a.skip).reports
        rates = clip_step_rates(load_dataset(a.dataset), clips)
        out: dict = {"rows": report_rows(reports, baseline), "clip_steps_per_s": rates}
        print_rows(out["rows"], frames, rates)
        print_distances(out["rows"], clips)
        if a.terms:
            out["terms"] = print_terms(reports, frames, a.terms)
        if a.features:
            for c in a.policies:
                states = policy_states(c, a.dataset, clips, a.envs, a.steps, a.skip, seeds[0])
                out.setdefault("features", {})[c] = print_feature_gaps(*states, a.top)
    except (GadError, MotionkitError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if a.json:
        atomic_write_text(Path(a.json), json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
