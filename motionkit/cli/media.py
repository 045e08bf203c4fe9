"""Media commands: view, render, plot, synth, urdf."""

from __future__ import annotations

import argparse
from pathlib import Path

from motionkit.cli._common import ROOT_HELP
from motionkit.cli.argtypes import positive_float, positive_int
from motionkit.errors import MotionkitError
from motionkit.source.synthetic import GAIT_STYLES


def cmd_view(a: argparse.Namespace) -> int:
    from motionkit.views import viz

    if len(a.inputs) == 1 and a.inputs[0].endswith(".rrd") and not a.out:
        return viz.open_viewer(a.inputs[0])
    out = a.out or "view.rrd"
    res = viz.record_from_files(a.inputs, out, source=a.source, rollout=a.rollout)
    print(f"wrote {Path(out).resolve()} ({res['frames']} frames, {res['seconds']:.2f} s)")
    print(viz.open_hint(out))
    if a.png:
        from motionkit.views import render

        paths = render.render_files(a.inputs, a.png, frames=a.frames)
        print("rendered " + ", ".join(map(str, paths)))
    return 0


def cmd_render(a: argparse.Namespace) -> int:
    from motionkit.views import render

    video = a.video or Path(a.out).suffix == ".mp4"
    paths = render.render_files(a.inputs, a.out, frames=a.frames, video=video)
    print("rendered " + ", ".join(map(str, paths)))
    return 0


def cmd_plot(a: argparse.Namespace) -> int:
    from motionkit.views import plots

    if a.what == "profile":
        import dataclasses

        from motionkit.data.formats import read_motion
        from motionkit.data.segment import BY_ALIASES, SegmentConfig, load_segment_config

        cfg = load_segment_config(a.config) if a.config else SegmentConfig()
        if a.by not in BY_ALIASES:
            raise MotionkitError(f"--by must be one of {sorted(BY_ALIASES)}, got {a.by!r}")
        cfg = dataclasses.replace(cfg, by=BY_ALIASES[a.by])
        path = plots.velocity_profile_plot(read_motion(a.input, allow_pickle=a.allow_pickle), cfg, a.out, Path(a.input).name)
    else:
        from motionkit.data.dataset import load_dataset

        ds = load_dataset(a.input, a.root)
        path = plots.amp_feature_plot(ds.amp, ds.styles, a.out)
    print(f"wrote {path}")
    return 0


def cmd_synth(a: argparse.Namespace) -> int:
    from motionkit.source.synthetic import GaitConfig, write_gait_bvh

    try:
        cfg = GaitConfig(speed=a.speed, duration=a.duration, yaw_rate=a.yaw_rate, style=a.style)
    except ValueError as e:
        raise MotionkitError(str(e)) from None
    p = write_gait_bvh(a.out, cfg)
    print(f"wrote {p}")
    return 0


def cmd_urdf(a: argparse.Namespace) -> int:
    from motionkit.robot.urdf import write_urdf

    print(f"wrote {write_urdf(a.out, a.mjcf)}")
    return 0


def add_parsers(sub) -> None:
    """The media commands."""
    s = sub.add_parser("view", help="write a Rerun .rrd (or open one)")
    s.add_argument("inputs", nargs="+", help="an .rrd to open, or motions / BVH / rollout files to record")
    s.add_argument("--out", default=None, help="output .rrd")
    s.add_argument("--source", default=None, help="source BVH shown beside the robot")
    s.add_argument("--rollout", default=None, help="policy rollout npz shown as a third view")
    s.add_argument("--png", default=None, help="also render a PNG filmstrip here")
    s.add_argument("--frames", type=positive_int, default=6, help="frames of the --png filmstrip (default %(default)s)")
    s.set_defaults(fn=cmd_view)
    s = sub.add_parser("render", help="PNG filmstrip (or mp4 video) of a motion with MuJoCo's renderer")
    s.add_argument("inputs", nargs="+", help="H1 motions (npz, Unitree CSV, GMR pkl, mjlab npz); several are stacked")
    s.add_argument("--out", required=True, help="PNG to write")
    s.add_argument("--frames", type=positive_int, default=6, help="frames across the strip (default %(default)s)")
    s.add_argument("--video", action="store_true", help="an H.264 mp4 of every frame instead (also when --out ends in .mp4)")
    s.set_defaults(fn=cmd_render)
    s = sub.add_parser("plot", help="PNG plots: a take's velocity profile with the style bins, a dataset's AMP features")
    ps = s.add_subparsers(dest="what", required=True)
    p1 = ps.add_parser("profile", help="velocity profile of a retargeted motion, style bins shaded, clips marked")
    p1.add_argument("input", help="a retargeted H1 motion")
    p1.add_argument("--out", required=True, help="PNG to write")
    p1.add_argument("--by", default="velocity", help="channel of the style bins: velocity, lateral or yaw_rate")
    p1.add_argument("--config", default=None, help="segment config TOML (bins, window, durations)")
    p1.add_argument("--allow-pickle", action="store_true", help="allow reading a GMR pickle you trust")
    p2 = ps.add_parser("features", help="AMP feature distributions per style of a dataset")
    p2.add_argument("input", help="dataset id or folder")
    p2.add_argument("--root", default=None, help=ROOT_HELP)
    p2.add_argument("--out", required=True, help="PNG to write")
    s.set_defaults(fn=cmd_plot)
    s = sub.add_parser("synth", help="write a synthetic walking BVH")
    s.add_argument("out", help="BVH file to write")
    s.add_argument("--speed", type=float, default=1.0, help="forward speed, m/s (negative walks backwards; default %(default)s)")
    s.add_argument("--duration", type=positive_float, default=6.0, help="seconds (default %(default)s)")
    s.add_argument("--yaw-rate", type=float, default=0.0, help="turn rate, rad/s (default %(default)s)")
    s.add_argument("--style", default="normal", choices=GAIT_STYLES, help="gait style (default: %(default)s)")
    s.set_defaults(fn=cmd_synth)
    s = sub.add_parser("urdf", help="export the H1 URDF")
    s.add_argument("out", help="URDF file to write (meshes are referenced from the MJCF's asset folder)")
    s.add_argument("--mjcf", default=None, help="H1 MJCF (default: $MOTIONKIT_H1_MJCF or the installed assets)")
    s.set_defaults(fn=cmd_urdf)
