"""The source motion record every stage after ingest consumes."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from motionkit.errors import SkeletonMappingError
from motionkit.source.mapping import SkeletonMapping

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Motion:
    """A source motion after ingest: every joint of the file, SI units, Z-up, wxyz.

    Arrays are read-only views; shapes: T frames, J joints.
    """

    joint_names: tuple[str, ...]
    parents: NDArray[np.int64]  # (J,), -1 for the root
    fps: float
    offsets: Array  # (J, 3) rest offsets in metres, parent frame
    positions_w: Array  # (T, J, 3) metres, Z-up
    quats_w: Array  # (T, J, 4) wxyz, world orientation of each joint frame
    source: str = ""
    mapping: SkeletonMapping | None = None
    meta: dict = field(default_factory=dict)

    @property
    def num_frames(self) -> int:
        return int(self.positions_w.shape[0])

    @property
    def duration(self) -> float:
        return self.num_frames / self.fps

    def slice(self, start: int, end: int | None = None) -> Motion:
        """Frames [start, end) as a new motion."""
        kw = dict(self.__dict__)
        kw["positions_w"] = self.positions_w[start:end]
        kw["quats_w"] = self.quats_w[start:end]
        return Motion(**kw)

    def index(self, name: str) -> int:
        return self.joint_names.index(name)

    def canonical(self, name: str) -> Array:
        """(T, 3) world positions of a canonical joint (needs a mapping)."""
        if self.mapping is None:
            raise SkeletonMappingError(f"{self.source}: motion has no skeleton mapping")
        return self.positions_w[:, self.index(self.mapping.joints[name])]
