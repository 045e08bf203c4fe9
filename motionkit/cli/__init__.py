"""``motionkit`` command line: thin commands over the pipeline stages.

Heavy imports (mujoco, mink, placo, rerun) happen inside the commands so that
``motionkit --help`` is fast. User errors are one line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import sys

from motionkit.errors import MotionkitError


def build_parser() -> argparse.ArgumentParser:
    from motionkit.cli import data, media, source
    from motionkit.cli.argtypes import version

    p = argparse.ArgumentParser(
        prog="motionkit", description="Human mocap to clean, versioned humanoid (Unitree H1) training data."
    )
    p.add_argument("--version", action="version", version=f"motionkit {version()}")
    sub = p.add_subparsers(dest="cmd", required=True)
    for group in (source, data, media):
        group.add_parsers(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.fn(args))
    except MotionkitError as exc:
        print(f"motionkit: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file the user named that cannot be read or written
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"motionkit: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
