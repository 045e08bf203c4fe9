"""Versioned, content-addressed datasets of style clips and AMP transition buffers.

A dataset is a folder ``<root>/<dataset_id>/`` holding ``clips/*.npz`` (one per
clip, motionkit motion npz), ``amp.npz`` (per-style (s, s') buffers and
normalisation statistics) and ``manifest.json``. The id is the SHA-256 (first 16
hex digits) of the canonical manifest content without the id, which includes
the hash of every file, input and the resolved config: same inputs and config,
same bytes and id. A build writes into a temporary folder and renames it into
place, so an interrupted build leaves nothing that looks complete.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from motionkit.errors import DatasetError
from motionkit.features import AMP_DIM, AMP_FEATURE_VERSION, AMP_LAYOUT, normalisation, transitions
from motionkit.formats import motion_npz_bytes, read_motion
from motionkit.io_utils import npz_bytes, sha256_bytes, sha256_file
from motionkit.robot import H1_JOINTS
from motionkit.robot_motion import RobotMotion
from motionkit.segment import Segment, SegmentConfig, format_summary, overlaps, segment_motion, summarize

SCHEMA_VERSION = 1
SUPPORTED_SCHEMAS = (1,)
DEFAULT_ROOT = Path("processed/datasets")
STYLE_ALIASES = {
    "slow_forward": "slow",
    "medium_forward": "medium",
    "fast_forward": "fast",
    "move_backward": "back",
    "backward": "back",
}


@dataclass(frozen=True)
class BuildResult:
    path: Path
    dataset_id: str
    manifest: dict
    summary_text: str
    created: bool  # False when an identical dataset already existed


def _canonical(obj) -> bytes:
    return json.dumps(obj, sort_keys=True, separators=(",", ":")).encode()


def dataset_id_of(manifest: dict) -> str:
    body = {k: v for k, v in manifest.items() if k != "dataset_id"}
    return hashlib.sha256(_canonical(body)).hexdigest()[:16]


def plan_dataset(inputs: list[tuple[str, RobotMotion, str]], cfg: SegmentConfig, feature_fps: float = 50.0):
    """Segments, clip payloads, AMP arrays and the manifest for ``inputs`` = [(name, motion, sha256)].

    Pure: nothing is written. Raises DatasetError when no clip is found.
    """
    from motionkit import __version__

    for name, m, _ in inputs:
        if not (np.isfinite(m.root_pos_w).all() and np.isfinite(m.joint_pos).all()):
            raise DatasetError(f"{name}: motion contains NaN")
    segs: list[tuple[Segment, RobotMotion, str]] = []
    for name, m, sha in inputs:
        for s in segment_motion(m, cfg, name):
            segs.append((s, m, sha))
    if not segs:
        raise DatasetError(
            f"no clip of at least {cfg.min_duration_s} s falls in any style bin ({', '.join(b.name for b in cfg.bins)})"
        )
    fps_of = {name: m.fps for name, m, _ in inputs}
    summary = summarize([s for s, _, _ in segs], fps_of, cfg)
    files: dict[str, bytes] = {}
    clips_meta = []
    per_style: dict[str, list[RobotMotion]] = {b.name: [] for b in cfg.bins}
    counters: dict[str, int] = {}
    for s, m, sha in segs:
        clip = m.slice(s.start, s.end)
        clip = RobotMotion(
            clip.fps,
            clip.root_pos_w,
            clip.root_quat_w,
            clip.joint_pos,
            clip.joint_names,
            clip.contacts,
            clip.valid,
            {"style": s.style, "source": s.source, "start": s.start, "end": s.end},
        )
        k = counters.get(s.style, 0)
        counters[s.style] = k + 1
        fname = f"clips/{s.style}_{k:03d}.npz"
        data = motion_npz_bytes(clip)
        files[fname] = data
        per_style[s.style].append(clip)
        clips_meta.append(
            {
                "file": fname,
                "sha256": sha256_bytes(data),
                "style": s.style,
                "source": s.source,
                "source_sha256": sha,
                "start": s.start,
                "end": s.end,
                "frames": s.frames,
                "fps": m.fps,
                "vx_range": list(s.ranges["vx"]),
                "vy_range": list(s.ranges["vy"]),
                "wz_range": list(s.ranges["wz"]),
            }
        )
    amp_arrays: dict[str, np.ndarray] = {}
    amp_counts = {}
    all_s = []
    for style, clips in per_style.items():
        if not clips:
            continue
        buf = transitions(clips, feature_fps)
        amp_arrays[f"{style}/s"] = buf.s.astype(np.float32)
        amp_arrays[f"{style}/s_next"] = buf.s_next.astype(np.float32)
        amp_arrays[f"{style}/clip"] = buf.clip
        amp_counts[style] = buf.size
        all_s.append(buf)
    from motionkit.features import TransitionBuffer

    merged = TransitionBuffer(
        np.concatenate([b.s for b in all_s]), np.concatenate([b.s_next for b in all_s]), np.concatenate([b.clip for b in all_s])
    )
    mean, std = normalisation(merged)
    amp_arrays["mean"] = mean.astype(np.float32)
    amp_arrays["std"] = std.astype(np.float32)
    files["amp.npz"] = npz_bytes(amp_arrays)
    overlap = overlaps(summary, cfg.by)
    files["summary.txt"] = (format_summary(summary) + "\n").encode()
    manifest = {
        "schema_version": SCHEMA_VERSION,
        "motionkit_version": __version__,
        "robot": "unitree_h1",
        "joint_names": list(H1_JOINTS),
        "quaternion_order": "wxyz",
        "units": {"length": "m", "angle": "rad", "time": "s", "up": "+z"},
        "feature_fps": feature_fps,
        "amp_feature": {"version": AMP_FEATURE_VERSION, "dim": AMP_DIM, "layout": [[n, k] for n, k in AMP_LAYOUT]},
        "config": json.loads(cfg.to_json()),
        "config_sha256": sha256_bytes(cfg.to_json().encode()),
        "inputs": [{"name": name, "sha256": sha, "fps": m.fps, "frames": m.num_frames} for name, m, sha in inputs],
        "styles": {
            s.style: {
                "bin": {"vx": list(b.vx), "vy": list(b.vy), "wz": list(b.wz)},
                "clips": s.clips,
                "seconds": round(s.seconds, 6),
                "transitions": amp_counts.get(s.style, 0),
                "ranges": {c: list(r) for c, r in s.ranges.items()},
            }
            for s, b in zip(summary, cfg.bins, strict=True)
        },
        "overlaps": [list(p) for p in overlap],
        "clips": clips_meta,
        "files": {name: sha256_bytes(data) for name, data in sorted(files.items())},
    }
    manifest["dataset_id"] = dataset_id_of(manifest)
    return manifest, files, format_summary(summary), overlap


def build_dataset(
    inputs: list[tuple[str, RobotMotion, str]],
    cfg: SegmentConfig,
    root: str | Path = DEFAULT_ROOT,
    feature_fps: float = 50.0,
    out: str | Path | None = None,
) -> BuildResult:
    """Plan and write a dataset atomically. ``out`` overrides ``root/<id>``."""
    manifest, files, text, _ = plan_dataset(inputs, cfg, feature_fps)
    did = manifest["dataset_id"]
    final = Path(out) if out is not None else Path(root) / did
    if final.exists():
        if (final / "manifest.json").is_file() and _read_manifest(final).get("dataset_id") == did:
            return BuildResult(final, did, manifest, text, False)
        raise DatasetError(f"{final} exists and is not dataset {did}; remove it or choose another --out")
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".partial", dir=final.parent))
    try:
        for name, data in files.items():
            p = tmp / name
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_bytes(data)
        (tmp / "manifest.json").write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")
        os.replace(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return BuildResult(final, did, manifest, text, True)


def _read_manifest(path: Path) -> dict:
    try:
        return json.loads((path / "manifest.json").read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise DatasetError(f"{path}: no readable manifest.json ({exc})") from None


def resolve_dataset(ref: str | Path, root: str | Path = DEFAULT_ROOT) -> Path:
    """A dataset folder from a path or an id (or unique id prefix) under ``root``."""
    p = Path(ref)
    if (p / "manifest.json").is_file():
        return p
    r = Path(root)
    cands = [d for d in r.glob(f"{ref}*") if (d / "manifest.json").is_file()] if r.is_dir() else []
    if len(cands) == 1:
        return cands[0]
    if not cands:
        raise DatasetError(f"no dataset {ref!r} (not a folder with manifest.json, nor an id under {r})")
    raise DatasetError(f"dataset id prefix {ref!r} is ambiguous: {[c.name for c in cands]}")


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
    def styles(self) -> list[str]:
        return [s for s, v in self.manifest["styles"].items() if v["clips"]]

    def transitions(self, styles: list[str] | tuple[str, ...] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(s, s') arrays (float32) of the chosen styles (all by default)."""
        styles = self.select(styles)
        return (np.concatenate([self.amp[f"{s}/s"] for s in styles]), np.concatenate([self.amp[f"{s}/s_next"] for s in styles]))

    def select(self, styles) -> list[str]:
        if not styles:
            return self.styles
        out = []
        for s in styles:
            s = STYLE_ALIASES.get(s, s)
            if s not in self.manifest["styles"]:
                raise DatasetError(f"{self.path}: unknown style {s!r}; the dataset has {list(self.manifest['styles'])}")
            if not self.manifest["styles"][s]["clips"]:
                raise DatasetError(f"{self.path}: no clip in style {s!r}")
            out.append(s)
        return out

    def clip(self, entry: dict) -> RobotMotion:
        return read_motion(self.path / entry["file"])


