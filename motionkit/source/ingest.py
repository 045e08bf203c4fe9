"""BVH content -> :class:`~motionkit.source.motion.Motion` (metres, Z-up, wxyz), and :func:`load_bvh`."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from motionkit.errors import SkeletonMappingError
from motionkit.source.automap import HUMAN_HEIGHT, fit_units, infer_mapping, infer_units, standing_height
from motionkit.source.bvh import UP_AXES, BvhData, read_bvh
from motionkit.source.fk import pose_bvh
from motionkit.source.mapping import SkeletonMapping, detect_mapping, resolve_mapping
from motionkit.source.motion import Motion


def bvh_to_motion(data: BvhData, unit_scale: float, up_axis: str = "y") -> Motion:
    """Convert raw BVH content to a :class:`Motion` (metres, Z-up, wxyz)."""
    joints = data.joints
    conv = UP_AXES[up_axis]
    pos_w, quat_w = pose_bvh(data, unit_scale, up_axis)
    return Motion(
        joint_names=tuple(j.name for j in joints),
        parents=np.array([j.parent for j in joints], dtype=np.int64),
        fps=nominal_fps(1.0 / data.frame_time),
        offsets=np.array([j.offset for j in joints], dtype=np.float64) * unit_scale @ conv.T,
        positions_w=pos_w,
        quats_w=quat_w,
        source=data.path,
    )


def nominal_fps(fps: float) -> float:
    """The nominal frame rate: BVH frame times are rounded (0.0333333 s), so 30.0003 Hz means 30 Hz."""
    r = round(fps)
    return float(r) if r > 0 and abs(fps - r) < 1e-3 * fps else float(fps)


def choose_mapping(data: BvhData, mapping: str | Path | SkeletonMapping | None = None) -> SkeletonMapping:
    """The mapping of a parsed file: the one given (name, file or object); else a shipped one whose
    joints are all present (its unit re-inferred when it would not give a human height); else one
    inferred from names and topology. Raises SkeletonMappingError (listing candidates) when none holds."""

    names = [j.name for j in data.joints]
    if mapping is not None:
        return resolve_mapping(mapping, names, data.path)
    try:
        m = detect_mapping(names, data.path)
    except SkeletonMappingError:
        return infer_mapping(data).mapping
    lo, hi = HUMAN_HEIGHT
    if not lo <= standing_height(data, m) <= hi:
        unit, scale, h = fit_units(data, m)
        m = dataclasses.replace(
            m,
            unit_scale=scale,
            origin="shipped, unit inferred",
            description=f"{m.description}; unit {unit} inferred (height {h:.2f} m)",
        )
    return m


def load_bvh(
    path: str | Path,
    *,
    mapping: str | Path | SkeletonMapping | None = None,
    unit_scale: float | None = None,
    up_axis: str | None = None,
) -> Motion:
    """Read a BVH file into a :class:`Motion`; any valid BVH loads.

    The mapping to the canonical joints (and with it the unit scale and up axis) is the one
    given, a shipped one that fits, or one inferred automatically (:func:`choose_mapping`).
    When no mapping can be had, the raw motion still loads with ``mapping=None`` (the reason is
    in ``meta["mapping_error"]``), in the unit and up axis inferred from its geometry unless
    ``unit_scale`` / ``up_axis`` are given; the stages that need canonical joints then say so.
    """
    data = read_bvh(path)
    meta: dict = {}
    m: SkeletonMapping | None
    try:
        m = choose_mapping(data, mapping)
    except SkeletonMappingError as exc:
        if mapping is not None:
            raise
        m = None
        meta["mapping_error"] = str(exc)
    if m is not None:
        scale, up = m.unit_scale, m.up_axis
    else:
        unit, scale, up = infer_units(data)
        meta["units_inferred"] = unit
    scale = unit_scale if unit_scale is not None else scale
    up = up_axis if up_axis is not None else up
    motion = bvh_to_motion(data, scale, up)
    return Motion(**{**motion.__dict__, "mapping": m, "meta": meta})
