"""motionkit: human motion capture to clean, versioned training data for humanoid robots."""

from motionkit.source.ingest import load_bvh
from motionkit.source.mapping import CANONICAL_JOINTS
from motionkit.source.motion import Motion

__version__ = "0.1.0"
__all__ = ["CANONICAL_JOINTS", "Motion", "load_bvh", "__version__"]
