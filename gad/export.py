"""``python -m gad.export``: a policy's deterministic actor as ONNX or TorchScript, and what a deployment feeds it.

    python -m gad.export runs/gad/last.pt                           (-> runs/gad/last.onnx + last.onnx.json)
    python -m gad.export checkpoints/teacher_h1.pt --format torchscript --out teacher.ts

The exported graph is the actor's mean action with its input normaliser inside: a (B, D) float32 actor
input -> (B, 19) action, the numbers :meth:`gad.policy.Policy.act` gives (batch size free). A student's
input is its observation history (oldest first, the current frame last), the current observation and the
command; a teacher's is the privileged observation, which only the simulator has.

Beside the exported file, ``<out>.json`` says what a deployment must feed and do: the input layout with
each channel's scale, the joint order, the action convention (PD targets around the default pose plus
the commanded style's posture offset), the PD gains and the control period.
User errors (missing or foreign checkpoint, unwritable output) are one line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from gad.argtypes import add_version
from gad.errors import GadError
from motionkit.errors import MotionkitError

EXPORT_FORMATS = ("onnx", "torchscript")
"""The ``--format`` choices (:data:`gad.deployment.FORMATS` gives each one's file suffix)."""


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``python -m gad.export``."""
    p = argparse.ArgumentParser(
        prog="python -m gad.export", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_version(p)
    p.add_argument("checkpoint", help="a teacher or student checkpoint")
    p.add_argument("--format", default="onnx", choices=EXPORT_FORMATS, help="default: %(default)s")
    p.add_argument("--out", default=None, help="exported file (default: beside the checkpoint, .onnx or .torchscript.pt)")
    return p


def main(argv: list[str] | None = None) -> int:
    p = build_parser()
    a = p.parse_args(argv)
    from gad.deployment import default_out, export_policy, input_layout
    from gad.policy import load_policy
    from motionkit.robot.h1 import NUM_JOINTS

    try:
        out = Path(a.out) if a.out else default_out(a.checkpoint, a.format)
        if out.resolve() == Path(a.checkpoint).resolve():
            raise GadError(f"{out}: the export would overwrite the checkpoint; pass another --out")
        policy = load_policy(a.checkpoint)
        model, meta = export_policy(policy, a.format, out, a.checkpoint)
    except (GadError, MotionkitError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {model} ({policy.name} actor: {input_layout(policy)['dim']} inputs -> {NUM_JOINTS} actions)")
    print(f"wrote {meta} (input layout, action convention)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
