"""Versioned, content-addressed datasets of style clips and AMP transition buffers.

A dataset is a folder ``<root>/<dataset_id>/`` holding ``clips/*.npz`` (one per
clip, motionkit motion npz), ``amp.npz`` (per-style (s, s') buffers and
normalisation statistics), ``summary.txt`` and ``manifest.json`` (its typed
contract is :class:`motionkit.data.dataset_info.DatasetInfo`). The id is the SHA-256
(first 16 hex digits) of the canonical manifest content without the id, which
includes the hash of every file, input and the resolved config: same inputs (in
any order) and config, same bytes and id. A build writes into a temporary folder
and renames it into place, so an interrupted build leaves nothing that looks complete.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from motionkit import __version__
from motionkit.data.catalog import dataset_root, read_manifest, resolve_dataset
from motionkit.data.dataset_info import SCHEMA_VERSION, SUPPORTED_SCHEMAS, DatasetInfo, InputInfo, StyleInfo, dataset_id_of
from motionkit.data.features import AMP_DIM, AMP_FEATURE_VERSION, AMP_LAYOUT, TransitionBuffer, normalisation, transitions
from motionkit.data.formats import motion_npz_bytes, read_motion
from motionkit.data.segment import (
    Segment,
    SegmentConfig,
    StyleSummary,
    format_summary,
    non_locomotion_report,
    overlaps,
    segment_motion,
    summarize,
)
from motionkit.errors import DatasetError, MotionkitError
from motionkit.io_utils import npz_bytes, sha256_bytes, sha256_file, umask
from motionkit.parallel import parallel_map
from motionkit.robot.h1 import H1_JOINTS
from motionkit.robot.motion import RobotMotion

STYLE_ALIASES = {
    "slow_forward": "slow",
    "medium_forward": "medium",
    "fast_forward": "fast",
    "move_backward": "back",
    "backward": "back",
}


class Input(NamedTuple):
    """One motion a dataset is built from, as :func:`input_entry` makes it."""

    name: str
    """The file's name (what the manifest and the clips cite)."""
    motion: RobotMotion
    """The retargeted motion."""
    sha256: str
    """SHA-256 of the file (the content the dataset id covers)."""


@dataclass(frozen=True)
class DatasetPlan:
    """Everything a build writes, computed without touching the disk."""

    manifest: dict
    files: dict[str, bytes]  # relative path -> content
    summary: list[StyleSummary]
    summary_text: str
    overlaps: list[tuple[str, str]]


@dataclass(frozen=True)
class BuildResult:
    path: Path
    dataset_id: str
    manifest: dict
    summary_text: str
    created: bool  # False when an identical dataset already existed


def _segments(inputs: list[Input], cfg: SegmentConfig) -> list[tuple[Segment, RobotMotion, str]]:
    for i in inputs:
        if not (np.isfinite(i.motion.root_pos_w).all() and np.isfinite(i.motion.joint_pos).all()):
            raise DatasetError(f"{i.name}: motion contains NaN")
    segs = [(s, i.motion, i.sha256) for i in inputs for s in segment_motion(i.motion, cfg, i.name)]
    if not segs:
        raise DatasetError(
            f"no clip of at least {cfg.min_duration_s} s falls in any style bin ({', '.join(b.name for b in cfg.styles)})"
        )
    return segs


def _clip_files(
    segs: list[tuple[Segment, RobotMotion, str]],
) -> tuple[dict[str, bytes], list[dict], dict[str, list[RobotMotion]]]:
    """Clip npz files, their manifest entries and the clips grouped by style."""
    files: dict[str, bytes] = {}
    entries: list[dict] = []
    per_style: dict[str, list[RobotMotion]] = {}
    counters: dict[str, int] = {}
    for s, m, sha in segs:
        c = m.slice(s.start, s.end)
        clip = RobotMotion(
            c.fps, c.root_pos_w, c.root_quat_w, c.joint_pos, c.joint_names, c.contacts, c.valid,
            {"style": s.style, "source": s.source, "start": s.start, "end": s.end},
        )  # fmt: skip
        k = counters.get(s.style, 0)
        counters[s.style] = k + 1
        fname = f"clips/{s.style}_{k:03d}.npz"
        files[fname] = data = motion_npz_bytes(clip)
        per_style.setdefault(s.style, []).append(clip)
        entries.append(
            {
                "file": fname, "sha256": sha256_bytes(data), "style": s.style, "source": s.source, "source_sha256": sha,
                "start": s.start, "end": s.end, "frames": s.frames, "fps": m.fps,
                **{f"{c}_range": list(s.ranges[c]) for c in ("vx", "vy", "wz")},
            }
        )  # fmt: skip
    return files, entries, per_style


