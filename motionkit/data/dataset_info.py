"""The typed contract of a dataset's ``manifest.json`` (what consumers such as gad may rely on).

:func:`DatasetInfo.from_manifest` validates a manifest dict and returns frozen records;
every missing key or wrong type is a :class:`~motionkit.errors.DatasetError` that names
the key. :meth:`DatasetInfo.to_manifest` writes the record back as the manifest dict (the dataset
build writes its manifest through it), so the schema is defined here once. Schema versions: 1
(conditioning channel only inside the segment config) and 2 (an explicit ``conditioning`` entry);
both are read, version 2 is written.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from typing import Any

from motionkit.errors import DatasetError

SCHEMA_VERSION = 2
SUPPORTED_SCHEMAS = (1, 2)
CHANNELS = ("vx", "vy", "wz")


@dataclass(frozen=True)
class StyleInfo:
    """One style of a dataset."""

    name: str
    bin: dict[str, tuple[float, float]]  # the configured box per channel
    ranges: dict[str, tuple[float, float]]  # measured (min, max) per channel over its clips; empty without clips
    clips: int
    seconds: float
    transitions: int


@dataclass(frozen=True)
class InputInfo:
    """One input motion of a dataset."""

    name: str
    sha256: str  # of the input file
    fps: float
    frames: int


UNITS = {"length": "m", "angle": "rad", "time": "s", "up": "+z"}
"""The units every dataset's arrays are in."""


