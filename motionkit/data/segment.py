"""Segment retargeted motion by velocity profile into style clips (paper Table vel_motion).

Pure functions: a :class:`~motionkit.robot.motion.RobotMotion` and a
:class:`SegmentConfig` in, a list of :class:`Segment` records out.
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import uniform_filter1d

from motionkit.errors import DatasetError
from motionkit.retarget.contacts import runs
from motionkit.robot.motion import RobotMotion
from motionkit.rotations import quat_rotate_inv, roll_pitch_of, yaw_of, yaw_quat

Array = NDArray[np.float64]
CHANNELS = ("vx", "vy", "wz")
"""Velocity-profile channels: forward, lateral (heading frame, m/s), yaw rate (rad/s)."""


@dataclass(frozen=True)
class StyleBin:
    """One style: a box in (vx, vy, wz) space. Ranges are [lo, hi]."""

    name: str
    vx: tuple[float, float]
    vy: tuple[float, float] = (-0.5, 0.5)
    wz: tuple[float, float] = (-1.0, 1.0)
    description: str = ""

    def contains(self, prof: Array) -> NDArray[np.bool_]:
        """(T, 3) profile -> (T,) membership."""
        ok = np.ones(prof.shape[0], bool)
        for k, (lo, hi) in enumerate((self.vx, self.vy, self.wz)):
            ok &= (prof[:, k] >= lo) & (prof[:, k] <= hi)
        return ok


DEFAULT_BINS: tuple[StyleBin, ...] = (
    StyleBin("slow", (0.25, 1.0), (-0.4, 0.4), (-1.0, 1.0), "slow forward walk"),
    StyleBin("medium", (1.15, 2.1), (-0.5, 0.5), (-1.0, 1.0), "medium forward walk"),
    StyleBin("fast", (2.3, 4.5), (-1.0, 1.0), (-1.5, 1.5), "fast forward (running)"),
    StyleBin("back", (-1.5, -0.3), (-0.45, 0.45), (-1.0, 1.0), "backward walk"),
)
"""Paper Table vel_motion classes with gaps between the forward ranges (no overlap)."""

LATERAL_BINS: tuple[StyleBin, ...] = (
    StyleBin("left", (-0.6, 0.6), (0.2, 1.2), (-1.0, 1.0), "side step to the left"),
    StyleBin("right", (-0.6, 0.6), (-1.2, -0.2), (-1.0, 1.0), "side step to the right"),
)
"""Styles binned on the lateral velocity (``--by lateral``)."""

YAW_BINS: tuple[StyleBin, ...] = (
    StyleBin("turn_left", (-0.5, 2.5), (-0.6, 0.6), (0.3, 2.5), "turning left"),
    StyleBin("turn_right", (-0.5, 2.5), (-0.6, 0.6), (-2.5, -0.3), "turning right"),
)
"""Styles binned on the yaw rate (``--by yaw_rate``)."""

BINS_BY_CHANNEL: dict[str, tuple[StyleBin, ...]] = {"vx": DEFAULT_BINS, "vy": LATERAL_BINS, "wz": YAW_BINS}
BY_ALIASES = {"velocity": "vx", "vx": "vx", "forward": "vx", "lateral": "vy", "vy": "vy", "yaw_rate": "wz", "wz": "wz"}
"""Names accepted by ``--by``."""


@dataclass(frozen=True)
class SegmentConfig:
    """How clips are cut."""

    bins: tuple[StyleBin, ...] | None = None
    """The styles, in priority order (first match wins); None = the default bins of channel ``by``."""
    by: str = "vx"
    """The channel the styles are binned on (``vx`` forward, ``vy`` lateral, ``wz`` yaw rate): it picks the
    default bins, the channel whose kept ranges must not overlap, and the style conditioning of a trainer."""
    window_s: float = 0.5
    """Centred moving-average window of the velocity profile (s)."""
    min_duration_s: float = 2.0
    """Shortest clip kept, after trimming (s)."""
    trim_s: float = 0.2
    """Trimmed at each end of a window that borders a transition (s)."""
    contact_min_run: int = 2
    """Contact-label runs shorter than this (frames) are glitches that cut windows."""
    locomotion_only: bool = True
    """Drop frames that are not walking or running (:func:`non_locomotion`); ``--keep-all`` turns it off."""
    max_flight_s: float = 0.35
    """Longest run with neither foot in contact that is kept (s): a running stride's flight is 0.1-0.3 s."""
    height_band: tuple[float, float] = (0.75, 1.15)
    """Pelvis height band, as a fraction of the take's standing pelvis height, of walking and running."""
    max_tilt_rad: float = 0.8
    """Pelvis roll or pitch beyond which a frame is lying, crawling or falling (rad)."""
    exclusion_margin_s: float = 0.3
    """Frames this close to a dropped frame are dropped too (run-up and landing of a jump, a fall's start)."""

    def __post_init__(self) -> None:
        if self.by not in CHANNELS:
            raise DatasetError(f"segment channel {self.by!r} is not one of {CHANNELS} (aliases: {sorted(BY_ALIASES)})")

    @property
    def styles(self) -> tuple[StyleBin, ...]:
        """The bins in force."""
        return self.bins if self.bins is not None else BINS_BY_CHANNEL[self.by]

    def to_json(self) -> str:
        d = asdict(self)
        d["bins"] = [asdict(b) for b in self.styles]
        return json.dumps(d, sort_keys=True, separators=(",", ":"))