def _amp_arrays(per_style: dict[str, list[RobotMotion]], feature_fps: float) -> tuple[dict[str, np.ndarray], dict[str, int]]:
    arrays: dict[str, np.ndarray] = {}
    counts: dict[str, int] = {}
    bufs = []
    for style, clips in per_style.items():
        buf = transitions(clips, feature_fps)
        arrays[f"{style}/s"] = buf.s.astype(np.float32)
        arrays[f"{style}/s_next"] = buf.s_next.astype(np.float32)
        arrays[f"{style}/clip"] = buf.clip
        counts[style] = buf.size
        bufs.append(buf)
    merged = TransitionBuffer(
        np.concatenate([b.s for b in bufs]), np.concatenate([b.s_next for b in bufs]), np.concatenate([b.clip for b in bufs])
    )
    mean, std = normalisation(merged)
    arrays["mean"] = mean.astype(np.float32)
    arrays["std"] = std.astype(np.float32)
    return arrays, counts


def _pair(r) -> tuple[float, float]:
    return float(r[0]), float(r[1])


def plan_dataset(inputs: list[Input], cfg: SegmentConfig, feature_fps: float = 50.0) -> DatasetPlan:
    """Segments, clip payloads, AMP arrays and the manifest for ``inputs``. Pure: nothing is written.

    Inputs are taken in a canonical order (by content hash, then name), so the id does not depend
    on the order they were listed in. Raises DatasetError when no clip is found.
    """

    inputs = sorted(inputs, key=lambda i: (i.sha256, i.name))
    segs = _segments(inputs, cfg)
    summary = summarize([s for s, _, _ in segs], {i.name: i.motion.fps for i in inputs}, cfg)
    files, clips_meta, per_style = _clip_files(segs)
    amp, amp_counts = _amp_arrays(per_style, feature_fps)
    files["amp.npz"] = npz_bytes(amp)
    overlap = overlaps(summary, cfg.by)
    text = format_summary(summary)
    files["summary.txt"] = (text + "\n").encode()
    info = DatasetInfo(
        dataset_id="",
        schema_version=SCHEMA_VERSION,
        motionkit_version=__version__,
        robot="unitree_h1",
        joint_names=H1_JOINTS,
        quaternion_order="wxyz",
        feature_fps=feature_fps,
        amp_version=AMP_FEATURE_VERSION,
        amp_dim=AMP_DIM,
        amp_layout=tuple(AMP_LAYOUT),
        channel=cfg.by,
        styles={
            s.style: StyleInfo(
                s.style,
                {"vx": _pair(b.vx), "vy": _pair(b.vy), "wz": _pair(b.wz)},
                {c: _pair(r) for c, r in s.ranges.items()},
                s.clips,
                round(s.seconds, 6),
                amp_counts.get(s.style, 0),
            )
            for s, b in zip(summary, cfg.styles, strict=True)
        },
        files={name: sha256_bytes(data) for name, data in sorted(files.items())},
        config=json.loads(cfg.to_json()),
        config_sha256=sha256_bytes(cfg.to_json().encode()),
        inputs=tuple(InputInfo(i.name, i.sha256, i.motion.fps, i.motion.num_frames) for i in inputs),
        overlaps=tuple((a, b) for a, b in overlap),
        non_locomotion=non_locomotion_report({i.name: i.motion for i in inputs}, cfg),
        clips=tuple(clips_meta),
    )
    manifest = info.to_manifest()
    manifest["dataset_id"] = dataset_id_of(manifest)
    return DatasetPlan(manifest, files, summary, text, overlap)


