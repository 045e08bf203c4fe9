"""motionkit: human motion capture to clean, versioned training data for humanoid robots."""

from motionkit.skeleton import CANONICAL_JOINTS, Motion, load_bvh

__version__ = "0.1.0"
__all__ = ["CANONICAL_JOINTS", "Motion", "load_bvh", "__version__"]
