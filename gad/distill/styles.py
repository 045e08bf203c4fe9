"""Styles of a motionkit dataset as gad uses them: checks, conditioning, command sampling, mocap samples.

The dataset's typed manifest (:class:`motionkit.data.dataset_info.DatasetInfo`) says which velocity
channel its styles are binned on; a student's style condition is the style whose measured range on
that channel is nearest to the command. :func:`check_dataset` refuses a dataset whose features
the simulator cannot produce (rate, layout, joints).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from numpy.typing import NDArray

from gad.distill.discriminator import ExpertSet
from gad.env.commands import CHANNELS, CommandRanges
from gad.errors import DatasetMismatch
from motionkit.data.dataset_info import DatasetInfo
from motionkit.data.features import AMP_DIM, AMP_FEATURE_VERSION, AMP_LAYOUT
from motionkit.robot.h1 import H1_JOINTS

Array = NDArray[np.float64]


def check_dataset(info: DatasetInfo, control_dt: float, styles: tuple[str, ...]) -> None:
    """Raise :class:`DatasetMismatch` unless the dataset's transitions match the env's (s, s')."""
    where = f"dataset {info.dataset_id}"
    env_fps = 1.0 / control_dt
    if abs(info.feature_fps - env_fps) > 1e-6:
        raise DatasetMismatch(f"{where}: AMP transitions at {info.feature_fps:g} Hz, the env's control rate is {env_fps:g} Hz")
    if info.amp_version != AMP_FEATURE_VERSION or info.amp_dim != AMP_DIM or info.amp_layout != AMP_LAYOUT:
        raise DatasetMismatch(
            f"{where}: AMP feature {info.amp_version} ({info.amp_dim} values) != {AMP_FEATURE_VERSION} ({AMP_DIM})"
        )
    if info.robot != "unitree_h1" or info.joint_names != H1_JOINTS:
        raise DatasetMismatch(f"{where}: robot {info.robot!r} with joints {list(info.joint_names)} is not the H1 of the env")
    if info.quaternion_order != "wxyz":
        raise DatasetMismatch(f"{where}: quaternion order {info.quaternion_order!r}, expected wxyz")
    missing = [s for s in styles if s not in info.styles or not info.styles[s].clips]
    if missing:
        raise DatasetMismatch(f"{where}: no clip in style(s) {missing}; it has {list(info.nonempty_styles)}")


@dataclass(frozen=True)
class StyleTable:
    """The chosen styles, their measured velocity ranges and the conditioning channel."""

    names: tuple[str, ...]
    channel: str
    ranges: dict[str, dict[str, tuple[float, float]]]

    @classmethod
    def from_info(cls, info: DatasetInfo, styles: tuple[str, ...]) -> StyleTable:
        return cls(tuple(styles), info.channel, {s: dict(info.styles[s].ranges) for s in styles})

    def index_of(self, command: Array) -> NDArray[np.int64]:
        """(N,) style whose measured range on the conditioning channel is nearest to each command."""
        c = command[:, CHANNELS.index(self.channel)][:, None]
        lo = np.array([self.ranges[s][self.channel][0] for s in self.names])
        hi = np.array([self.ranges[s][self.channel][1] for s in self.names])
        return np.argmin(np.maximum(lo - c, 0) + np.maximum(c - hi, 0), axis=1)

    def one_hot(self, command: Array) -> torch.Tensor:
        return torch.nn.functional.one_hot(torch.as_tensor(self.index_of(command)), len(self.names)).float()


@dataclass(frozen=True)
class StyleSampler:
    """Commands for style-aware students: with probability ``prob`` inside one style's measured ranges
    (styles equally likely, every range clipped to the training ranges), else uniform over them."""

    table: StyleTable
    base: CommandRanges
    prob: float = 0.5

    def sample(self, rng: np.random.Generator, k: int) -> Array:
        out = self.base.uniform(rng, k)
        use = rng.random(k) < self.prob
        style = rng.integers(0, len(self.table.names), k)
        b = self.base.bounds()
        for i in np.flatnonzero(use):
            r = self.table.ranges[self.table.names[style[i]]]
            for j, ch in enumerate(CHANNELS):
                lo, hi = max(r[ch][0], b[j, 0]), min(r[ch][1], b[j, 1])
                out[i, j] = rng.uniform(lo, hi) if lo <= hi else np.clip(0.5 * (r[ch][0] + r[ch][1]), b[j, 0], b[j, 1])
        return out


def mocap_set(amp: dict[str, np.ndarray], table: StyleTable) -> ExpertSet:
    """Real transitions of the chosen styles, sampled equally per style, each with its one-hot condition."""
    s, s2, cond, group = [], [], [], []
    for k, name in enumerate(table.names):
        a, b = amp[f"{name}/s"], amp[f"{name}/s_next"]
        c = np.zeros((len(a), len(table.names)), np.float32)
        c[:, k] = 1.0
        s.append(a)
        s2.append(b)
        cond.append(c)
        group.append(np.full(len(a), k))
    return ExpertSet(np.concatenate(s), np.concatenate(s2), np.concatenate(cond), groups=np.concatenate(group))
