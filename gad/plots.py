"""Training plots: learning curves from run logs and the paper-table comparison as bars.

python -m gad.plots curves runs/teacher runs/gad runs/dagger --out docs/images/learning_curves.png
python -m gad.plots compare results.json --out docs/images/comparison.png
python -m gad.plots tradeoff 0:eval0.json:style0.json 1:eval1.json:style1.json --out docs/images/style_tradeoff.png
    [--teacher teacher_eval0.json,teacher_eval1.json]        (tracking as a multiple of the teacher's)
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from gad.argtypes import add_version, run_command
from gad.errors import GadError


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``python -m gad.plots``."""
    p = argparse.ArgumentParser(
        prog="python -m gad.plots", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_version(p)
    sub = p.add_subparsers(dest="what", required=True)
    c = sub.add_parser("curves", help="learning curves of run folders")
    c.add_argument("runs", nargs="+", help="run folders (label = folder name) or LABEL=FOLDER")
    c.add_argument("--out", required=True, help="PNG to write")
    b = sub.add_parser("compare", help="bars of a gad.compare --json file")
    b.add_argument("results", help="a gad.compare --json file")
    b.add_argument("--out", required=True, help="PNG to write")
    b.add_argument("--no-paper", action="store_true", help="leave out the paper's reported values")
    t = sub.add_parser("tradeoff", help="G per style and linear tracking against the dataset weight")
    t.add_argument("points", nargs="+", help="W:EVAL_JSON[,EVAL_JSON...]:STYLE_JSON per student (evaluations averaged)")
    t.add_argument("--teacher", default=None, help="EVAL_JSON[,EVAL_JSON...] of the teacher: tracking as x teacher")
    t.add_argument("--out", required=True, help="PNG to write")
    return p


def main(argv: list[str] | None = None) -> int:
    p = build_parser()
    return run_command(run, p.parse_args(argv))


def run(a: argparse.Namespace) -> None:
    from gad.views.figures import comparison_bars, learning_curves, tradeoff_plot, tradeoff_points

    try:
        if a.what == "curves":
            runs = dict(r.split("=", 1) if "=" in r else (Path(r).name, r) for r in a.runs)
            print(f"wrote {learning_curves(runs, a.out)}")
        elif a.what == "tradeoff":
            print(f"wrote {tradeoff_plot(tradeoff_points(a.points, a.teacher), a.out)}")
        else:
            from gad.metrics.comparison import PAPER_RESULTS  # its module rolls policies: imported only here

            paper = None if a.no_paper else PAPER_RESULTS
            print(f"wrote {comparison_bars(json.loads(Path(a.results).read_text()), a.out, paper)}")
    except OSError as e:
        raise GadError(f"{e.filename or a.out}: {e.strerror}") from None
    except json.JSONDecodeError as e:
        raise GadError(f"not JSON ({e.msg}, line {e.lineno})") from None
    except (KeyError, ValueError, TypeError, StopIteration) as e:
        raise GadError(f"an input is not what `gad.plots {a.what}` reads ({type(e).__name__}: {e})") from None


if __name__ == "__main__":
    raise SystemExit(main())
