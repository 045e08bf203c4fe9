"""Canonical humanoid joints and the mappings of source skeletons onto them.

A :class:`SkeletonMapping` names, for each canonical joint, the source joint whose position is
that joint, with the file's unit scale and up axis. Mappings come shipped (``motionkit/mappings``),
from a user TOML file, or inferred from names and topology (:mod:`motionkit.source.automap`).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from motionkit.errors import SkeletonMappingError
from motionkit.source.bvh import UP_AXES

CANONICAL_JOINTS: tuple[str, ...] = (
    "pelvis",
    "left_hip",
    "left_knee",
    "left_ankle",
    "left_toe",
    "right_hip",
    "right_knee",
    "right_ankle",
    "right_toe",
    "spine",
    "chest",
    "neck",
    "head",
    "left_shoulder",
    "left_elbow",
    "left_wrist",
    "right_shoulder",
    "right_elbow",
    "right_wrist",
)
"""Joints every source mapping must name. ``*_shoulder`` is the upper-arm (gleno-humeral) joint."""

MAPPINGS_DIR = Path(__file__).parent / "mappings"


@dataclass(frozen=True)
class SkeletonMapping:
    """How one source skeleton's joints map onto :data:`CANONICAL_JOINTS`.

    Loaded from a TOML file in ``motionkit/mappings`` (or a user path); adding a
    skeleton needs only a new file.
    """

    name: str  # short id, e.g. "lafan1"
    unit_scale: float  # metres per file unit (0.01 for centimetres)
    up_axis: str  # "y" or "z": the file's up axis
    joints: dict[str, str]  # canonical name -> joint name in the file
    tpose_frame: int | None = None  # a frame index holding a T-pose, if the source has one
    description: str = ""
    origin: str = "shipped"  # shipped, file or inferred
    confidence: dict[str, float] = field(default_factory=dict)  # per canonical joint (inferred mappings)

    def missing_in(self, joint_names: tuple[str, ...] | list[str]) -> list[str]:
        """File joint names this mapping needs that the file does not have."""
        have = set(joint_names)
        return [v for v in self.joints.values() if v not in have]


def load_mapping(path: str | Path) -> SkeletonMapping:
    """Read a mapping TOML file; checks that it names every canonical joint."""
    p = Path(path)
    try:
        raw = tomllib.loads(p.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise SkeletonMappingError(f"{p}: cannot read mapping: {exc}") from None
    joints = raw.get("joints", {})
    unknown = sorted(set(joints) - set(CANONICAL_JOINTS))
    missing = [c for c in CANONICAL_JOINTS if c not in joints]
    if unknown or missing:
        raise SkeletonMappingError(
            f"{p}: mapping must name exactly the canonical joints {list(CANONICAL_JOINTS)}; missing {missing}, unknown {unknown}"
        )
    up = str(raw.get("up_axis", "y")).lower()
    if up not in UP_AXES:
        raise SkeletonMappingError(f"{p}: up_axis must be one of {sorted(UP_AXES)}, got {up!r}")
    if "unit_scale" not in raw:
        raise SkeletonMappingError(f"{p}: unit_scale (metres per file unit) is required")
    return SkeletonMapping(
        name=str(raw.get("name", p.stem)),
        unit_scale=float(raw["unit_scale"]),
        up_axis=up,
        joints={k: str(v) for k, v in joints.items()},
        tpose_frame=raw.get("tpose_frame"),
        description=str(raw.get("description", "")),
        origin="shipped" if p.resolve().parent == MAPPINGS_DIR.resolve() else "file",
    )


def builtin_mappings() -> dict[str, SkeletonMapping]:
    """The shipped mappings, by name."""
    out = {}
    for f in sorted(MAPPINGS_DIR.glob("*.toml")):
        m = load_mapping(f)
        out[m.name] = m
    return out


def detect_mapping(joint_names: tuple[str, ...] | list[str], path: str = "<motion>") -> SkeletonMapping:
    """The builtin mapping whose joints all exist in the file (most specific first)."""
    candidates = [m for m in builtin_mappings().values() if not m.missing_in(joint_names)]
    if not candidates:
        lines = [f"{n}: missing {m.missing_in(joint_names)}" for n, m in builtin_mappings().items()]
        raise SkeletonMappingError(
            f"{path}: no skeleton mapping fits this file (joints: {list(joint_names)}). "
            + "; ".join(lines)
            + ". Write a mapping TOML (see motionkit/mappings) and pass it with --mapping."
        )
    # Prefer the mapping that covers the largest share of the file's joints.
    return max(candidates, key=lambda m: len(set(m.joints.values())))


def resolve_mapping(mapping: str | Path | SkeletonMapping | None, joint_names, path: str) -> SkeletonMapping:
    """A mapping from a name, a file, an object or auto-detection; validated against the file."""
    if mapping is None:
        return detect_mapping(joint_names, path)
    if isinstance(mapping, SkeletonMapping):
        m = mapping
    elif str(mapping) in builtin_mappings():
        m = builtin_mappings()[str(mapping)]
    else:
        m = load_mapping(mapping)
    miss = m.missing_in(joint_names)
    if miss:
        raise SkeletonMappingError(
            f"{path}: mapping {m.name!r} names joints the file does not have: {miss}; the file has {list(joint_names)}"
        )
    return m
