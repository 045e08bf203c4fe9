"""Data commands: segment, dataset list / show / build."""

from __future__ import annotations

import argparse
import sys
import time

from motionkit.cli._common import ROOT_HELP, expand, positive
from motionkit.cli.argtypes import positive_float
from motionkit.errors import MotionkitError


def _ranges(ranges: dict[str, tuple[float, float]]) -> str:
    return "  ".join(f"{k} [{lo:+.2f}, {hi:+.2f}]" for k, (lo, hi) in ranges.items())


def cmd_segment(a: argparse.Namespace) -> int:
    import dataclasses

    from motionkit.data.dataset import build_dataset, read_inputs
    from motionkit.data.segment import BY_ALIASES, SegmentConfig, load_segment_config

    cfg = load_segment_config(a.config) if a.config else SegmentConfig()
    by = BY_ALIASES.get(a.by)
    if by is None:
        raise MotionkitError(f"--by must be one of {sorted(BY_ALIASES)}, got {a.by!r}")
    cfg = dataclasses.replace(cfg, by=by, locomotion_only=cfg.locomotion_only and not a.keep_all)
    files = expand(a.src, (".npz", ".csv", ".pkl"))
    if not files:
        raise MotionkitError(f"no motion files in {' '.join(a.src)}")
    t0 = time.perf_counter()
    workers = positive("--workers", a.workers)
    executor = a.executor or ("process" if workers > 1 else "local")
    inputs, failed = read_inputs(files, a.allow_pickle, executor, workers, a.address)
    for f, why in failed:
        print(f"FAILED {f}: {why}", file=sys.stderr)
    if not inputs:
        raise MotionkitError(f"none of the {len(files)} input file(s) could be read")
    res = build_dataset(inputs, cfg, root=a.root, feature_fps=a.fps, out=a.out)
    el = time.perf_counter() - t0
    frames = sum(i.motion.num_frames for i in inputs)
    print(res.summary_text)
    dropped = {n: r for n, r in res.manifest.get("non_locomotion", {}).items() if r["dropped_s"] > 0}
    for name, r in dropped.items():
        why = ", ".join(f"{k} {v:.1f} s" for k, v in r.items() if k != "dropped_s" and v > 0)
        print(f"non-locomotion left out of {name}: {r['dropped_s']:.1f} s ({why}); --keep-all keeps it")
    if res.manifest["overlaps"]:
        print(f"WARNING: styles with overlapping {by} ranges: {res.manifest['overlaps']}")
    print(
        f"dataset {res.dataset_id} {'written' if res.created else 'already up to date'} at {res.path} "
        f"({len(res.manifest['clips'])} clips from {len(inputs)} motions, {frames} frames, {frames / max(el, 1e-9):.0f} frames/s); "
        f"{len(failed)} input(s) failed"
    )
    return 1 if failed else 0


def cmd_dataset(a: argparse.Namespace) -> int:
    from motionkit.data.catalog import dataset_root, list_datasets
    from motionkit.data.dataset import load_dataset

    if a.action == "list":
        rows, broken = list_datasets(a.root)
        if not rows and not broken:
            print(f"no datasets under {dataset_root(a.root)}")
        for r in rows:
            styles = ", ".join(f"{k} {n}" for k, n in r["styles"].items() if n)
            print(f"{r['id']}  {r['inputs']} inputs  clips: {styles}  {r['path']}")
        for path, why in broken:
            print(f"BROKEN {path}: {why}", file=sys.stderr)
        return 1 if broken else 0
    if a.action == "build":
        return cmd_segment(a)
    ds = load_dataset(a.id, a.root)
    info = ds.info
    print(f"dataset {info.dataset_id} (schema {info.schema_version}, motionkit {info.motionkit_version}) at {ds.path}")
    print(
        f"features {info.amp_version} ({info.amp_dim} values) at {info.feature_fps:g} Hz; styles binned on {info.channel}; hashes verified"
    )
    for s, v in info.styles.items():
        print(f"  {s:10s} clips {v.clips:3d}  {v.seconds:7.1f} s  transitions {v.transitions:6d}  " + _ranges(v.ranges))
    return 0


def seg_args(s) -> None:
    """Arguments of segment and dataset build."""
    s.add_argument("src", nargs="+", help="retargeted motions (npz, unitree csv, gmr pkl) or folders")
    s.add_argument("--by", default="velocity", help="channel the styles are binned on: velocity (forward), lateral or yaw_rate")
    s.add_argument("--allow-pickle", action="store_true", help="allow reading GMR pickle inputs you trust")
    s.add_argument("--config", default=None, help="segment config TOML (bins, window, durations)")
    s.add_argument("--root", default=None, help=ROOT_HELP)
    s.add_argument("--out", default=None, help="dataset folder (default ROOT/<id>)")
    s.add_argument("--fps", type=positive_float, default=50.0, help="AMP feature rate (Hz)")
    s.add_argument("--workers", type=int, default=1, help="parallel readers (process pool, or Ray CPUs)")
    s.add_argument("--executor", default=None, choices=("local", "process", "ray"), help="default: process if --workers > 1")
    s.add_argument("--address", default=None, help="Ray cluster address (auto or HOST:PORT); default: a local Ray")
    s.add_argument(
        "--keep-all", action="store_true", help="keep non-locomotion frames (jumps, flight, falls, lying) in the style clips"
    )


def add_parsers(sub) -> None:
    """The data commands."""
    s = sub.add_parser("segment", help="cut style clips by velocity and write a dataset")
    seg_args(s)
    s.set_defaults(fn=cmd_segment)
    s = sub.add_parser("dataset", help="list / show / build datasets")
    ds = s.add_subparsers(dest="action", required=True)
    d1 = ds.add_parser("list")
    d1.add_argument("--root", default=None, help=ROOT_HELP)
    d2 = ds.add_parser("show")
    d2.add_argument("id", help="dataset id, unique id prefix or folder")
    d2.add_argument("--root", default=None, help=ROOT_HELP)
    d3 = ds.add_parser("build")
    seg_args(d3)
    s.set_defaults(fn=cmd_dataset)
