"""A policy walking at a style's command beside that style's clip: a Rerun recording and a PNG filmstrip.

    python -m gad.showcase CHECKPOINT --dataset ID --style slow --out docs/showcase

The command is the clip's mean forward speed (clipped to the paper's distillation range), lateral
and yaw commands zero; the rollout is one evaluation episode without pushes.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from gad.argtypes import add_version, positive_int, run_command


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``python -m gad.showcase``."""
    p = argparse.ArgumentParser(
        prog="python -m gad.showcase", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_version(p)
    p.add_argument("checkpoint", help="a student (or teacher) checkpoint")
    p.add_argument("--dataset", required=True, help="motionkit dataset id or folder")
    p.add_argument("--style", action="append", help="style(s); default: every style of the dataset")
    p.add_argument("--out", default="showcase", help="output folder (default %(default)s)")
    p.add_argument("--steps", type=positive_int, default=500, help="control steps per style at 50 Hz (default %(default)s)")
    return p


def main(argv: list[str] | None = None) -> int:
    p = build_parser()
    return run_command(run, p.parse_args(argv))


def run(a: argparse.Namespace) -> None:
    from gad.policy import load_policy
    from gad.views.showcase import clip_style, style_showcase
    from motionkit.data.dataset import load_dataset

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
