"""Style posture by construction: per-style PD offsets that put a student's upper body in its clips' pose.

A student distilled from a walking teacher copies the teacher's actions, and the teacher holds the H1's
default arm pose. With a :class:`StylePosture` the env adds, per env, the offset of the commanded
style's mean clip pose to the default pose the actions are taken around (PD targets, observed joint
positions, reset pose, gait reference): an action that copies the teacher's moves the arms around the
mocap's mean pose instead of the default one. The teacher, asked for its action on the student's state,
then sees the upper body where it expects it (relative to the offset pose).

Arm swing by construction: the swinging joints also follow the robot's own leg sweep,
``offset + swing * gad.env.gait.swing_signal`` (the sweep (left - right hip pitch) / 2 over its running
amplitude), with each style's in-phase amplitude fitted on its clips: the regression of each joint on the
clip's leg sweep normalised to amplitude 1. A teacher that never swung its arms then walks with the clips'
arm swing, in step with its legs.

Offsets and amplitudes are constant per style: the style of a command is the nearest by the dataset's conditioning
channel (:meth:`gad.distill.styles.StyleTable.index_of`). The record serialises into a student checkpoint's
meta, so evaluation and recording apply the same offsets (:attr:`gad.policy.Policy.posture`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gad.distill.styles import StyleTable
from gad.env.gait import leg_sweep
from motionkit.robot.h1 import ARM_JOINTS, NUM_JOINTS, joint_ids

Array = NDArray[np.float64]

UPPER_BODY: tuple[str, ...] = ARM_JOINTS
"""Joints whose posture a style sets by default: both arms (shoulder pitch, roll, yaw; elbow)."""


def joint_indices(names: tuple[str, ...]) -> NDArray[np.int64]:
    """Indices into the 19 H1 joints of ``names`` (:func:`motionkit.robot.h1.joint_ids` as an array)."""
    return np.array(joint_ids(*names), dtype=np.int64)


@dataclass(frozen=True)
class StylePosture:
    """Per-style joint offsets from the default pose (rad), chosen by the command's nearest style."""

    table: StyleTable
    offsets: Array  # (S, 19), rows in table.names order; zero on joints the posture leaves alone
    swing: Array | None = None  # (S, 19) in-phase swing amplitude (rad) per style; None = no swing

    def __post_init__(self) -> None:
        shape = (len(self.table.names), NUM_JOINTS)
        if self.offsets.shape != shape or (self.swing is not None and self.swing.shape != shape):
            raise ValueError(f"posture offsets {self.offsets.shape} for {len(self.table.names)} styles")

    def __call__(self, commands: Array) -> Array:
        """(N, 19) offsets for (N, 3) commands."""
        return self.offsets[self.table.index_of(np.asarray(commands, dtype=np.float64))]

    def swing_of(self, commands: Array) -> Array:
        """(N, 19) swing amplitudes for (N, 3) commands (zeros without a swing)."""
        if self.swing is None:
            return np.zeros((len(commands), NUM_JOINTS))
        return self.swing[self.table.index_of(np.asarray(commands, dtype=np.float64))]

    @classmethod
    def from_clips(
        cls,
        table: StyleTable,
        joint_pos: dict[str, Array],
        q_default: Array,
        joints: tuple[str, ...] = UPPER_BODY,
        swing: bool = False,
    ) -> StylePosture:
        """Offsets = each style's mean clip joint position minus ``q_default`` on ``joints``; with ``swing``, also
        each joint's in-phase amplitude against the clip's leg sweep (:func:`swing_amplitudes`).

        ``joint_pos`` maps style -> (T, 19) clip joint positions (e.g. the dataset's AMP states)."""
        idx = joint_indices(joints)
        off = np.zeros((len(table.names), NUM_JOINTS))
        amp = np.zeros((len(table.names), NUM_JOINTS))
        for k, s in enumerate(table.names):
            q = np.asarray(joint_pos[s], dtype=np.float64)
            if q.ndim != 2 or q.shape[1] != NUM_JOINTS or len(q) == 0:
                raise ValueError(f"style {s!r}: expected (T >= 1, {NUM_JOINTS}) joint positions, got {q.shape}")
            off[k, idx] = q[:, idx].mean(0) - np.asarray(q_default)[idx]
            amp[k, idx] = swing_amplitudes(q)[idx]
        return cls(table, off, amp if swing else None)

    def to_meta(self) -> dict:
        """Plain values for a checkpoint's meta (loadable with ``weights_only=True``)."""
        t = self.table
        ranges = {s: {ch: [float(v) for v in r] for ch, r in t.ranges[s].items()} for s in t.names}
        out = {"styles": list(t.names), "channel": t.channel, "ranges": ranges, "offsets": self.offsets.tolist()}
        if self.swing is not None:
            out["swing"] = self.swing.tolist()
        return out

    @classmethod
    def from_meta(cls, d: dict) -> StylePosture:
        ranges = {s: {ch: (float(r[0]), float(r[1])) for ch, r in d["ranges"][s].items()} for s in d["styles"]}
        swing = np.asarray(d["swing"], dtype=np.float64) if d.get("swing") is not None else None
        table = StyleTable(tuple(d["styles"]), str(d["channel"]), ranges)
        return cls(table, np.asarray(d["offsets"], dtype=np.float64), swing)


MIN_SWEEP_RAD = 0.05
"""A clip whose leg sweep amplitude is below this (rad) has no gait to swing with: amplitudes 0."""


def swing_amplitudes(q: Array) -> Array:
    """(19,) each joint's in-phase amplitude (rad) against the leg sweep of clip joint positions ``q`` (T, 19).

    The sweep c = (left - right hip pitch) / 2, centred and scaled so that a sinusoid has amplitude 1; the
    amplitude of joint j is the regression slope cov(q_j, c) / var(c): A cos(delta) for a joint moving as
    A sin(w t + delta) against a sweep sin(w t)."""
    q = np.asarray(q, dtype=np.float64)
    c = leg_sweep(q)
    c = c - c.mean()
    sweep = np.sqrt(2.0) * c.std()
    if len(q) < 2 or sweep < MIN_SWEEP_RAD:
        return np.zeros(NUM_JOINTS)
    c = c / sweep
    return ((q - q.mean(0)) * c[:, None]).mean(0) / np.mean(c * c)
