"""Source-side commands: info, mapping, retarget, config, evaluate."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from motionkit.cli._common import expand, positive, progress
from motionkit.errors import MotionkitError


def _mapping_summary(m) -> str:
    if m.mapping is None:
        return "none (" + m.meta.get("mapping_error", "no mapping") + ")"
    mp = m.mapping
    named = "" if mp.name in ("", mp.origin) else f" {mp.name}"
    how = {"shipped": f"shipped{named}", "file": f"from file{named}", "inferred": "inferred from names and hierarchy"}.get(
        mp.origin, f"{mp.origin}{named}"
    )
    if mp.confidence:
        low = min(mp.confidence, key=mp.confidence.get)
        how += f" (min confidence {mp.confidence[low]:.2f} at {low})"
    return how


def cmd_info(a: argparse.Namespace) -> int:
    from motionkit.source.ingest import load_bvh
    from motionkit.source.measure import human_height, is_tpose, root_speeds

    m = load_bvh(a.file, mapping=a.mapping)
    info: dict = {
        "file": str(a.file),
        "joints": len(m.joint_names),
        "joint_names": list(m.joint_names),
        "frames": m.num_frames,
        "fps": round(m.fps, 4),
        "duration_s": round(m.duration, 3),
        "skeleton": m.mapping.name if m.mapping else None,
        "mapping": _mapping_summary(m),
        "unit_scale_m": m.mapping.unit_scale if m.mapping else None,
        "up_axis": m.mapping.up_axis if m.mapping else None,
        "tpose_first_frame": bool(m.mapping and is_tpose(m, 0)),
    }
    if m.mapping:
        info["height_m"] = round(human_height(m), 4)
    if m.mapping and m.num_frames >= 2:
        sp = root_speeds(m)
        info["root_speed_mps"] = {k: round(getattr(sp, k), 4) for k in ("mean", "median", "p95", "max")}
        info["forward_speed_median_mps"] = round(sp.forward_median, 4)
    elif m.num_frames < 2:
        info["root_speed_mps"] = "n/a (a single pose: speeds need at least 2 frames)"
    if a.json:
        print(json.dumps(info, indent=1))
    else:
        for k, v in info.items():
            if k != "joint_names":
                print(f"{k:26s} {_plain(v)}")
    return 0


def _plain(v) -> str:
    """A value as a person reads it: mappings as ``key value`` pairs, floats without trailing noise."""
    if isinstance(v, dict):
        return "  ".join(f"{k} {_plain(x)}" for k, x in v.items())
    if isinstance(v, float):
        return f"{v:g}"
    return "-" if v is None else str(v)


def cmd_mapping(a: argparse.Namespace) -> int:
    from motionkit.source.automap import infer_mapping, mapping_toml
    from motionkit.source.bvh import read_bvh

    inf = infer_mapping(read_bvh(a.file), name=a.name or Path(a.file).stem)
    print(mapping_toml(inf.mapping, (f"inferred by motionkit from {a.file}; review before use", *inf.notes)), end="")
    return 0


def cmd_retarget(a: argparse.Namespace) -> int:
    from motionkit.retarget.batch import RetargetOptions, parse_shard, run_batch

    workers = positive("--workers", a.workers)
    shard = parse_shard(a.shard)
    srcs = expand(a.src, (".bvh",))
    if shard is not None:
        srcs = srcs[shard[0] :: shard[1]]
    if not srcs:
        raise MotionkitError(f"no BVH files in {' '.join(a.src)}" + (f" for shard {a.shard}" if shard else ""))
    opts = RetargetOptions(a.format, a.backend, a.mapping, a.scale, a.config, tuple(a.set or ()), a.allow_pickle)
    if a.config or a.set:
        from motionkit.retarget.batch import resolve_config

        resolve_config(None, opts)  # a bad key fails now, with the list of valid ones, not once per file
    executor = a.executor or ("process" if workers > 1 else "local")
    t0 = time.perf_counter()

    def report(k: int, n: int, r) -> None:
        progress(k, n, Path(r.src).name, t0)

    results, skipped = run_batch(srcs, Path(a.out), opts, executor, workers, a.address, a.force, report)
    el = time.perf_counter() - t0
    failures = [r for r in results if not r.ok]
    frames = sum(r.frames for r in results)
    print(
        f"retargeted {len(results) - len(failures)} file(s), {frames} frames in {el:.1f} s ({frames / max(el, 1e-9):.0f} frames/s); "
        f"{skipped} up to date; {len(failures)} failed -> {a.out}"
    )
    for r in results:
        for note in r.notes:
            print(f"note: {note}", file=sys.stderr)
    for r in failures:
        print(f"FAILED {r.src}: {r.error}", file=sys.stderr)
    return 1 if failures else 0


def cmd_config(a: argparse.Namespace) -> int:
    from motionkit.config_io import to_toml
    from motionkit.retarget.batch import RetargetOptions, resolve_config
    from motionkit.retarget.config import PRESETS

    if a.preset not in PRESETS:
        raise MotionkitError(f"unknown preset {a.preset!r}; the presets are {', '.join(PRESETS)}")
    cfg = resolve_config(a.preset, RetargetOptions(backend=a.backend, config_file=a.config, overrides=tuple(a.set or ())))
    print(f"# RetargetConfig (preset {a.preset})\n" + to_toml(cfg), end="")
    return 0


def checked_source(meta: dict, given: str | None, any_source: bool = False) -> str | None:
    """The source take to score against: ``given`` if it is the take the motion records it was retargeted from
    (or ``any_source``), else the recorded take when it exists; None when there is neither."""
    from motionkit.io_utils import sha256_file

    recorded, sha = str(meta.get("source", "")), str(meta.get("source_sha256", ""))
    if given is None:
        if recorded and sha and Path(recorded).is_file() and sha256_file(Path(recorded)) == sha:
            print(f"source: {recorded} (recorded in the motion)", file=sys.stderr)
            return recorded
        return None
    if sha and not any_source and Path(given).is_file() and sha256_file(Path(given)) != sha:
        raise MotionkitError(
            f"--source {given} is not the take this motion was retargeted from ({recorded or 'unknown'}, sha256 {sha[:12]}); "
            "pass that take, or --any-source to score against another"
        )
    return given


def cmd_evaluate(a: argparse.Namespace) -> int:
    from motionkit.data.formats import read_motion
    from motionkit.retarget.quality import evaluate
    from motionkit.source.ingest import load_bvh

    motion = read_motion(a.motion, fps=a.fps)
    src = checked_source(motion.meta, a.source, a.any_source)
    source = load_bvh(src) if src else None
    res = evaluate(motion, source, source_start=a.source_start)
    if a.json:
        print(json.dumps(res, indent=1))
    else:
        for k, v in res.items():
            print(f"{k:28s} {int(v):12d}" if float(v).is_integer() and abs(v) < 1e12 else f"{k:28s} {v:12.5f}")
    return 0


def add_parsers(sub) -> None:
    """The source-side commands."""
    s = sub.add_parser("info", help="summary of a BVH file")
    s.add_argument("file", help="a BVH file")
    s.add_argument("--mapping", default=None, help="skeleton mapping name or TOML file (default: detect)")
    s.add_argument("--json", action="store_true", help="print the summary as JSON")
    s.set_defaults(fn=cmd_info)
    s = sub.add_parser("mapping", help="infer a skeleton mapping (motionkit mapping suggest FILE.bvh > my.toml)")
    ms = s.add_subparsers(dest="action", required=True)
    m1 = ms.add_parser("suggest", help="print the inferred mapping as TOML")
    m1.add_argument("file", help="a BVH file")
    m1.add_argument("--name", default=None, help="mapping name (default: the file stem)")
    s.set_defaults(fn=cmd_mapping)
    s = sub.add_parser("retarget", help="retarget BVH files or folders to the H1")
    s.add_argument("src", nargs="+", help="BVH files or folders of them")
    s.add_argument("--out", required=True, help="output folder (one motion per input)")
    s.add_argument("--backend", default="mink", choices=("mink", "placo"), help="IK solver (default %(default)s)")
    s.add_argument(
        "--format",
        default="npz",
        choices=("npz", "unitree-csv", "gmr-pkl", "mjlab-npz"),
        help="output format (default %(default)s)",
    )
    s.add_argument("--workers", type=int, default=1, help="parallel workers (process pool, or Ray CPUs)")
    s.add_argument("--executor", default=None, choices=("local", "process", "ray"), help="default: process if --workers > 1")
    s.add_argument("--address", default=None, help="Ray cluster address (auto or HOST:PORT); default: a local Ray")
    s.add_argument("--shard", default=None, help="i/N: process every N-th file starting at i (e.g. a SLURM array task)")
    s.add_argument("--mapping", default=None, help="skeleton mapping name or TOML file (default: detect per file)")
    s.add_argument("--scale", type=float, default=None, help="override the body scale (robot/human)")
    s.add_argument("--config", default=None, help="TOML with RetargetConfig fields (see motionkit config show)")
    s.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a config field (nested: contact.lock=false)")
    s.add_argument("--allow-pickle", action="store_true", help="allow reading pickle inputs you trust")
    s.add_argument("--force", action="store_true", help="redo outputs that are up to date")
    s.set_defaults(fn=cmd_retarget)
    s = sub.add_parser("config", help="show the resolved retarget config")
    cs = s.add_subparsers(dest="action", required=True)
    c1 = cs.add_parser("show", help="print the config a retarget would use, as TOML")
    c1.add_argument("--preset", default="lafan1", help="lafan1, bandai or cmu")
    c1.add_argument("--backend", default="mink", choices=("mink", "placo"), help="IK solver (default %(default)s)")
    c1.add_argument("--config", default=None, help="TOML with RetargetConfig fields")
    c1.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a config field (nested: contact.lock=false)")
    s.set_defaults(fn=cmd_config)
    s = sub.add_parser("evaluate", help="quality metrics of an H1 motion (ours or Unitree CSV)")
    s.add_argument("motion", help="an H1 motion (npz, Unitree CSV, GMR pkl, mjlab npz)")
    s.add_argument(
        "--source", default=None, help="source BVH (stance labels and keypoint error); default: the take the motion records"
    )
    s.add_argument("--any-source", action="store_true", help="score against --source even if the motion was made from another")
    s.add_argument("--source-start", type=int, default=None, help="source frame of the motion's first frame")
    s.add_argument("--fps", type=float, default=None, help="frame rate of a CSV (default 30)")
    s.add_argument("--json", action="store_true", help="print the metrics as JSON")
    s.set_defaults(fn=cmd_evaluate)
