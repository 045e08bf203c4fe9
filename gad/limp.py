"""The paper's limping figure on data the project makes itself: a walking teacher plus limping mocap.

    python -m gad.limp dataset --out processed/limp                 # synthetic limp walks -> H1 -> dataset
    python -m gad.limp train --out processed/limp --minutes 20      # a GAD student from the committed teacher
    python -m gad.limp measure checkpoints/limp_student.pt --dataset processed/limp/datasets/<id>

The limp (:mod:`motionkit.source.synthetic`, style ``limp``) has a stiff right knee and a shorter stance on that
side. :func:`measure` rolls a policy at the clips' command (three push-free 500-step episodes) and reports its left/right asymmetry (stance-time
ratio, knee flexion range ratio, :class:`gad.metrics.style_metric.Asymmetry`) beside the clips' and the teacher's;
``moved`` is how far the student went from the teacher's value towards the clips' (1 = all the way).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from gad.argtypes import add_version, positive_float, positive_int
from gad.errors import GadError
from motionkit.errors import MotionkitError
from motionkit.io_utils import atomic_write_text


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``python -m gad.limp``."""
    p = argparse.ArgumentParser(
        prog="python -m gad.limp", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_version(p)
    sub = p.add_subparsers(dest="cmd", required=True)
    d = sub.add_parser("dataset", help="make the synthetic limp dataset")
    d.add_argument("--out", default="processed/limp", help="folder of the synthetic takes and the dataset (default %(default)s)")
    t = sub.add_parser("train", help="train a GAD student on it from the committed teacher")
    t.add_argument("--out", default="processed/limp", help="folder made by `dataset` (default %(default)s)")
    t.add_argument("--minutes", type=positive_float, default=20.0, help="wall-clock training minutes (default %(default)s)")
    t.add_argument("--envs", type=positive_int, default=64, help="parallel envs (default %(default)s)")
    t.add_argument("--resume", default=None, help="continue this checkpoint for another --minutes")
    t.add_argument(
        "--stiff",
        default=None,
        help="comma-separated joints held at the clips' mean pose through the warm start, besides the arms' posture "
        "('' = none; default: the limp's stiff right knee)",
    )
    m = sub.add_parser("measure", help="asymmetry of a student beside its clips and its teacher")
    m.add_argument("student", help="the limp student checkpoint")
    m.add_argument("--dataset", required=True, help="the limp dataset (id or folder)")
    m.add_argument("--teacher", default=None, help="teacher checkpoint (default: the student's own)")
    m.add_argument("--json", default=None, help="also write the measures as JSON here")
    m.add_argument("--png", default=None, help="also the figure: clip, teacher and student filmstrips")
    return p


def main(argv: list[str] | None = None) -> int:
    p = build_parser()
    a = p.parse_args(argv)
    from gad.distill.limp import STIFF_JOINTS, figure, make_dataset, measure, train

    try:
        if a.cmd == "dataset":
            print(f"dataset {make_dataset(Path(a.out))}")
        elif a.cmd == "train":
            stiff = STIFF_JOINTS if a.stiff is None else tuple(j for j in a.stiff.split(",") if j)
            ds = make_dataset(Path(a.out))
            print(
                f"dataset {ds}; checkpoint {train(ds, Path(a.out) / 'runs' / 'gad', a.minutes, a.envs, resume=a.resume, stiff=stiff)}"
            )
        else:
            r = measure(a.student, a.dataset, a.teacher)
            print(f"at vx {r.command_vx:+.2f} m/s: {'':8s} stance ratio  knee range ratio  (left / right)")
            for name, x in (("clips", r.clips), ("teacher", r.teacher), ("student", r.student)):
                print(f"  {name:8s} {x.stance_ratio:20.3f} {x.knee_range_ratio:17.3f}")
            print(f"  moved    {r.moved('stance_ratio'):20.2f} {r.moved('knee_range_ratio'):17.2f}  (survival {r.survival:.0f})")
            if a.png:
                print(f"wrote {figure(a.student, a.dataset, a.png, a.teacher)}")
            if a.json:
                atomic_write_text(Path(a.json), json.dumps({"command_vx": r.command_vx, "survival": r.survival, **{
                    k: getattr(r, k).__dict__ for k in ("clips", "teacher", "student")}}, indent=1))  # fmt: skip
    except (GadError, MotionkitError, ValueError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
