"""Compatibility facade: the skeleton jobs now live in their own modules.

- :mod:`motionkit.mapping` canonical joints and source mappings (:mod:`motionkit.automap` infers them)
- :mod:`motionkit.motion` the :class:`Motion` record
- :mod:`motionkit.fk` forward kinematics kernels
- :mod:`motionkit.ingest` BVH -> Motion and :func:`load_bvh`
- :mod:`motionkit.measure` bone lengths, height, T-pose test
"""

from motionkit.fk import euler_quats_soa, forward_kinematics
from motionkit.ingest import bvh_to_motion, load_bvh
from motionkit.mapping import (
    CANONICAL_JOINTS,
    MAPPINGS_DIR,
    SkeletonMapping,
    builtin_mappings,
    detect_mapping,
    load_mapping,
    resolve_mapping,
)
from motionkit.measure import bone_lengths, chain_height, human_height, is_tpose
from motionkit.motion import Motion

__all__ = [
    "CANONICAL_JOINTS",
    "MAPPINGS_DIR",
    "Motion",
    "SkeletonMapping",
    "bone_lengths",
    "builtin_mappings",
    "bvh_to_motion",
    "chain_height",
    "detect_mapping",
    "euler_quats_soa",
    "forward_kinematics",
    "human_height",
    "is_tpose",
    "load_bvh",
    "load_mapping",
    "resolve_mapping",
]