@dataclass(frozen=True)
class DatasetInfo:
    """Everything a trainer checks before using a dataset, and the rest of its manifest."""

    dataset_id: str
    schema_version: int
    motionkit_version: str
    robot: str
    joint_names: tuple[str, ...]
    quaternion_order: str
    feature_fps: float  # rate of the AMP transitions (Hz)
    amp_version: str
    amp_dim: int
    amp_layout: tuple[tuple[str, int], ...]
    channel: str  # the velocity channel the styles are binned on (vx, vy or wz)
    styles: dict[str, StyleInfo]
    files: dict[str, str]  # relative path -> sha256
    config: dict = field(default_factory=dict)  # the segment config as JSON values (motionkit.data.segment.SegmentConfig)
    config_sha256: str = ""
    inputs: tuple[InputInfo, ...] = ()
    overlaps: tuple[tuple[str, str], ...] = ()  # style pairs whose measured ranges overlap
    non_locomotion: dict = field(default_factory=dict)  # clip -> what the locomotion filter dropped and why
    clips: tuple[dict, ...] = ()  # per clip file: style, source, frame range, velocity ranges, hashes
    units: dict = field(default_factory=lambda: dict(UNITS))

    def to_manifest(self) -> dict:
        """The manifest dict of this record (schema version 2; ``dataset_id`` as held)."""
        return {
            "schema_version": SCHEMA_VERSION,
            "motionkit_version": self.motionkit_version,
            "robot": self.robot,
            "joint_names": list(self.joint_names),
            "quaternion_order": self.quaternion_order,
            "units": dict(self.units),
            "feature_fps": self.feature_fps,
            "conditioning": {"channel": self.channel},
            "amp_feature": {"version": self.amp_version, "dim": self.amp_dim, "layout": [[n, k] for n, k in self.amp_layout]},
            "config": self.config,
            "config_sha256": self.config_sha256,
            "inputs": [{"name": i.name, "sha256": i.sha256, "fps": i.fps, "frames": i.frames} for i in self.inputs],
            "styles": {
                n: {
                    "bin": {c: list(r) for c, r in st.bin.items()},
                    "clips": st.clips,
                    "seconds": st.seconds,
                    "transitions": st.transitions,
                    "ranges": {c: list(r) for c, r in st.ranges.items()},
                }
                for n, st in self.styles.items()
            },
            "overlaps": [list(p) for p in self.overlaps],
            "non_locomotion": self.non_locomotion,
            "clips": list(self.clips),
            "files": dict(self.files),
            "dataset_id": self.dataset_id,
        }

    @property
    def nonempty_styles(self) -> tuple[str, ...]:
        return tuple(s for s, v in self.styles.items() if v.clips)

    @classmethod
    def from_manifest(cls, m: Any, where: str = "manifest.json") -> DatasetInfo:
        if not isinstance(m, dict):
            raise DatasetError(f"{where}: the manifest is not a JSON object")
        ver = _get(m, "schema_version", int, where)
        if ver not in SUPPORTED_SCHEMAS:
            raise DatasetError(f"{where}: dataset schema version {ver!r} is not supported (supports {SUPPORTED_SCHEMAS})")
        amp = _get(m, "amp_feature", dict, where)
        if ver >= 2:
            channel = _get(_get(m, "conditioning", dict, where), "channel", str, where + ": conditioning")
        else:
            channel = _get(_get(m, "config", dict, where), "by", str, where + ": config")
        if channel not in CHANNELS:
            raise DatasetError(f"{where}: conditioning channel {channel!r} is not one of {CHANNELS}")
        styles = {}
        for name, s in _get(m, "styles", dict, where).items():
            w = f"{where}: styles.{name}"
            if not isinstance(s, dict):
                raise DatasetError(f"{w} is not an object")
            styles[name] = StyleInfo(
                name,
                _ranges(_get(s, "bin", dict, w), w + ".bin", required=True),
                _ranges(_get(s, "ranges", dict, w), w + ".ranges", required=bool(s.get("clips"))),
                _get(s, "clips", int, w),
                float(_get(s, "seconds", (int, float), w)),
                _get(s, "transitions", int, w),
            )
        layout = _get(amp, "layout", list, where + ": amp_feature")
        try:
            amp_layout = tuple((str(n), int(k)) for n, k in layout)
        except (TypeError, ValueError):
            raise DatasetError(f"{where}: amp_feature.layout must be a list of [name, size] pairs") from None
        return cls(
            dataset_id=_get(m, "dataset_id", str, where),
            schema_version=ver,
            motionkit_version=_get(m, "motionkit_version", str, where),
            robot=_get(m, "robot", str, where),
            joint_names=tuple(_get(m, "joint_names", list, where)),
            quaternion_order=_get(m, "quaternion_order", str, where),
            feature_fps=float(_get(m, "feature_fps", (int, float), where)),
            amp_version=_get(amp, "version", str, where + ": amp_feature"),
            amp_dim=_get(amp, "dim", int, where + ": amp_feature"),
            amp_layout=amp_layout,
            channel=channel,
            styles=styles,
            files=dict(_get(m, "files", dict, where)),
            config=dict(m.get("config", {})),
            config_sha256=str(m.get("config_sha256", "")),
            inputs=tuple(
                InputInfo(str(i["name"]), str(i["sha256"]), float(i["fps"]), int(i["frames"])) for i in m.get("inputs", [])
            ),
            overlaps=tuple((str(a), str(b)) for a, b in m.get("overlaps", [])),
            non_locomotion=dict(m.get("non_locomotion", {})),
            clips=tuple(m.get("clips", [])),
            units=dict(m.get("units", UNITS)),
        )


def _get(d: dict, key: str, kind, where: str):
    if key not in d:
        raise DatasetError(f"{where}: missing key {key!r}")
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, kind):
        names = kind.__name__ if isinstance(kind, type) else "/".join(k.__name__ for k in kind)
        raise DatasetError(f"{where}: {key!r} should be {names}, not {type(v).__name__}")
    return v


def _ranges(d: dict, where: str, required: bool) -> dict[str, tuple[float, float]]:
    if not d and not required:
        return {}
    out = {}
    for c in CHANNELS:
        r = d.get(c)
        if not (isinstance(r, list) and len(r) == 2 and all(isinstance(x, int | float) for x in r)):
            raise DatasetError(f"{where}.{c} should be a [low, high] pair")
        out[c] = (float(r[0]), float(r[1]))
    return out


def _canonical(obj) -> bytes:
    return json.dumps(obj, sort_keys=True, separators=(",", ":")).encode()


def dataset_id_of(manifest: dict) -> str:
    """The content address of a manifest: the first 16 hex digits of the SHA-256 of its canonical JSON without the id."""
    body = {k: v for k, v in manifest.items() if k != "dataset_id"}
    return hashlib.sha256(_canonical(body)).hexdigest()[:16]