def write_plan(plan: DatasetPlan, final: Path) -> None:
    """Write a plan into ``final`` through a temporary sibling folder renamed into place."""
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".partial", dir=final.parent))
    try:
        for name, data in plan.files.items():
            p = tmp / name
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_bytes(data)
        (tmp / "manifest.json").write_text(json.dumps(plan.manifest, indent=1, sort_keys=True) + "\n")
        mode = 0o777 & ~umask()
        for d in (tmp, tmp / "clips"):
            if d.is_dir():
                os.chmod(d, mode)  # mkdtemp makes 0700
        os.replace(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def build_dataset(
    inputs: list[Input],
    cfg: SegmentConfig,
    root: str | Path | None = None,
    feature_fps: float = 50.0,
    out: str | Path | None = None,
) -> BuildResult:
    """Plan and write a dataset atomically. ``out`` overrides ``root/<id>``."""
    plan = plan_dataset(inputs, cfg, feature_fps)
    did = plan.manifest["dataset_id"]
    final = Path(out) if out is not None else dataset_root(root) / did
    if final.exists():
        if (final / "manifest.json").is_file() and read_manifest(final).get("dataset_id") == did:
            return BuildResult(final, did, plan.manifest, plan.summary_text, False)
        raise DatasetError(f"{final} exists and is not dataset {did}; remove it or choose another --out")
    write_plan(plan, final)
    return BuildResult(final, did, plan.manifest, plan.summary_text, True)


@dataclass(frozen=True)
class Dataset:
    """A dataset read back and verified."""

    path: Path
    manifest: dict
    amp: dict[str, np.ndarray]

    @property
    def dataset_id(self) -> str:
        return self.manifest["dataset_id"]

    @property
    def info(self) -> DatasetInfo:
        """The typed, validated manifest."""
        return DatasetInfo.from_manifest(self.manifest, str(self.path / "manifest.json"))

    @property
    def styles(self) -> list[str]:
        return list(self.info.nonempty_styles)

    def transitions(self, styles: list[str] | tuple[str, ...] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(s, s') arrays (float32) of the chosen styles (all by default)."""
        styles = self.select(styles)
        return (np.concatenate([self.amp[f"{s}/s"] for s in styles]), np.concatenate([self.amp[f"{s}/s_next"] for s in styles]))

    def select(self, styles) -> list[str]:
        """Style names (aliases resolved), checked to exist and hold clips; all styles for None/empty."""
        if not styles:
            return self.styles
        out = []
        info = self.info
        for s in styles:
            s = STYLE_ALIASES.get(s, s)
            if s not in info.styles:
                raise DatasetError(f"{self.path}: unknown style {s!r}; the dataset has {list(info.styles)}")
            if not info.styles[s].clips:
                raise DatasetError(f"{self.path}: no clip in style {s!r}")
            out.append(s)
        return out

    def clip(self, entry: dict) -> RobotMotion:
        return read_motion(self.path / entry["file"])


def load_dataset(ref: str | Path, root: str | Path | None = None, verify: bool = True) -> Dataset:
    """Read and verify a dataset: schema known and valid, id as asked and matching the content, file hashes match."""
    path, asked = resolve_dataset(ref, root)
    man = read_manifest(path)
    ver = man.get("schema_version")
    if ver not in SUPPORTED_SCHEMAS:
        raise DatasetError(
            f"{path}: dataset schema version {ver!r} is not supported by this motionkit (supports {SUPPORTED_SCHEMAS})"
        )
    info = DatasetInfo.from_manifest(man, str(path / "manifest.json"))
    if asked is not None and not info.dataset_id.startswith(asked):
        raise DatasetError(f"{path}: manifest is dataset {info.dataset_id}, not the {asked} asked for")
    if verify:
        if dataset_id_of(man) != info.dataset_id:
            raise DatasetError(f"{path}: manifest.json was modified (its content no longer hashes to id {info.dataset_id})")
        for name, sha in info.files.items():
            f = path / name
            if not f.is_file():
                raise DatasetError(f"{path}: file {name} listed in the manifest is missing")
            if sha256_file(f) != sha:
                raise DatasetError(f"{path}: file {name} does not match its hash in the manifest")
    if info.amp_version != AMP_FEATURE_VERSION:
        raise DatasetError(f"{path}: AMP feature version {info.amp_version} != {AMP_FEATURE_VERSION}")
    try:
        with np.load(path / "amp.npz", allow_pickle=False) as z:
            amp = {k: z[k] for k in z.files}
    except Exception as exc:  # noqa: BLE001 - zip / format errors of a damaged file
        raise DatasetError(f"{path}: amp.npz is not readable ({type(exc).__name__}: {exc})") from None
    return Dataset(path, man, amp)


def input_entry(path: str | Path, allow_pickle: bool = False) -> Input:
    """The :class:`Input` of a motion file, as :func:`build_dataset` takes them."""
    p = Path(path)
    return Input(p.name, read_motion(p, allow_pickle=allow_pickle), sha256_file(p))


@dataclass(frozen=True)
class InputRead:
    """One file read for a build: its entry, or why it could not be read."""

    path: str
    entry: Input | None
    error: str = ""


def read_input(task: tuple[str, bool]) -> InputRead:
    """``(path, allow_pickle)`` -> :class:`InputRead`; never raises (an executor task)."""
    path, allow_pickle = task
    try:
        return InputRead(path, input_entry(path, allow_pickle=allow_pickle))
    except MotionkitError as exc:
        return InputRead(path, None, str(exc))
    except Exception as exc:  # noqa: BLE001 - one bad file must not end the batch
        return InputRead(path, None, f"{type(exc).__name__}: {exc}")


def read_inputs(
    files: list[Path], allow_pickle: bool = False, executor: str = "local", workers: int = 1, address: str | None = None
) -> tuple[list[Input], list[tuple[str, str]]]:
    """(entries in file order, [(file, why)] of those that failed), read in this process, a process
    pool or Ray tasks (:func:`motionkit.parallel.parallel_map`)."""

    def lost(task: tuple[str, bool], why: str) -> InputRead:
        return InputRead(task[0], None, why)

    tasks = [(str(f), allow_pickle) for f in files]
    got = {r.path: r for r in parallel_map(read_input, tasks, lost, executor, workers, address)}
    reads = [got[t[0]] for t in tasks]
    return [r.entry for r in reads if r.entry is not None], [(r.path, r.error) for r in reads if r.entry is None]
