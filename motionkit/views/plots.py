"""Plots of takes and datasets (matplotlib, headless): the velocity profile with the style bins and
clips (the paper's style figure), and the AMP feature distributions per style.

Every function takes arrays / records and a PNG path, draws with the Agg backend and returns the path.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from motionkit.data.features import layout_slices
from motionkit.data.segment import CHANNELS, SegmentConfig, segment_motion, velocity_profile
from motionkit.io_utils import atomic_write_bytes
from motionkit.robot.motion import RobotMotion
from motionkit.views import render

STYLE_COLOURS = ("#4C72B0", "#55A868", "#C44E52", "#8172B2", "#CCB974", "#64B5CD")
KNOWN_STYLES = ("slow", "medium", "fast", "back", "left", "right")
"""The default styles of every binning channel, in the order of :data:`STYLE_COLOURS` (turns share left/right's)."""


def style_colour(name: str) -> str:
    """One colour per style name, the same in every plot (unknown names by a stable hash of the name)."""
    key = {"turn_left": "left", "turn_right": "right"}.get(name, name)
    if key in KNOWN_STYLES:
        return STYLE_COLOURS[KNOWN_STYLES.index(key)]
    return STYLE_COLOURS[sum(key.encode()) % len(STYLE_COLOURS)]


CHANNEL_LABELS = {"vx": "forward (m/s)", "vy": "lateral (m/s)", "wz": "yaw rate (rad/s)"}


def pyplot():
    """matplotlib.pyplot on the non-interactive Agg backend (works headless)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def velocity_profile_plot(motion: RobotMotion, cfg: SegmentConfig, path: str | Path, title: str = "") -> Path:
    """The take's velocity profile on each channel, the style bins shaded, the kept clips marked."""
    plt = pyplot()
    prof = velocity_profile(motion, cfg.window_s)
    t = np.arange(motion.num_frames) / motion.fps
    segs = segment_motion(motion, cfg, title)
    fig, axes = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
    for i, (ax, ch) in enumerate(zip(axes, CHANNELS, strict=True)):
        for b in cfg.styles:
            lo, hi = getattr(b, ch)
            if ch == cfg.by:  # the binned channel: the style bands; the others keep the plot readable
                ax.axhspan(lo, hi, color=style_colour(b.name), alpha=0.15, lw=0)
        ax.plot(t, prof[:, i], color="black", lw=1.0)
        for s in segs:
            ax.plot(t[s.start : s.end], prof[s.start : s.end, i], color=style_colour(s.style), lw=2.5)
        ax.set_ylabel(CHANNEL_LABELS[ch])
        ax.grid(alpha=0.3)
    handles = [plt.Line2D([], [], color=style_colour(b.name), lw=3, label=b.name) for b in cfg.styles]
    axes[0].legend(handles=handles, loc="upper right", ncol=len(handles), fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle((title + ": " if title else "") + f"velocity profile, style bins on {cfg.by} (shaded), kept clips (coloured)")
    fig.tight_layout()
    return save_figure(fig, path)


FEATURE_PANELS = (
    ("root_lin_vel_b", 0, "root forward velocity (m/s)"),
    ("root_lin_vel_b", 1, "root lateral velocity (m/s)"),
    ("root_ang_vel_b", 2, "root yaw rate (rad/s)"),
    ("root_height", 0, "root height (m)"),
    ("joint_vel", 3, "left knee velocity (rad/s)"),
    ("joint_pos", 2, "left hip pitch (rad)"),
)


def amp_feature_plot(amp: dict[str, np.ndarray], styles: list[str] | tuple[str, ...], path: str | Path) -> Path:
    """Histograms of a few AMP features per style (``amp`` as in a dataset's amp.npz)."""

    plt = pyplot()
    sl = layout_slices()
    fig, axes = plt.subplots(2, 3, figsize=(12, 6))
    for ax, (name, j, label) in zip(axes.ravel(), FEATURE_PANELS, strict=True):
        for s in styles:
            x = amp[f"{s}/s"][:, sl[name]][:, j]
            ax.hist(x, bins=40, density=True, alpha=0.5, color=style_colour(s), label=s)
        ax.set_xlabel(label)
        ax.set_ylabel("density")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("AMP transition features per style")
    fig.tight_layout()
    return save_figure(fig, path)


def save_figure(fig, path: str | Path) -> Path:
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    pyplot().close(fig)
    return atomic_write_bytes(Path(path), buf.getvalue())


def labelled_filmstrips(rows: list[tuple[str, RobotMotion]], path: str | Path, frames: int = 6) -> Path:
    """A PNG of one filmstrip per (label, motion) row, each titled with its label (MuJoCo renders, headless)."""
    plt = pyplot()
    fig, axes = plt.subplots(len(rows), 1, figsize=(2.2 * frames, 2.9 * len(rows)), squeeze=False)
    for ax, (label, motion) in zip(axes[:, 0], rows, strict=True):
        ax.imshow(render.filmstrip(motion, frames))
        ax.set_title(label, fontsize=10, loc="left")
        ax.axis("off")
    fig.tight_layout()
    return save_figure(fig, path)