def load_dataset(ref: str | Path, root: str | Path = DEFAULT_ROOT, verify: bool = True) -> Dataset:
    """Read and verify a dataset: schema known, id matches the manifest, file hashes match."""
    path = resolve_dataset(ref, root)
    man = _read_manifest(path)
    ver = man.get("schema_version")
    if ver not in SUPPORTED_SCHEMAS:
        raise DatasetError(
            f"{path}: dataset schema version {ver!r} is not supported by this motionkit (supports {SUPPORTED_SCHEMAS})"
        )
    if verify:
        if dataset_id_of(man) != man.get("dataset_id"):
            raise DatasetError(f"{path}: manifest.json was modified (its content no longer hashes to id {man.get('dataset_id')})")
        for name, sha in man["files"].items():
            f = path / name
            if not f.is_file():
                raise DatasetError(f"{path}: file {name} listed in the manifest is missing")
            if sha256_file(f) != sha:
                raise DatasetError(f"{path}: file {name} does not match its hash in the manifest")
    if man["amp_feature"]["version"] != AMP_FEATURE_VERSION:
        raise DatasetError(f"{path}: AMP feature version {man['amp_feature']['version']} != {AMP_FEATURE_VERSION}")
    with np.load(path / "amp.npz") as z:
        amp = {k: z[k] for k in z.files}
    return Dataset(path, man, amp)


def list_datasets(root: str | Path = DEFAULT_ROOT) -> list[dict]:
    r = Path(root)
    out = []
    for d in sorted(r.iterdir()) if r.is_dir() else []:
        if (d / "manifest.json").is_file() and not d.name.startswith("."):
            m = _read_manifest(d)
            out.append(
                {
                    "id": m.get("dataset_id"),
                    "path": str(d),
                    "styles": {k: v["clips"] for k, v in m["styles"].items()},
                    "inputs": len(m["inputs"]),
                }
            )
    return out


def input_entry(path: str | Path) -> tuple[str, RobotMotion, str]:
    """(name, motion, sha256) for a motion file, as :func:`build_dataset` takes them."""
    p = Path(path)
    return p.name, read_motion(p), sha256_file(p)
