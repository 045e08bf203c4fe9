"""Style posture by construction: per-style PD offsets that put a student's upper body in its clips' pose.

A student distilled from a walking teacher copies the teacher's actions, and the teacher holds the H1's
default arm pose. With a :class:`StylePosture` the env adds, per env, the offset of the commanded
style's mean clip pose to the default pose the actions are taken around (PD targets, observed joint
positions, reset pose, gait reference): an action that copies the teacher's moves the arms around the
mocap's mean pose instead of the default one. The teacher, asked for its action on the student's state,
then sees the upper body where it expects it (relative to the offset pose).

Offsets are constant per style: the style of a command is the nearest by the dataset's conditioning
channel (:meth:`gad.styles.StyleTable.index_of`). The record serialises into a student checkpoint's
meta, so evaluation and recording apply the same offsets (:attr:`gad.policy.Policy.posture`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gad.styles import StyleTable
from motionkit.robot import H1_JOINTS, NUM_JOINTS

Array = NDArray[np.float64]

UPPER_BODY: tuple[str, ...] = tuple(j for j in H1_JOINTS if "shoulder" in j or "elbow" in j)
"""Joints whose posture a style sets by default: both arms (shoulder pitch, roll, yaw; elbow)."""


def joint_indices(names: tuple[str, ...]) -> NDArray[np.int64]:
    """Indices into the 19 H1 joints of ``names``."""
    unknown = [n for n in names if n not in H1_JOINTS]
    if unknown:
        raise ValueError(f"unknown H1 joint(s) {unknown}")
    return np.array([H1_JOINTS.index(n) for n in names], dtype=np.int64)


@dataclass(frozen=True)
class StylePosture:
    """Per-style joint offsets from the default pose (rad), chosen by the command's nearest style."""

    table: StyleTable
    offsets: Array  # (S, 19), rows in table.names order; zero on joints the posture leaves alone

    def __post_init__(self) -> None:
        if self.offsets.shape != (len(self.table.names), NUM_JOINTS):
            raise ValueError(f"posture offsets {self.offsets.shape} for {len(self.table.names)} styles")

    def __call__(self, commands: Array) -> Array:
        """(N, 19) offsets for (N, 3) commands."""
        return self.offsets[self.table.index_of(np.asarray(commands, dtype=np.float64))]

    @classmethod
    def from_clips(
        cls, table: StyleTable, joint_pos: dict[str, Array], q_default: Array, joints: tuple[str, ...] = UPPER_BODY
    ) -> StylePosture:
        """Offsets = each style's mean clip joint position minus ``q_default`` on ``joints``.

        ``joint_pos`` maps style -> (T, 19) clip joint positions (e.g. the dataset's AMP states)."""
        idx = joint_indices(joints)
        off = np.zeros((len(table.names), NUM_JOINTS))
        for k, s in enumerate(table.names):
            q = np.asarray(joint_pos[s], dtype=np.float64)
            if q.ndim != 2 or q.shape[1] != NUM_JOINTS or len(q) == 0:
                raise ValueError(f"style {s!r}: expected (T >= 1, {NUM_JOINTS}) joint positions, got {q.shape}")
            off[k, idx] = q[:, idx].mean(0) - np.asarray(q_default)[idx]
        return cls(table, off)

    def to_meta(self) -> dict:
        """Plain values for a checkpoint's meta (loadable with ``weights_only=True``)."""
        t = self.table
        ranges = {s: {ch: [float(v) for v in r] for ch, r in t.ranges[s].items()} for s in t.names}
        return {"styles": list(t.names), "channel": t.channel, "ranges": ranges, "offsets": self.offsets.tolist()}

    @classmethod
    def from_meta(cls, d: dict) -> StylePosture:
        ranges = {s: {ch: (float(r[0]), float(r[1])) for ch, r in d["ranges"][s].items()} for s in d["styles"]}
        return cls(StyleTable(tuple(d["styles"]), str(d["channel"]), ranges), np.asarray(d["offsets"], dtype=np.float64))
