"""``motionkit`` command line: thin commands over the pipeline stages.

Heavy imports (mujoco, mink, placo, rerun) happen inside the commands so that
``motionkit --help`` is fast.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from motionkit.errors import MotionkitError


def _progress(i: int, n: int, label: str, t0: float) -> None:
    if not sys.stderr.isatty() and i not in (n,) and i % max(1, n // 10):
        return
    width = 30
    done = int(width * i / max(n, 1))
    el = time.perf_counter() - t0
    sys.stderr.write(f"\r[{'#' * done}{'.' * (width - done)}] {i}/{n} {label[:40]:40s} {el:6.1f}s")
    if i == n:
        sys.stderr.write("\n")
    sys.stderr.flush()


def _expand(paths: list[str], suffixes: tuple[str, ...]) -> list[Path]:
    out: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            out.extend(sorted(q for q in p.rglob("*") if q.is_file() and q.name.lower().endswith(suffixes)))
        else:
            out.append(p)
    return out


# ----------------------------------------------------------------------------- info


def cmd_info(a: argparse.Namespace) -> int:
    import numpy as np

    from motionkit.rotations import quat_rotate_inv, yaw_quat
    from motionkit.skeleton import human_height, is_tpose, load_bvh

    m = load_bvh(a.file, mapping=a.mapping)
    info: dict = {
        "file": str(a.file),
        "joints": len(m.joint_names),
        "joint_names": list(m.joint_names),
        "frames": m.num_frames,
        "fps": round(m.fps, 4),
        "duration_s": round(m.duration, 3),
        "skeleton": m.mapping.name if m.mapping else None,
        "tpose_first_frame": bool(m.mapping and is_tpose(m, 0)),
    }
    if m.mapping:
        info["height_m"] = round(human_height(m), 4)
        pel = m.canonical("pelvis")
        hips = m.canonical("left_hip") - m.canonical("right_hip")
        yaw = np.arctan2(-hips[:, 0], hips[:, 1])  # heading: forward is the left-hip axis turned -90 deg about z
        v = np.gradient(pel, 1.0 / m.fps, axis=0)
        v_h = quat_rotate_inv(yaw_quat(yaw), v)
        speed = np.linalg.norm(v[:, :2], axis=1)
        info["root_speed_mps"] = {
            "mean": round(float(speed.mean()), 4),
            "median": round(float(np.median(speed)), 4),
            "p95": round(float(np.percentile(speed, 95)), 4),
            "max": round(float(speed.max()), 4),
        }
        info["forward_speed_median_mps"] = round(float(np.median(v_h[:, 0])), 4)
    if a.json:
        print(json.dumps(info, indent=1))
    else:
        for k, v in info.items():
            if k != "joint_names":
                print(f"{k:26s} {v}")
    return 0


# ----------------------------------------------------------------------------- retarget


def _retarget_one(job: tuple[str, str, str, str, str | None, float | None]) -> tuple[str, str, float, int]:
    src, out, backend, fmt, mapping, scale = job
    import dataclasses

    from motionkit.formats import write_motion
    from motionkit.retarget import preset_for, retarget
    from motionkit.skeleton import load_bvh

    t0 = time.perf_counter()
    motion = load_bvh(src, mapping=mapping)
    cfg = dataclasses.replace(preset_for(motion.mapping.name if motion.mapping else None), backend=backend)
    if scale is not None:
        cfg = dataclasses.replace(cfg, scale=scale)
    r = retarget(motion, cfg)
    write_motion(r, out, fmt)
    return src, out, time.perf_counter() - t0, r.num_frames


def cmd_retarget(a: argparse.Namespace) -> int:
    from motionkit.formats import SUFFIX

    srcs = _expand(a.src, (".bvh",))
    if a.shard:
        i, n = (int(x) for x in a.shard.split("/"))
        srcs = srcs[i::n]
    out_dir = Path(a.out)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        probe = out_dir / ".write_test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise MotionkitError(f"{out_dir}: output folder is not writable ({exc.strerror})") from None
    jobs = []
    skipped = 0
    for s in srcs:
        out = out_dir / (s.stem + SUFFIX[a.format])
        if not a.force and out.exists() and s.exists() and out.stat().st_mtime >= s.stat().st_mtime:
            skipped += 1
            continue
        jobs.append((str(s), str(out), a.backend, a.format, a.mapping, a.scale))
    failures: list[tuple[str, str]] = []
    t0 = time.perf_counter()
    frames = 0
    if a.workers > 1 and len(jobs) > 1:
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(a.workers) as ex:
            futs = {ex.submit(_retarget_one, j): j for j in jobs}
            for k, f in enumerate(as_completed(futs), start=1):
                try:
                    _, _, _, nf = f.result()
                    frames += nf
                except MotionkitError as exc:
                    failures.append((futs[f][0], str(exc)))
                _progress(k, len(jobs), Path(futs[f][0]).name, t0)
    else:
        for k, j in enumerate(jobs, start=1):
            try:
                _, _, _, nf = _retarget_one(j)
                frames += nf
            except MotionkitError as exc:
                failures.append((j[0], str(exc)))
            _progress(k, len(jobs), Path(j[0]).name, t0)
    el = time.perf_counter() - t0
    print(
        f"retargeted {len(jobs) - len(failures)} file(s), {frames} frames in {el:.1f} s ({frames / max(el, 1e-9):.0f} frames/s); "
        f"{skipped} up to date; {len(failures)} failed -> {out_dir}"
    )
    for src, msg in failures:
        print(f"FAILED {src}: {msg}", file=sys.stderr)
    return 1 if failures else 0


# ----------------------------------------------------------------------------- evaluate


def cmd_evaluate(a: argparse.Namespace) -> int:
    from motionkit.formats import read_motion
    from motionkit.retarget.quality import evaluate
    from motionkit.skeleton import load_bvh

    motion = read_motion(a.motion, fps=a.fps)
    source = load_bvh(a.source) if a.source else None
    res = evaluate(motion, source, source_start=a.source_start)
    if a.json:
        print(json.dumps(res, indent=1))
    else:
        for k, v in res.items():
            print(f"{k:28s} {v:12.5f}")
    return 0


# ----------------------------------------------------------------------------- segment / dataset


def cmd_segment(a: argparse.Namespace) -> int:
    import dataclasses

    from motionkit.dataset import build_dataset, input_entry
    from motionkit.segment import CHANNELS, SegmentConfig, load_segment_config

    cfg = load_segment_config(a.config) if a.config else SegmentConfig()
    by = {"velocity": "vx", "vx": "vx", "yaw_rate": "wz", "wz": "wz", "lateral": "vy", "vy": "vy"}.get(a.by)
    if by is None or by not in CHANNELS:
        raise MotionkitError(f"--by must be velocity, lateral or yaw_rate, got {a.by!r}")
    cfg = dataclasses.replace(cfg, by=by)
    files = _expand(a.src, (".npz", ".csv", ".pkl"))
    t0 = time.perf_counter()
    inputs = [input_entry(f) for f in files]
    res = build_dataset(inputs, cfg, root=a.root, feature_fps=a.fps, out=a.out)
    el = time.perf_counter() - t0
    frames = sum(m.num_frames for _, m, _ in inputs)
    print(res.summary_text)
    if res.manifest["overlaps"]:
        print(f"WARNING: styles with overlapping {by} ranges: {res.manifest['overlaps']}")
    print(
        f"dataset {res.dataset_id} {'written' if res.created else 'already up to date'} at {res.path} "
        f"({len(res.manifest['clips'])} clips from {len(inputs)} motions, {frames} frames, {frames / max(el, 1e-9):.0f} frames/s)"
    )
    return 0


def cmd_dataset(a: argparse.Namespace) -> int:
    from motionkit.dataset import list_datasets, load_dataset

    if a.action == "list":
        rows = list_datasets(a.root)
        if not rows:
            print(f"no datasets under {a.root}")
        for r in rows:
            print(f"{r['id']}  {r['inputs']} inputs  styles {r['styles']}  {r['path']}")
        return 0
    if a.action == "build":
        return cmd_segment(a)
    ds = load_dataset(a.id, a.root)
    m = ds.manifest
    print(f"dataset {ds.dataset_id} (schema {m['schema_version']}, motionkit {m['motionkit_version']}) at {ds.path}")
    print(f"features {m['amp_feature']['version']} ({m['amp_feature']['dim']} values) at {m['feature_fps']} Hz; hashes verified")
    for s, v in m["styles"].items():
        print(f"  {s:8s} clips {v['clips']:3d}  {v['seconds']:7.1f} s  transitions {v['transitions']:6d}  ranges {v['ranges']}")
    return 0


# ----------------------------------------------------------------------------- view / render


def cmd_view(a: argparse.Namespace) -> int:
    from motionkit import viz

    if len(a.inputs) == 1 and a.inputs[0].endswith(".rrd") and not a.out:
        return viz.open_viewer(a.inputs[0])
    out = a.out or "view.rrd"
    res = viz.record_from_files(a.inputs, out, source=a.source, rollout=a.rollout)
    print(f"wrote {out} ({res['frames']} frames, {res['seconds']:.2f} s)")
    if a.png:
        from motionkit import render

        paths = render.render_files(a.inputs, a.png, frames=a.frames)
        print("rendered " + ", ".join(map(str, paths)))
    return 0


def cmd_render(a: argparse.Namespace) -> int:
    from motionkit import render

    paths = render.render_files(a.inputs, a.out, frames=a.frames)
    print("rendered " + ", ".join(map(str, paths)))
    return 0


def cmd_synth(a: argparse.Namespace) -> int:
    from motionkit.synthetic import GaitConfig, write_gait_bvh

    p = write_gait_bvh(a.out, GaitConfig(speed=a.speed, duration=a.duration, yaw_rate=a.yaw_rate))
    print(f"wrote {p}")
    return 0


def cmd_urdf(a: argparse.Namespace) -> int:
    from motionkit.robot import write_urdf

    print(f"wrote {write_urdf(a.out, a.mjcf)}")
    return 0


# ----------------------------------------------------------------------------- main


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="motionkit", description="Human mocap to clean, versioned humanoid (Unitree H1) training data."
    )
    sub = p.add_subparsers(dest="cmd", required=True)

    s = sub.add_parser("info", help="summary of a BVH file")
    s.add_argument("file")
    s.add_argument("--mapping", default=None, help="skeleton mapping name or TOML file (default: detect)")
    s.add_argument("--json", action="store_true")
    s.set_defaults(fn=cmd_info)

    s = sub.add_parser("retarget", help="retarget BVH files or folders to the H1")
    s.add_argument("src", nargs="+")
    s.add_argument("--out", required=True)
    s.add_argument("--backend", default="mink", choices=("mink", "placo"))
    s.add_argument("--format", default="npz", choices=("npz", "unitree-csv", "gmr-pkl", "mjlab-npz"))
    s.add_argument("--workers", type=int, default=1, help="process pool size")
    s.add_argument("--shard", default=None, help="i/N: process every N-th file starting at i")
    s.add_argument("--mapping", default=None)
    s.add_argument("--scale", type=float, default=None, help="override the body scale (robot/human)")
    s.add_argument("--force", action="store_true", help="redo outputs that are up to date")
    s.set_defaults(fn=cmd_retarget)

    s = sub.add_parser("evaluate", help="quality metrics of an H1 motion (ours or Unitree CSV)")
    s.add_argument("motion")
    s.add_argument("--source", default=None, help="source BVH (stance labels and keypoint error)")
    s.add_argument("--source-start", type=int, default=None, help="source frame of the motion's first frame")
    s.add_argument("--fps", type=float, default=None, help="frame rate of a CSV (default 30)")
    s.add_argument("--json", action="store_true")
    s.set_defaults(fn=cmd_evaluate)

    def seg_args(s):
        s.add_argument("src", nargs="+", help="retargeted motions (npz, unitree csv, gmr pkl) or folders")
        s.add_argument("--by", default="velocity", help="velocity (forward), lateral or yaw_rate")
        s.add_argument("--config", default=None, help="segment config TOML (bins, window, durations)")
        s.add_argument("--root", default="processed/datasets", help="datasets folder")
        s.add_argument("--out", default=None, help="dataset folder (default ROOT/<id>)")
        s.add_argument("--fps", type=float, default=50.0, help="AMP feature rate")

    s = sub.add_parser("segment", help="cut style clips by velocity and write a dataset")
    seg_args(s)
    s.set_defaults(fn=cmd_segment)

    s = sub.add_parser("dataset", help="list / show / build datasets")
    ds = s.add_subparsers(dest="action", required=True)
    d1 = ds.add_parser("list")
    d1.add_argument("--root", default="processed/datasets")
    d2 = ds.add_parser("show")
    d2.add_argument("id")
    d2.add_argument("--root", default="processed/datasets")
    d3 = ds.add_parser("build")
    seg_args(d3)
    s.set_defaults(fn=cmd_dataset)

    s = sub.add_parser("view", help="write a Rerun .rrd (or open one)")
    s.add_argument("inputs", nargs="+", help="an .rrd to open, or motions / BVH / rollout files to record")
    s.add_argument("--out", default=None, help="output .rrd")
    s.add_argument("--source", default=None, help="source BVH shown beside the robot")
    s.add_argument("--rollout", default=None, help="policy rollout npz shown as a third view")
    s.add_argument("--png", default=None, help="also render a PNG filmstrip here")
    s.add_argument("--frames", type=int, default=6)
    s.set_defaults(fn=cmd_view)

    s = sub.add_parser("render", help="PNG filmstrip of a motion with MuJoCo's renderer")
    s.add_argument("inputs", nargs="+")
    s.add_argument("--out", required=True)
    s.add_argument("--frames", type=int, default=6)
    s.set_defaults(fn=cmd_render)

    s = sub.add_parser("synth", help="write a synthetic walking BVH")
    s.add_argument("out")
    s.add_argument("--speed", type=float, default=1.0)
    s.add_argument("--duration", type=float, default=6.0)
    s.add_argument("--yaw-rate", type=float, default=0.0)
    s.set_defaults(fn=cmd_synth)

    s = sub.add_parser("urdf", help="export the H1 URDF")
    s.add_argument("out")
    s.add_argument("--mjcf", default=None)
    s.set_defaults(fn=cmd_urdf)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.fn(args))
    except MotionkitError as exc:
        print(f"motionkit: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