def load_segment_config(path: str | Path) -> SegmentConfig:
    """A SegmentConfig from TOML: ``by``, ``window_s``, ... and ``[[bins]]`` tables."""
    raw = tomllib.loads(Path(path).read_text())
    bins = (
        tuple(
            StyleBin(
                b["name"],
                tuple(b["vx"]),
                tuple(b.get("vy", (-0.5, 0.5))),
                tuple(b.get("wz", (-1.0, 1.0))),
                b.get("description", ""),
            )
            for b in raw.pop("bins", [])
        )
        or None
    )
    known = {f for f in SegmentConfig.__dataclass_fields__ if f != "bins"}
    unknown = set(raw) - known
    if unknown:
        raise DatasetError(f"{path}: unknown segment config keys {sorted(unknown)}")
    if "height_band" in raw:
        raw["height_band"] = tuple(raw["height_band"])
    return SegmentConfig(bins=bins, **raw)


@dataclass(frozen=True)
class Segment:
    """A style clip: frames [start, end) of a source motion."""

    style: str
    source: str
    start: int
    end: int
    ranges: dict[str, tuple[float, float]] = field(default_factory=dict)  # measured (min, max) per channel

    @property
    def frames(self) -> int:
        return self.end - self.start


def velocity_profile(motion: RobotMotion, window_s: float) -> Array:
    """(T, 3) smoothed forward and lateral velocity in the heading frame, and yaw rate."""
    dt = 1.0 / motion.fps
    v_w = np.gradient(motion.root_pos_w, dt, axis=0)
    yaw = np.asarray(np.unwrap(yaw_of(motion.root_quat_w)), dtype=np.float64)
    v_h = quat_rotate_inv(yaw_quat(yaw), v_w)
    wz = np.gradient(yaw, dt)
    prof = np.stack([v_h[:, 0], v_h[:, 1], wz], -1)
    w = max(1, int(round(window_s * motion.fps)))
    return uniform_filter1d(prof, w, axis=0, mode="nearest") if w > 1 else prof


def standing_height(motion: RobotMotion) -> float:
    """The take's standing pelvis height: 90th percentile over frames with both feet in contact (over all
    frames when no contact labels or no such frame)."""
    z = motion.root_pos_w[:, 2]
    both = motion.contacts.all(axis=1) if motion.contacts is not None else np.zeros(len(z), bool)
    return float(np.percentile(z[both] if both.any() else z, 90))


def non_locomotion(motion: RobotMotion, cfg: SegmentConfig) -> dict[str, NDArray[np.bool_]]:
    """(T,) masks of frames that are not walking or running, by reason: ``flight`` (no foot in contact for longer
    than ``max_flight_s``), ``height`` (pelvis outside ``height_band`` of the standing height: jumps, crouches,
    lying) and ``tilt`` (pelvis roll or pitch beyond ``max_tilt_rad``)."""
    n = motion.num_frames
    flight = np.zeros(n, bool)
    if motion.contacts is not None:
        longest = int(np.floor(cfg.max_flight_s * motion.fps))
        for s, e in runs(np.asarray(~motion.contacts.any(axis=1), dtype=bool)):
            if e - s > longest:
                flight[s:e] = True
    z = motion.root_pos_w[:, 2] / max(standing_height(motion), 1e-6)
    lo, hi = cfg.height_band
    tilt = np.abs(roll_pitch_of(motion.root_quat_w)).max(axis=1) > cfg.max_tilt_rad
    return {"flight": flight, "height": (z < lo) | (z > hi), "tilt": tilt}


def _dilate(mask: NDArray[np.bool_], k: int) -> NDArray[np.bool_]:
    if k <= 0 or not mask.any():
        return mask
    c = np.convolve(mask.astype(float), np.ones(2 * k + 1), mode="same")
    return c > 0


def dropped_frames(motion: RobotMotion, cfg: SegmentConfig) -> NDArray[np.bool_]:
    """(T,) frames that :func:`segment_motion` leaves out as non-locomotion, margins included."""
    if not cfg.locomotion_only or motion.num_frames == 0:
        return np.zeros(motion.num_frames, bool)
    bad = np.any(list(non_locomotion(motion, cfg).values()), axis=0)
    return _dilate(bad, int(round(cfg.exclusion_margin_s * motion.fps)))


def non_locomotion_report(motions: dict[str, RobotMotion], cfg: SegmentConfig) -> dict[str, dict[str, float]]:
    """Per input, seconds of frames left out as non-locomotion by reason (a frame may have several) and in total
    with the margins (``dropped_s``); empty when ``cfg.locomotion_only`` is off."""
    if not cfg.locomotion_only:
        return {}
    out = {}
    for name, m in motions.items():
        reasons = {k: round(float(v.sum()) / m.fps, 6) for k, v in non_locomotion(m, cfg).items()}
        out[name] = {**reasons, "dropped_s": round(float(dropped_frames(m, cfg).sum()) / m.fps, 6)}
    return out


def contact_glitches(contacts: NDArray[np.bool_] | None, min_run: int) -> NDArray[np.bool_] | None:
    """(T,) frames inside contact-label runs (stance or swing) shorter than ``min_run``."""
    if contacts is None:
        return None
    bad = np.zeros(contacts.shape[0], bool)
    for k in range(contacts.shape[1]):
        for val in (True, False):
            for s, e in runs(contacts[:, k] == val):
                if e - s < min_run and s > 0 and e < contacts.shape[0]:
                    bad[s:e] = True
    return bad


def segment_motion(motion: RobotMotion, cfg: SegmentConfig, source: str = "") -> list[Segment]:
    """Cut ``motion`` into style windows (see module doc)."""
    if motion.num_frames < 2:
        return []
    prof = velocity_profile(motion, cfg.window_s)
    bins = cfg.styles
    label = np.full(motion.num_frames, -1)
    for k in reversed(range(len(bins))):  # first bin has priority
        label[bins[k].contains(prof)] = k
    blocked = np.zeros(motion.num_frames, bool)
    if motion.valid is not None:
        blocked |= ~motion.valid
    g = contact_glitches(motion.contacts, cfg.contact_min_run)
    if g is not None:
        blocked |= g
    blocked |= dropped_frames(motion, cfg)
    label[blocked] = -1
    trim = int(round(cfg.trim_s * motion.fps))
    min_len = int(np.ceil(cfg.min_duration_s * motion.fps))
    out = []
    for k, b in enumerate(bins):
        for s, e in runs(label == k):
            s2 = s + (trim if s > 0 else 0)
            e2 = e - (trim if e < motion.num_frames else 0)
            if e2 - s2 < max(min_len, 2):
                continue
            rng = {c: (float(prof[s2:e2, i].min()), float(prof[s2:e2, i].max())) for i, c in enumerate(CHANNELS)}
            out.append(Segment(b.name, source, int(s2), int(e2), rng))
    return sorted(out, key=lambda x: (x.start, x.style))


@dataclass(frozen=True)
class StyleSummary:
    style: str
    clips: int
    seconds: float
    ranges: dict[str, tuple[float, float]]


def summarize(segments: list[Segment], fps_of: dict[str, float], cfg: SegmentConfig) -> list[StyleSummary]:
    """Per-style totals and measured ranges (the paper's Table vel_motion layout)."""
    out = []
    for b in cfg.styles:
        segs = [s for s in segments if s.style == b.name]
        if not segs:
            out.append(StyleSummary(b.name, 0, 0.0, {}))
            continue
        rng = {c: (min(s.ranges[c][0] for s in segs), max(s.ranges[c][1] for s in segs)) for c in CHANNELS}
        out.append(StyleSummary(b.name, len(segs), sum(s.frames / fps_of[s.source] for s in segs), rng))
    return out


def overlaps(summary: list[StyleSummary], channel: str) -> list[tuple[str, str]]:
    """Pairs of styles whose kept ``channel`` ranges overlap."""
    have = [s for s in summary if s.clips]
    bad = []
    for i, a in enumerate(have):
        for b in have[i + 1 :]:
            (alo, ahi), (blo, bhi) = a.ranges[channel], b.ranges[channel]
            if alo <= bhi and blo <= ahi:
                bad.append((a.style, b.style))
    return bad


def format_summary(summary: list[StyleSummary]) -> str:
    """A text table like the paper's velocity-profile table."""
    lines = [
        f"{'style':8s} {'clips':>5s} {'seconds':>8s}  {'forward (m/s)':>18s}  {'lateral (m/s)':>18s}  {'yaw rate (rad/s)':>18s}"
    ]
    for s in summary:
        if not s.clips:
            lines.append(f"{s.style:8s} {0:5d} {0.0:8.1f}  {'-':>18s}  {'-':>18s}  {'-':>18s}")
            continue
        cells = [f"[{s.ranges[c][0]:+.3f}, {s.ranges[c][1]:+.3f}]" for c in CHANNELS]
        lines.append(f"{s.style:8s} {s.clips:5d} {s.seconds:8.1f}  " + "  ".join(f"{x:>18s}" for x in cells))
    return "\n".join(lines)
